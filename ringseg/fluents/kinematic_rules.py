"""The kinds only kinematics give (``--frames kinematic``, :mod:`ringseg.fluents.kinematic`):
``holding(arm)`` (the jaw closed on an object), ``still(arm)`` (the tool not moving) and
``near(arm, arm2)`` (the two tools close together, e.g. a hand-over).

They are read from a trace's own samples (a jaw that settled, a speed, the tools' distance), not from
one instant's object poses, so their rule over an :class:`~ringseg.fluents.kind.Instant` gives no
atom: camera sources never produce them. None is in f2 (the paper's f2 is kept as it is);
``holding`` and ``still`` are per arm, ``near`` names a pair.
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
    FluentKind("near", (AtomForm(("near", "{arm}", "{arm2}")),), from_trace_only, in_f2=False),
)
