"""Changepoint anchors read from the recording's own signals, for recordings without camera fluents.

:func:`jaw_transitions`: the times a jaw closes or opens, by the hysteresis rule of
:func:`ringseg.fluents.kinematic.jaw_closed` on the recording's own jaw range (no constant of a
task's). A grasp or a release is where a manipulation starts or ends, so with
``SegmentationParams.anchors="jaw-only"`` the events are the changepoints' candidates. With
``min_dwell_s``, a state the jaw leaves again sooner (a blip: closed and reopened, or opened and
closed, within the shortest action) changes nothing that lasts, and both its events are dropped.
:func:`signature_jaw_events` gives both jaws' events of a signature, each with its kind
(:func:`event_kind`, ``"PSM2 closes"``).
"""

from __future__ import annotations

import numpy as np

from ringseg.fluents.kinematic import KinematicParams, closed_lowpassed


def jaw_transitions(time: np.ndarray, jaw: np.ndarray, min_dwell_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """One jaw's events: ``(times, closing)``, the (k,) times (s) where it closes or opens by
    :func:`ringseg.fluents.kinematic.jaw_closed` and (k,) True where the event is a closing.
    ``jaw``: (n,) rad, low-passed; one that never moves, or has a NaN, gives none. ``time``: (n,) s.
    ``min_dwell_s``: two consecutive events closer than this (s) are both dropped (0: every event kept)."""
    time = np.asarray(time, dtype=float)
    jaw = np.asarray(jaw, dtype=float)
    if len(jaw) < 2 or not np.isfinite(jaw).all():
        return np.zeros(0), np.zeros(0, dtype=bool)
    closed = closed_lowpassed(jaw, KinematicParams())
    at = np.flatnonzero(closed[1:] != closed[:-1]) + 1
    events, closing = time[at], closed[at]
    if len(events) > 1:
        blip = np.diff(events) < min_dwell_s  # the state between two events lasts under min_dwell_s
        keep = ~(np.r_[blip, False] | np.r_[False, blip])
        events, closing = events[keep], closing[keep]
    return events, closing


def event_kind(arm: str, closing: bool) -> str:
    """The name of a kind of jaw event: ``"<arm> closes"`` or ``"<arm> opens"``."""
    return f"{arm} {'closes' if closing else 'opens'}"


def jaw_scales(values: np.ndarray) -> list[float]:
    """Each jaw column's (7, 15) max |value| (rad) of an (n, 16) signature's raw ``values``: what
    :func:`ringseg.identify.signal.preprocess` divides the jaw by (NaN for a jaw the recording lacks)."""
    return [float(np.abs(values[:, j]).max()) for j in range(7, values.shape[1], 8)]


def signature_jaw_events(time: np.ndarray, filtered: np.ndarray, scales: list[float], arms: tuple[str, str],
                         min_dwell_s: float) -> list[tuple[int, np.ndarray, list[str]]]:
    """Each jaw's lasting events in the (n, 16) normalised, low-passed signature ``filtered``:
    ``(column, (k,) times in s, their kinds)`` per jaw column, the jaw back in rad by its ``scales``
    (:func:`jaw_scales`), found by :func:`jaw_transitions` with ``min_dwell_s``; a kind is
    :func:`event_kind` of the column's arm in ``arms``."""
    out = []
    for j, m in zip(range(7, filtered.shape[1], 8), scales):
        times, closing = jaw_transitions(time, filtered[:, j] * m, min_dwell_s)
        out.append((j, times, [event_kind(arms[j // 8], bool(c)) for c in closing]))
    return out
