"""The kinds only kinematics give (``--frames kinematic``, :mod:`ringseg.fluents.kinematic`):
``holding(arm)`` (the jaw closed on an object) and ``still(arm)`` (the tool not moving).

Both are read from a trace's samples over time (a jaw that settled, a speed), not from one instant's
object poses, so their rule over an :class:`~ringseg.fluents.kind.Instant` gives no atom: camera
sources never produce them. Neither is in f2 (the paper's f2 is kept as it is); both are per arm.
"""

from __future__ import annotations

from collections.abc import Iterator

from ringseg.fluents.kind import AtomForm, FluentKind, Instant


def from_trace_only(s: Instant) -> Iterator[dict[str, str]]:
    """No atom at an instant: the kind is computed from the trace (:mod:`ringseg.fluents.kinematic`)."""
    return iter(())


KINEMATIC_KINDS: tuple[FluentKind, ...] = (
    FluentKind("holding", (AtomForm(("holding", "{arm}")),), from_trace_only, in_f2=False, per_arm=True),
    FluentKind("still", (AtomForm(("still", "{arm}")),), from_trace_only, in_f2=False, per_arm=True),
)
