"""Perform a scenario in the twin, the way a person would, and return the labelled trace.

The planner gives the actions; for each one, the operator profile draws a duration and the motion
builders make the jaw-pivot path (board frame) and jaw profile; inverse kinematics turns it into
joints; the twin's :class:`~twin.world.World` replays every sample, so rings move by the twin's own
grasp, release and fall rules, never by this script. The labels come from the plan: one segment per
action on the arm that acts. After every action the world's ring states are compared with what the
plan expects (:attr:`Execution.checks`).

Sequential scenarios tile the timeline with segments; in a ``simultaneous`` scenario each arm runs
its own plan at the same time, so the two arms' segments overlap. In ``fallen``, the gripper of the
slipping ring loosens in the middle of its move to the peg: the ring falls by the twin's physics, the
operator stops, and the rest is planned again from the world's state.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from ringseg.core.errors import ParameterError
from ringseg.core.model import JAW_CLOSED_RAD, Provenance, RGBDFrame, Segment, Trace
from twin import motion as mo
from twin.action_motion import ActionMotions
from twin.arm_samples import RATE_HZ, ArmSamples, arm_trace
from twin.execution import Execution, ExecutionError
from twin.kinematics import fk
from twin.operators import Operator, get_operator
from twin.planner import Action, check_plan, plan
from twin.scenarios import Scenario, arm_y
from twin.world import World

#: Away from grasps, releases and falls the world is updated every COARSE samples.
COARSE = 10
#: Longest wait for a released ring to come to rest (s).
SETTLE_MAX_S = 2.5


class _Runner:
    """Holds the world, both arms and the labels while a scenario is performed."""

    def __init__(self, scenario: Scenario, op: Operator, rng: np.random.Generator, world: World,
                 frames_hz: float | None = None):
        self.sc, self.scene, self.op, self.rng, self.world = scenario, scenario.scene, op, rng, world
        self.ay = arm_y(self.scene)
        self.arms: dict[str, ArmSamples] = {}
        for name, T in self.scene.board_from_rcm.items():
            side = np.sign(T[1, 3]) or 1.0
            p = np.array([rng.uniform(-0.01, 0.01), side * rng.uniform(0.035, 0.05), rng.uniform(0.05, 0.06)])
            start = mo.ArmState(p, mo.tool_rotation(T, p, 0.3), 0.0)
            self.arms[name] = ArmSamples(name, np.asarray(T, float), start, op, rng)
        self.motions = ActionMotions(self.scene, op, rng, world, self.arms)
        self.segments: list[Segment] = []
        self.actions: list[Action] = []
        self.checks: list[tuple[int, str, str, str]] = []
        self.k = 0  # world sample index
        self.frames: list[RGBDFrame] = []
        self.frame_every = 0 if not frames_hz else max(1, int(round(RATE_HZ / frames_hz)))
        self._falling = False
        self._last_jaw = {a: float(arm.jaw[0][0]) for a, arm in self.arms.items()}
        self._feed_world(0, {a: arm.q[0][0] for a, arm in self.arms.items()},
                         {a: arm.jaw[0][0] for a, arm in self.arms.items()}, dt=0.0)
        if self.frame_every:
            self._shoot(0)

    # -------------------------------------------------------------------------------- world
    def _feed_world(self, k: int, q: Mapping[str, np.ndarray], jaw: Mapping[str, float], dt: float) -> None:
        for a in self.arms:
            self.world.set_arm(a, q[a], jaw[a])
        self.world.step(dt)

    def _advance(self, chunks: Mapping[str, tuple[mo.Motion, np.ndarray]]) -> None:
        """Replay the next samples in the world, only as finely as needed: every sample around a jaw
        crossing pi/8 (where the twin grasps or releases) and while a ring falls, else every
        ``COARSE`` samples (held rings follow rigidly, so nothing happens in between)."""
        n = len(next(iter(chunks.values()))[0])
        must = np.zeros(n, dtype=bool)
        must[::COARSE] = True
        must[-1] = True
        for a, (m, _) in chunks.items():
            jaw = np.concatenate([[self._last_jaw[a]], m.jaw])
            closed = jaw < JAW_CLOSED_RAD
            for j in np.flatnonzero(closed[1:] != closed[:-1]):
                must[max(0, j - 1):j + 2] = True
            self._last_jaw[a] = float(m.jaw[-1])
        shot = np.zeros(n, dtype=bool)
        if self.frame_every:
            shot[(self.k + 1 + np.arange(n)) % self.frame_every == 0] = True
        last = -1
        for j in range(n):
            if not (must[j] or shot[j] or self._falling):
                continue
            self._feed_world(self.k + j, {a: c[1][j] for a, c in chunks.items()},
                             {a: float(c[0].jaw[j]) for a, c in chunks.items()}, (j - last) / RATE_HZ)
            last = j
            self._falling = any(st == "falling" for _, st in self.world.ring_states().values())
            if shot[j]:
                self._shoot(self.k + j + 1)
        self.k += n

    def _shoot(self, k: int) -> None:
        self.frames.append(dataclasses.replace(self.world.render(), time=k / RATE_HZ))

    # -------------------------------------------------------------------------------- one action
    def run_action(self, act: Action, prev: Action | None, slip: bool = False) -> bool:
        """Perform ``act`` (sequentially); True when the ring slipped (``slip``) and the plan must be redone."""
        k0 = self.k
        m, extra = self.motions.motion(act, prev)
        slipped = False
        if slip:
            m, slipped = self.motions.with_slip(act, m)
        chunks = {act.arm: (m, self.arms[act.arm].append(m))}
        for name, arm in self.arms.items():
            if name != act.arm:
                om = (extra or {}).get(name) or mo.hold(arm.state, len(m), RATE_HZ)
                chunks[name] = (om, arm.append(om))
        self._advance(chunks)
        if act.action == "release" and act.ring is not None or slipped:
            self._settle(act.ring)
        self.segments.append(Segment(k0 / RATE_HZ, self.k / RATE_HZ, act.arm, act.action, act.object, act.color))
        self.actions.append(act)
        return slipped

    def _settle(self, ring: str | None) -> None:
        """Keep both arms still (the operator watches) until a released ring is at rest."""
        waited = 0
        while any(st == "falling" for _, st in self.world.ring_states().values()) and waited < SETTLE_MAX_S * RATE_HZ:
            n = 10
            chunks = {}
            for name, arm in self.arms.items():
                om = mo.hold(arm.state, n, RATE_HZ)
                chunks[name] = (om, arm.append(om))
            self._advance(chunks)
            waited += n

    def check(self, expected: Mapping[str, str]) -> None:
        world = self.world.ring_states()
        for ring, st in expected.items():
            self.checks.append((len(self.segments) - 1, ring, st, world[ring][1]))

    def layout_now(self) -> dict[str, str | tuple[float, float]]:
        out: dict[str, str | tuple[float, float]] = {}
        for ring, (T, st) in self.world.ring_states().items():
            if st.startswith("peg:"):
                out[ring] = st[4:]
            elif st == "base":
                out[ring] = (float(T[0, 3]), float(T[1, 3]))
            else:
                raise ExecutionError(f"ring {ring}", f"expected at rest before planning again, found {st}")
        return out

    # -------------------------------------------------------------------------------- simultaneous
    def run_parallel(self, per_arm: Mapping[str, list[Action]]) -> None:
        """Each arm performs its own actions at the same time (no hand-over between them)."""
        queues = {a: list(acts) for a, acts in per_arm.items()}
        pending: dict[str, list] = {a: [] for a in self.arms}  # [motion, q, next index, start k, action]
        prev: dict[str, Action | None] = {a: None for a in self.arms}
        while any(queues.values()) or any(pending.values()):
            for a in self.arms:
                if not pending[a] and queues.get(a):
                    act = queues[a].pop(0)
                    m, _ = self.motions.motion(act, prev[a])
                    pending[a] = [m, self.arms[a].append(m), 0, self.k, act]
                    prev[a] = act
            active = [a for a in self.arms if pending[a]]
            if not active:
                break
            n = min(len(pending[a][0]) - pending[a][2] for a in active)
            chunks = {}
            for a in self.arms:
                if pending[a]:
                    m, q, i = pending[a][:3]
                    chunks[a] = (mo.Motion(m.p[i:i + n], m.R[i:i + n], m.jaw[i:i + n]), q[i:i + n])
                    pending[a][2] += n
                else:
                    om = mo.hold(self.arms[a].state, n, RATE_HZ)
                    chunks[a] = (om, self.arms[a].append(om))
            self._advance(chunks)
            for a in active:
                m, q, i, k0, act = pending[a]
                if i >= len(m):
                    self.segments.append(Segment(k0 / RATE_HZ, self.k / RATE_HZ, a, act.action, act.object, act.color))
                    self.actions.append(act)
                    pending[a] = []
        self._settle(None)

    # -------------------------------------------------------------------------------- trace
    def trace(self, label: str) -> tuple[Trace, dict[str, np.ndarray]]:
        n = self.k + 1
        arms, pivots = {}, {}
        for name, arm in self.arms.items():
            q, jaw = arm.arrays()
            if len(q) != n:
                raise ExecutionError(name, f"internal: {len(q)} joint samples for {n} times")
            arms[name] = arm_trace(name, q, jaw, arm.T_rcm)
            pivots[name] = arm.T_rcm[None] @ fk(q)
        segs = tuple(sorted(self.segments, key=lambda g: (g.start, g.arm)))
        return Trace(time=np.arange(n) / RATE_HZ, arms=arms, segments=segs,
                     source=Provenance(path=label, format="memory")), pivots


def execute(scenario: Scenario, operator: str = "intermediate", seed: int = 0,
            frames_hz: float | None = None) -> Execution:
    """Perform ``scenario`` in the twin with the ``operator`` profile; deterministic in ``seed``.

    ``frames_hz``: also render the scene camera at this rate (RGB-D frames in ``Execution.frames``).
    """
    if frames_hz is not None and not (np.isfinite(frames_hz) and 0 < frames_hz <= RATE_HZ):
        raise ParameterError("--frames-hz", f"expected a camera rate in (0, {RATE_HZ:g}] Hz, got {frames_hz!r}")
    op = get_operator(operator)
    rng = np.random.default_rng([seed, 7919])
    scene = scenario.scene
    ay = arm_y(scene)
    with World(scene) as world:
        run = _Runner(scenario, op, rng, world, frames_hz=frames_hz)
        actions = plan(scene.layout, scene.pegs, ay, rng=rng)
        if scenario.simultaneous:
            per_arm: dict[str, list[Action]] = {}
            for act in actions:
                per_arm.setdefault(act.arm, []).append(act)
            if any(a.action == "move_center" for a in actions):
                raise ExecutionError(scenario.name, "a simultaneous execution cannot hand rings over")
            run.run_parallel(per_arm)
            states = check_plan(scene.layout, actions, scene.pegs, ay)
            world_now = world.ring_states()
            for ring, st in states[-1].items():
                run.checks.append((len(run.segments) - 1, ring, st, world_now[ring][1]))
        else:
            _run_sequential(run, actions, scenario)
        final = {r: st for r, (_, st) in world.ring_states().items()}
    trace, pivots = run.trace(f"<twin {scenario.name} {operator} seed {seed}>")
    ex = Execution(trace=trace, scenario=scenario, operator=operator, seed=seed, actions=run.actions,
                   checks=run.checks, final=final, pivot=pivots, frames=run.frames)
    if ex.disagreements:
        i, ring, want, got = ex.disagreements[0]
        raise ExecutionError(f"{scenario.name} seed {seed} segment {i}",
                             f"ring {ring} is {got} in the twin, the plan expects {want}")
    bad = {r: st for r, st in final.items() if st != f"peg:{r}"}
    if bad:
        raise ExecutionError(f"{scenario.name} seed {seed}", f"rings not on their own peg at the end: {bad}")
    return ex


def _run_sequential(run: _Runner, actions: list[Action], scenario: Scenario) -> None:
    scene = scenario.scene
    ay = arm_y(scene)
    slip_pending = scenario.slip
    layout = dict(scene.layout)
    while True:
        states = check_plan(layout, actions, scene.pegs, ay)
        prev: Action | None = run.actions[-1] if run.actions else None
        replan = False
        for act, expected in zip(actions, states):
            slip = slip_pending is not None and act.action == "move_peg" and act.ring == slip_pending
            slipped = run.run_action(act, prev, slip=slip)
            prev = act
            if slipped:
                slip_pending = None
                layout = run.layout_now()  # where the twin's physics put it: the base (or, rarely, a peg)
                for ring, (_, st) in run.world.ring_states().items():
                    if st.startswith("held:"):
                        raise ExecutionError(f"ring {ring}", f"expected no ring held after the slip, found {st}")
                run.motions.base_rings = {r for r, w in layout.items() if not isinstance(w, str)}
                actions = plan(layout, scene.pegs, ay, open_grippers=False, last_arm=act.arm, rng=run.rng)
                # what the labels that follow imply: picked up again from the base (no extract) or from a peg
                again = [a for a in actions if a.ring == act.ring]
                run.check({act.ring: "base" if not any(a.action == "extract" for a in again[:3])
                           else f"peg:{layout[act.ring]}"})
                replan = True
                break
            run.check(expected)
        if not replan:
            return
