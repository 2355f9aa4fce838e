"""What performing a scenario in the twin gives: :class:`Execution`, and :class:`ExecutionError` when the
twin did not do what the plan expected."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ringseg.core.errors import RingsegError
from ringseg.core.model import RGBDFrame, Trace
from twin.planner import Action
from twin.scenarios import Scenario


class ExecutionError(RingsegError):
    """The twin did not do what the plan expected (a ring not grasped, not on its peg ...)."""


@dataclass
class Execution:
    """One performed scenario.

    Attributes:
        trace: both arms at ``RATE_HZ`` (joints, jaw, board-frame and RCM-frame poses) with ``segments``.
        scenario, operator, seed: what was performed.
        actions: the actions performed, in the order of ``trace.segments``.
        checks: (segment index, ring, expected status, world status) after every action.
        final: ring -> world status at the end.
        pivot: arm -> (n, 4, 4) commanded jaw-pivot poses in the board frame (for noisy copies).
        frames: rendered RGB-D frames (when asked for), stamped on the trace's clock.
    """

    trace: Trace
    scenario: Scenario
    operator: str
    seed: int
    actions: list[Action]
    checks: list[tuple[int, str, str, str]]
    final: dict[str, str]
    pivot: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    frames: list[RGBDFrame] = field(repr=False, default_factory=list)

    @property
    def disagreements(self) -> list[tuple[int, str, str, str]]:
        """Checks where the world's ring state differs from the plan's."""
        return [c for c in self.checks if not agrees(c[2], c[3])]


def agrees(expected: str, actual: str) -> bool:
    """Whether a ring's ``actual`` world status is the plan's ``expected`` one (``held:PSM1|PSM2``: held
    by either arm)."""
    if expected.startswith("held:"):
        return actual in {f"held:{a}" for a in expected[5:].split("|")}
    return expected == actual
