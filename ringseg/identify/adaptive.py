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


def jaw_events(time: np.ndarray, jaws: list[np.ndarray], min_dwell_s: float = 0.0) -> np.ndarray:
    """Sorted times (s) where any of ``jaws`` closes or opens, by
    :func:`ringseg.fluents.kinematic.jaw_closed`. ``jaws``: (n,) each, in rad, low-passed (the
    segmentation's filter, the kinematic source's 1.5 Hz by default); a jaw that never moves, or
    has a NaN, gives none. ``time``: (n,) s. ``min_dwell_s``: two consecutive events of one jaw
    closer than this (s) are both dropped (0: every event kept)."""
    params = KinematicParams()
    time = np.asarray(time, dtype=float)
    out: list[float] = []
    for jaw in jaws:
        jaw = np.asarray(jaw, dtype=float)
        if len(jaw) < 2 or not np.isfinite(jaw).all():
            continue
        closed = closed_lowpassed(jaw, params)
        events = time[1:][closed[1:] != closed[:-1]]
        if len(events) > 1:
            blip = np.diff(events) < min_dwell_s  # the state between two events lasts under min_dwell_s
            events = events[~(np.r_[blip, False] | np.r_[False, blip])]
        out.extend(events)
    return np.sort(np.asarray(out, dtype=float))
