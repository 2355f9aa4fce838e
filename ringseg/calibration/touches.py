"""Touch files and the named points of a scene, and the calibration of ``board_from_rcm`` from them.

A touch file (JSON ``.json`` or TOML ``.toml``) lists, per touch, the time span the jaw tip rests on
a point and the point::

    {"touches": [{"start": 2.0, "end": 3.0, "point": "red"},           # a peg tip, by peg id
                 {"start": 5.5, "end": 6.5, "point": "corner+-", "arm": "PSM2"}]}

Points (:func:`scene_point`): a peg id (its tip), ``corner<sx><sy>`` (a corner of the plate's top,
``sx``/``sy`` the signs of x and y, e.g. ``corner+-``), ``center`` (the plate's top centre). ``arm``
may be left out when the recording has one arm in the scene, or when the point is on one arm's half of
the board (:meth:`ringseg.io.scene.Scene.arm_for_point`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ringseg.calibration.rigid import rigid_fit, spread_off_line
from ringseg.core.errors import InputFileError, ParameterError, RingsegError
from ringseg.io.jsonfile import read_json_or_toml
from ringseg.io.scene import Scene

#: The largest residual (m) accepted per touched point. A touch puts the jaw tip on a peg's tip
#: (3 mm radius) or a corner within about a millimetre; the FK model is within 2 mm of the dVRK's
#: own reported pose; 5 mm (the scene check's margin) is past both, far below a wrong point (pegs are
#: 45 mm apart).
MAX_RESIDUAL_M = 0.005
#: The least RMS spread (m) of an arm's touched points off their best line (non-collinear points).
MIN_SPREAD_M = 0.005


class CalibrationError(RingsegError):
    """Calibration refused: too few or collinear points, or a residual over the bound."""


@dataclass(frozen=True)
class Touch:
    """The jaw tip of ``arm`` (None: decided from the scene) rests on ``point`` from ``start`` to ``end`` (s)."""

    start: float
    end: float
    point: str
    arm: str | None = None


def scene_point(scene: Scene, name: str) -> np.ndarray:
    """(3,) board-frame position (m) of a named point of ``scene`` (see the module's text)."""
    if name in scene.pegs:
        return scene.peg_tip(name)
    if name == "center":
        return np.zeros(3)
    if name.startswith("corner") and len(name) == 8 and set(name[6:]) <= {"+", "-"}:
        sx, sy = (1.0 if c == "+" else -1.0 for c in name[6:])
        return np.array([sx * scene.plate_size[0] / 2, sy * scene.plate_size[1] / 2, 0.0])
    raise ParameterError("point", f"{name!r} is not a point of the scene (a peg id: {', '.join(scene.pegs)}; "
                         "corner++, corner+-, corner-+, corner--; center)")


def scene_points(scene: Scene) -> dict[str, np.ndarray]:
    """Every named point of ``scene``: peg tips, plate corners, centre."""
    names = list(scene.pegs) + [f"corner{a}{b}" for a in "+-" for b in "+-"] + ["center"]
    return {n: scene_point(scene, n) for n in names}


def read_touches(path: str | Path) -> list[Touch]:
    """The touches of a touch file; :class:`InputFileError` naming the file and the touch at fault."""
    p = Path(path)
    obj = read_json_or_toml(p, InputFileError, "touch file")
    items = obj.get("touches") if isinstance(obj, dict) else None
    if not isinstance(items, list) or not items:
        raise InputFileError(f"{p}: field 'touches'", "expected a list of {start, end, point[, arm]}")
    out = []
    for i, t in enumerate(items):
        where = f"{p}: touches[{i}]"
        try:
            a, b, point = float(t["start"]), float(t["end"]), str(t["point"])
        except (KeyError, TypeError, ValueError):
            raise InputFileError(where, "expected start and end (s) and a point") from None
        if not a < b:
            raise InputFileError(where, f"expected start < end, got {a} and {b}")
        out.append(Touch(a, b, point, None if t.get("arm") is None else str(t["arm"])))
    return out


@dataclass(frozen=True)
class PointFit:
    """One touched point: its name, arm, the measured tip (board frame after the fit, m) and the residual (m)."""

    arm: str
    point: str
    start: float
    end: float
    residual_m: float


def touch_positions(tips_rcm: np.ndarray, time: np.ndarray, touch: Touch, where: str) -> np.ndarray:
    """(3,) the median jaw tip (RCM frame, m) of ``tips_rcm`` (n, 3) over the touch's span of ``time`` (n,) s."""
    m = (time >= touch.start) & (time <= touch.end)
    if not m.any():
        raise CalibrationError(where, f"touch {touch.point} at {touch.start}-{touch.end} s holds no sample "
                               f"(the recording spans {time[0]:.2f}-{time[-1]:.2f} s)")
    return np.median(tips_rcm[m], axis=0)


def calibrate(scene: Scene, tips_rcm: Mapping[str, np.ndarray], time: np.ndarray, touches: Sequence[Touch],
              max_residual_m: float = MAX_RESIDUAL_M, where: str = "calibrate") -> tuple[Scene, list[PointFit]]:
    """``scene`` with each touched arm's ``board_from_rcm`` solved by least-squares rigid registration of
    its touched jaw tips (``tips_rcm``: arm -> (n, 3) RCM frame, m, on ``time`` (n,) s) onto the
    touched points; and each point's residual. :class:`CalibrationError` (one line naming the worst
    point) for fewer than 3 non-collinear points of an arm, or a residual over ``max_residual_m``."""
    by_arm: dict[str, list[tuple[Touch, np.ndarray, np.ndarray]]] = {}
    for tch in touches:
        q = scene_point(scene, tch.point)
        arm = tch.arm
        if arm is None:
            arm = next(iter(tips_rcm)) if len(tips_rcm) == 1 else scene.arm_for_point(q)
        if arm not in tips_rcm:
            raise CalibrationError(where, f"touch {tch.point}: arm {arm} has no joints or RCM-frame pose in the recording")
        by_arm.setdefault(arm, []).append((tch, touch_positions(tips_rcm[arm], time, tch, where), q))
    poses = dict(scene.board_from_rcm)
    fits: list[PointFit] = []
    for arm, rows in by_arm.items():
        q = np.array([r[2] for r in rows])
        if len(rows) < 3 or spread_off_line(q) < MIN_SPREAD_M:
            raise CalibrationError(where, f"{arm}: {len(rows)} touched point(s) ({', '.join(r[0].point for r in rows)}) "
                                   "are fewer than 3 non-collinear points; touch at least 3 not on one line")
        T, res = rigid_fit(np.array([r[1] for r in rows]), q)
        poses[arm] = T
        fits += [PointFit(arm, r[0].point, r[0].start, r[0].end, float(e)) for r, e in zip(rows, res)]
    if not fits:
        raise CalibrationError(where, "no touches: no moment at which a tool rests on a point of the scene "
                               "(give a touch file, or record the tool resting on 3 or more pegs or corners)")
    worst = max(fits, key=lambda f: f.residual_m)
    if worst.residual_m > max_residual_m:
        raise CalibrationError(where, f"{worst.arm} touch of {worst.point} at {worst.start:.2f}-{worst.end:.2f} s "
                               f"is {1000 * worst.residual_m:.1f} mm from the fit (bound {1000 * max_residual_m:.0f} mm): "
                               "a wrong point or span, or the tool was not on it")
    return dataclasses.replace(scene, board_from_rcm=poses), fits
