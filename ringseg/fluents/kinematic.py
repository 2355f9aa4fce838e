"""Fluents from kinematics alone (``--frames kinematic``): task-independent atoms read from a trace's
own jaw and tool positions, for recordings without a camera.

Atoms (the kinds are in :mod:`ringseg.fluents.kinematic_rules`):

- ``closed_gripper(arm)``: the jaw is closed. The jaw's convention (angle, offset, sign of the
  reading) differs between recordings (dVRK: total opening in rad; JIGSAWS: a gripper angle that is
  negative when closed), so the rule reads the recording's own jaw range: ``lo``, ``hi`` the 2nd and
  98th percentiles of the low-passed jaw; the jaw closes when it falls below
  ``lo + close_fraction * (hi - lo)`` and opens when it rises above ``lo + open_fraction * (hi - lo)``
  (hysteresis at the thirds of the range: a jaw hovering at one threshold does not chatter; the rule
  of :func:`ringseg.skills.motion.jaw_closed` too). A jaw whose range is below
  ``min_jaw_range_rad`` never moves: never closed.
- ``holding(arm)``: closed on an object: the jaw's last motion was closing and it settled
  (``|d jaw/dt|`` below ``settled_rad_s``) more than ``holding_margin_rad`` above the recording's
  empty-closed angle (its 1st percentile) and below the open threshold: it stopped short of closing.
- ``still(arm)``: the tool's low-passed speed is below ``still_mps`` (m/s), the same 10 mm/s under
  which identification counts a tool as not moving (``SegmentationParams.track_speed_mps``).

Each state is computed once per trace on all samples (O(n)); ``fluents_at(t)`` reads the sample at or
before ``t``. Only :mod:`ringseg.core` and scipy are used.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.signal import butter, sosfiltfilt

from ringseg.core.errors import ParameterError
from ringseg.core.model import Trace

#: The atoms the kinematic source can give, by kind name.
KINEMATIC_ATOMS: tuple[str, ...] = ("closed_gripper", "holding", "still")


@dataclass(frozen=True)
class KinematicParams:
    """The kinematic atoms' rules (see the module docstring).

    Attributes:
        atoms: which kinds the source gives (of :data:`KINEMATIC_ATOMS`).
        close_fraction, open_fraction: hysteresis thresholds as fractions of the jaw's 2-98 %
            range (0 < close < open < 1).
        min_jaw_range_rad: a jaw whose 2-98 % range is below this (rad) never moves.
        holding_margin_rad: closed more than this (rad) above the empty-closed angle is holding.
        settled_rad_s: the jaw is settled below this |velocity| (rad/s).
        still_mps: a tool slower than this (m/s) is still.
        cutoff_hz: low-pass of jaw and positions (Hz; the segmentation's 1.5 Hz).
    """

    atoms: tuple[str, ...] = ("closed_gripper",)
    close_fraction: float = 1 / 3
    open_fraction: float = 2 / 3
    min_jaw_range_rad: float = 0.05
    holding_margin_rad: float = 0.1
    settled_rad_s: float = 0.1
    still_mps: float = 0.01
    cutoff_hz: float = 1.5

    def check(self) -> None:
        """Raise :class:`ParameterError` for a value outside its range."""
        for a in self.atoms:
            if a not in KINEMATIC_ATOMS:
                raise ParameterError("kinematic atoms", f"expected some of {', '.join(KINEMATIC_ATOMS)}, got {a!r}")
        if not 0.0 < self.close_fraction < self.open_fraction < 1.0:
            raise ParameterError("close_fraction/open_fraction", f"expected 0 < close < open < 1, got "
                                 f"{self.close_fraction}, {self.open_fraction}")
        for name in ("min_jaw_range_rad", "holding_margin_rad", "settled_rad_s", "still_mps", "cutoff_hz"):
            if not getattr(self, name) > 0:
                raise ParameterError(name, f"expected > 0, got {getattr(self, name)}")


@lru_cache(maxsize=16)
def _design(cutoff_hz: float, fs: float) -> np.ndarray:
    return butter(2, cutoff_hz, fs=fs, output="sos")


def lowpass(time: np.ndarray, x: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Zero-phase Butterworth order 2 low-pass of ``x`` ((n,) or (n, k)) along time (s); ``x`` as is
    when the trace is too short to filter."""
    fs = round(1.0 / float(np.median(np.diff(time))), 6)
    sos = _design(min(cutoff_hz, 0.45 * fs), fs)
    if len(time) <= 3 * (2 * len(sos) + 1):
        return np.asarray(x, dtype=float)
    return sosfiltfilt(sos, x, axis=0)


def hysteresis(x: np.ndarray, low: float, high: float) -> np.ndarray:
    """(n,) Booleans: True from where ``x`` falls below ``low`` until it rises above ``high``
    (starts True when ``x[0] < (low + high) / 2``)."""
    x = np.asarray(x, dtype=float)
    if not len(x):
        return np.zeros(0, dtype=bool)
    event = np.where(x < low, 1, np.where(x > high, 0, -1))  # 1 closes, 0 opens, -1 keeps the state
    event[0] = event[0] if event[0] >= 0 else int(x[0] < (low + high) / 2)
    where = np.where(event >= 0, np.arange(len(x)), 0)
    return event[np.maximum.accumulate(where)].astype(bool)


def jaw_closed(time: np.ndarray, jaw: np.ndarray, params: KinematicParams) -> np.ndarray:
    """(n,) the jaw closed, by the hysteresis rule on the recording's own jaw range (rad)."""
    j = lowpass(time, np.asarray(jaw, dtype=float), params.cutoff_hz)
    lo, hi = np.percentile(j, [2, 98])
    if hi - lo < params.min_jaw_range_rad:
        return np.zeros(len(j), dtype=bool)
    return hysteresis(j, lo + params.close_fraction * (hi - lo), lo + params.open_fraction * (hi - lo))


def jaw_holding(time: np.ndarray, jaw: np.ndarray, params: KinematicParams) -> np.ndarray:
    """(n,) closed on an object: the jaw's last motion was closing, it settled (``|d jaw/dt|`` below
    ``settled_rad_s``) more than ``holding_margin_rad`` above the empty-closed angle (its 1st
    percentile, rad) and below the open threshold of :func:`jaw_closed`."""
    j = lowpass(time, np.asarray(jaw, dtype=float), params.cutoff_hz)
    v = np.gradient(j, time)
    settled = np.abs(v) < params.settled_rad_s
    moving = np.flatnonzero(~settled)
    last = np.zeros(len(j), dtype=int)  # index of the last moving sample at or before each sample
    if len(moving):
        last = moving[np.maximum(np.searchsorted(moving, np.arange(len(j)), side="right") - 1, 0)]
    closing = (v[last] < 0) & (last <= np.arange(len(j)))
    lo, hi = np.percentile(j, [2, 98])
    empty = float(np.percentile(j, 1))
    return settled & closing & (j > empty + params.holding_margin_rad) & (j < lo + params.open_fraction * (hi - lo))


def tool_still(time: np.ndarray, position: np.ndarray, params: KinematicParams) -> np.ndarray:
    """(n,) the tool's low-passed speed below ``still_mps``; ``position`` (n, 3) m."""
    p = lowpass(time, np.asarray(position, dtype=float), params.cutoff_hz)
    return np.linalg.norm(np.gradient(p, time, axis=0), axis=1) < params.still_mps


class KinematicFluents:
    """A fluent source ``fluents_at(t) -> frozenset | None`` from a trace's kinematics (module docstring).

    Attributes:
        states: (atom kind, arm) -> (n,) Booleans, computed at construction.
        frames: how many times it was asked; missing: always 0.
    """

    missing = 0
    max_offset_s = 0.0
    perceives = False

    def __init__(self, trace: Trace, params: KinematicParams | None = None):
        self.params = params or KinematicParams()
        self.params.check()
        self.time = np.asarray(trace.time, dtype=float)
        if len(self.time) < 2:
            raise ParameterError(f"{trace.source.path}: time", "the kinematic source needs two samples or more")
        self.states: dict[tuple[str, str], np.ndarray] = {}
        for name, arm in sorted(trace.arms.items()):
            if arm.jaw is not None and np.isfinite(arm.jaw).all():
                if "closed_gripper" in self.params.atoms:
                    self.states["closed_gripper", name] = jaw_closed(self.time, arm.jaw, self.params)
                if "holding" in self.params.atoms:
                    self.states["holding", name] = jaw_holding(self.time, arm.jaw, self.params)
            if "still" in self.params.atoms and arm.position is not None and np.isfinite(arm.position).all():
                self.states["still", name] = tool_still(self.time, arm.position, self.params)
        self.frames = 0

    def __call__(self, t: float) -> frozenset | None:
        """The atoms holding at the sample at or before ``t`` (s); None when the trace has none of the
        quantities the atoms need (no jaw: nothing is known, so the fluent filter keeps every changepoint)."""
        self.frames += 1
        if not self.states:
            return None
        i = max(int(np.searchsorted(self.time, t, side="right")) - 1, 0)
        return frozenset((kind, arm) for (kind, arm), on in self.states.items() if on[i])


def kinematic_sources(traces: list[Trace], params: KinematicParams | None = None) -> list[KinematicFluents]:
    """One :class:`KinematicFluents` per trace."""
    return [KinematicFluents(t, params) for t in traces]
