"""Causal and fixed-lag counterparts of Algorithm 1's filters, fed a few samples at a time.

- :class:`FixedLagLowpass`: the offline zero-phase Butterworth low-pass (``sosfiltfilt``) over a
  finite window: the forward pass causal over the whole stream, the backward pass over the newest
  samples; a sample ``lag_s`` behind the newest one is settled (the offline value within the
  backward pass's decay).
- :class:`Window`: a bounded buffer of the newest rows (amortised O(1) append, memory at most 2 x
  its capacity).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import sosfilt, sosfilt_zi

from ringseg.core.errors import ParameterError
from ringseg.identify.signal import lowpass_sos


class FixedLagLowpass:
    """Zero-phase low-pass over a finite window of a stream: the forward pass causal, the backward
    pass over the newest samples only.

    :meth:`push` runs the forward pass over new samples (its state carried from push to push) and
    keeps the newest ``capacity`` forward outputs; :meth:`smoothed` runs the backward pass over the
    newest ``n`` of them, started at the steady state of the newest. The result ``lag_s`` behind
    the newest sample is the offline ``sosfiltfilt``'s within the backward pass's decay (for order 2
    at 1.5 Hz its envelope is exp(-6.7 t): 3 % at 0.5 s); one backward pass over the whole window
    keeps it smooth, so its derivatives have no seams.

    Args:
        cutoff_hz: cut-off (Hz), the offline ``cutoff_hz``; order: Butterworth order of each pass.
        rate_hz: the stream's sample rate (Hz). capacity: forward outputs kept (samples).

    Attributes (stream state): ``zi_`` the forward pass's state, None before the first sample.
    """

    def __init__(self, cutoff_hz: float, order: int, rate_hz: float, capacity: int = 1000):
        if not 0 < cutoff_hz < rate_hz / 2:
            raise ParameterError("cutoff_hz", f"expected 0 < {cutoff_hz} < the Nyquist frequency {rate_hz / 2:g} Hz")
        self.cutoff_hz, self.order, self.rate_hz = cutoff_hz, order, rate_hz
        self.sos = lowpass_sos(order, cutoff_hz, round(rate_hz, 6))
        self._zi_unit = sosfilt_zi(self.sos)  # (sections, 2): the steady state for a unit input
        self.capacity = int(capacity)
        self.zi_: np.ndarray | None = None
        self._forward: Window | None = None

    def push(self, x: np.ndarray) -> None:
        """Run the forward pass over new samples ``x`` (m, k)."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or not len(x):
            return
        if self.zi_ is None:
            self.zi_ = self._zi_unit[:, :, None] * x[0][None, None, :]
            self._forward = Window(self.capacity, x.shape[1])
        y, self.zi_ = sosfilt(self.sos, x, axis=0, zi=self.zi_)
        self._forward.append(y)

    @property
    def end_(self) -> int:
        """The stream index after the newest sample."""
        return 0 if self._forward is None else self._forward.end_

    def smoothed(self, n: int) -> np.ndarray:
        """(<= n, k) the zero-phase output over the newest ``n`` samples (stream indices
        ``end_ - n`` to ``end_``)."""
        if self._forward is None:
            return np.zeros((0, 0))
        fwd = self._forward.view()[-int(n):]
        rev = fwd[::-1]
        y, _ = sosfilt(self.sos, rev, axis=0, zi=self._zi_unit[:, :, None] * rev[0][None, None, :])
        return y[::-1]


class Window:
    """The newest ``capacity`` rows of a stream (at most 2 x capacity held): ``append``, ``view``.

    ``start_`` is the stream index of the first row held, so a row keeps its stream index."""

    def __init__(self, capacity: int, width: int):
        self.capacity = int(capacity)
        self._buf = np.zeros((2 * self.capacity, width))
        self.n_ = 0
        self.start_ = 0

    def append(self, rows: np.ndarray) -> None:
        rows = np.asarray(rows, dtype=float).reshape(-1, self._buf.shape[1])
        if len(rows) > self.capacity:
            self.start_ += self.n_ + len(rows) - self.capacity
            self._buf[:self.capacity] = rows[-self.capacity:]
            self.n_ = self.capacity
            return
        if self.n_ + len(rows) > len(self._buf):
            keep = self.capacity - len(rows)
            self._buf[:keep] = self._buf[self.n_ - keep:self.n_]
            self.start_ += self.n_ - keep
            self.n_ = keep
        self._buf[self.n_:self.n_ + len(rows)] = rows
        self.n_ += len(rows)

    def view(self) -> np.ndarray:
        """(held, width) the rows held, oldest first (a view: copy before keeping it)."""
        return self._buf[:self.n_]

    @property
    def end_(self) -> int:
        """The stream index after the newest row."""
        return self.start_ + self.n_

    def nbytes(self) -> int:
        return int(self._buf.nbytes)
