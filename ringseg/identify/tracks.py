"""Segmentation tracks: one timeline over both arms (the paper) or one per arm when both act at once.

Algorithm 1 cuts a trace at the union of the 16 features' changepoints, so when both PSMs work at
the same time (Test C's ``simultaneous`` execution) one arm's grasp cuts through the other arm's
move, and every segment holds two arms' actions but gets one label. With ``tracks="apart"`` each
arm is segmented on its own 8 features, its changepoints filtered by its own fluents (its segments'
f2: those and the rings on pegs), and its segments are that arm's actions (``arms`` = that arm in
``result.json``); ``"auto"`` does so only for a trace in which both tools move at once for a large
part of the time either moves.

The test is kinematic and label-free: a tool *moves* at a sample when its low-passed Cartesian
speed exceeds ``speed_mps``; the trace is bimanual when the time both move is more than
``fraction`` of the time either moves.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ringseg.core.model import Signature, arm_columns
from ringseg.fluents.registry import match_atom
from ringseg.identify.signal import tool_speeds


def moving_together(time: np.ndarray, values: np.ndarray, speed_mps: float, cutoff_hz: float,
                    filter_order: int = 2, speeds: np.ndarray | None = None) -> float:
    """The fraction of the time either tool moves during which both do (0 when neither moves, or
    when the trace is too short to low-pass).

    Args:
        time: (n,) seconds, strictly increasing.
        values: (n, 16) signature in its own units (m for positions); NaN positions never move.
        speed_mps: a tool moves when its low-passed speed exceeds this (m/s).
        cutoff_hz: low-pass cut-off applied to the positions first (Hz).
        speeds: (n, 2) tool speeds (m/s) already computed by
            :func:`ringseg.identify.signal.tool_speeds` for these values and cut-off, or None.
    """
    if speeds is None:
        speeds = tool_speeds(time, values, cutoff_hz, filter_order)
    if speeds is None:  # too short to filter: segmentation names the problem
        return 0.0
    moving = speeds > speed_mps
    either = int((moving[:, 0] | moving[:, 1]).sum())
    return float((moving[:, 0] & moving[:, 1]).sum()) / either if either else 0.0


def track_slots(signature: Signature, tracks: str, speed_mps: float, fraction: float,
                cutoff_hz: float, speeds: np.ndarray | None = None) -> list[int | None]:
    """Which tracks to segment: ``[None]`` (one timeline over both arms) or ``[0, 1]`` (per arm slot).
    ``speeds``: the signature's tool speeds (m/s, :func:`ringseg.identify.signal.tool_speeds`), if known."""
    if tracks == "joint":
        return [None]
    if tracks == "apart":
        return [0, 1]
    together = moving_together(signature.time, signature.values, speed_mps, cutoff_hz, speeds=speeds)
    return [0, 1] if together > fraction else [None]


def arm_signature(signature: Signature, slot: int, copy: bool = True) -> Signature:
    """The signature with the other arm's 8 features held at their first value (idle: no changepoint,
    zeros in f1, False in f3), so Algorithm 1 sees one arm only. ``copy=False``: in ``signature``'s
    own (n, 16) float array, when nothing else reads it."""
    values = np.array(signature.values, dtype=float, copy=copy)
    other = arm_columns(1 - slot)
    values[:, other] = values[0, other]
    return Signature(signature.time, values, signature.arms, signature.missing)


def arm_atoms(atoms: Sequence[tuple] | frozenset | None, arm: str) -> frozenset | None:
    """The fluents about ``arm`` alone: the atoms of per-arm kinds (``FluentKind.per_arm``) whose arm
    is ``arm``; None stays None. ``on(ring, peg)`` names no arm and ``reachable`` depends on where
    the other arm is (the nearer arm in y), so neither is a per-arm kind."""
    if atoms is None:
        return None
    out = set()
    for a in atoms:
        m = match_atom(a)
        if m.kind.per_arm and m.arm == arm:
            out.add(a)
    return frozenset(out)


class ArmFluents:
    """A fluent source seen by one arm's track.

    Called, it gives the wrapped source's fluents about ``arm`` only (:func:`arm_atoms`), for the
    changepoint filter: the other arm's grasps, and the rings it places, must not keep this arm's
    changepoints. :meth:`features_atoms` gives a segment's f2 atoms: the arm's own fluents (the other
    arm acts on its own, its state says nothing of this arm's action) and the atoms that name no arm,
    the scene's such as ``on(ring, peg)`` (f2 counts rings on pegs in every segment, so a track's
    segments compare with one timeline's).
    ``prefetch`` is passed on to the wrapped source when it has one."""

    def __init__(self, source, arm: str):
        self.source = source
        self.arm = arm
        self._read: dict[float, frozenset | None] = {}
        if callable(getattr(source, "prefetch", None)):
            self.prefetch = source.prefetch

    def __call__(self, t: float) -> frozenset | None:
        atoms = self.source(t)
        self._read[float(t)] = None if atoms is None else frozenset(atoms)
        return arm_atoms(atoms, self.arm)

    def features_atoms(self, t: float) -> frozenset | None:
        """The f2 atoms at ``t`` s, a time already read (a segment's start); None without a frame."""
        atoms = self._read[float(t)]
        if atoms is None:
            return None
        return arm_atoms(atoms, self.arm) | {a for a in atoms if not match_atom(a).arms}
