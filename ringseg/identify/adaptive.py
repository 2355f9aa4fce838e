"""Changepoint anchors read from the recording's own signals, for recordings without camera fluents.

:func:`jaw_events`: the times each jaw closes or opens, by the hysteresis rule of
:func:`ringseg.fluents.kinematic.jaw_closed` on the recording's own jaw range (no constant of a
task's). A grasp or a release is where a manipulation starts or ends, so with
``SegmentationParams.anchors="jaw-only"`` the events are the changepoints' candidates. With
``min_dwell_s``, a state the jaw leaves again sooner (a blip: closed and reopened, or opened and
closed, within the shortest action) changes nothing that lasts, and both its events are dropped.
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


def jaw_events(time: np.ndarray, jaws: list[np.ndarray], min_dwell_s: float = 0.0) -> np.ndarray:
    """Sorted times (s) where any of ``jaws`` ((n,) each, rad, low-passed) closes or opens, by
    :func:`jaw_transitions` (``time``, ``min_dwell_s`` as there)."""
    out = [jaw_transitions(time, jaw, min_dwell_s)[0] for jaw in jaws]
    return np.sort(np.concatenate(out)) if out else np.zeros(0)


def event_kind(arm: str, closing: bool) -> str:
    """The name of a kind of jaw event: ``"<arm> closes"`` or ``"<arm> opens"``."""
    return f"{arm} {'closes' if closing else 'opens'}"
