"""The scene a recording was made in: board, pegs, rings and where they start, PSM RCM poses, camera.

File format (JSON, ``format: "ringseg-scene/1"``; see docs/twin.md)::

    {"format": "ringseg-scene/1",
     "board": {"plate_size_m": [0.20, 0.16, 0.01], "peg_radius_m": 0.003, "peg_height_m": 0.015},
     "pegs": {"red": [x, y], ..., "grey0": [x, y], ...},          # peg axis on the plate (m)
     "rings": {"radius_m": 0.015, "tube_radius_m": 0.002,
               "layout": {"red": "grey0", "blue": [x, y], ...}},  # a peg id or a place on the base
     "arms": {"PSM1": {"board_from_rcm": 4x4 rows}, "PSM2": {...}},
     "camera": {"width": 640, "height": 480, "fx": ..., "fy": ..., "cx": ..., "cy": ...,
                "board_from_camera": 4x4 rows (OpenCV axes: x right, y down, z forward)}}

The board frame has its origin at the centre of the plate's top surface, z up (docs/conventions.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ringseg.core.atomic import write_json
from ringseg.core.errors import SceneError
from ringseg.core.model import COLORS, PEG_IDS, CameraIntrinsics
from ringseg.io.jsonfile import read_json

FORMAT = "ringseg-scene/1"
DEFAULT_SCENE_PATH = Path(__file__).resolve().parents[1] / "data" / "default_scene.json"


@dataclass(frozen=True, eq=False)
class Scene:
    """One ring-transfer scene, every length in metres, every pose in the board frame.

    Attributes:
        plate_size: (x length, y width, thickness) of the base plate; its top is z = 0.
        peg_radius, peg_height: every peg is a cylinder standing on the plate.
        pegs: peg id -> (3,) tip position (x, y, peg_height).
        ring_radius: rr, the ring's centre-line radius; ``tube_radius`` its cross-section radius.
        layout: ring colour -> the peg id it starts on, or an (x, y) place on the base.
        board_from_rcm: arm -> (4, 4) pose of the PSM's remote centre of motion.
        camera: colour (and aligned depth) intrinsics; ``board_from_camera`` (4, 4) its pose.
    """

    plate_size: tuple[float, float, float]
    peg_radius: float
    peg_height: float
    pegs: Mapping[str, np.ndarray]
    ring_radius: float
    tube_radius: float
    layout: Mapping[str, str | tuple[float, float]]
    board_from_rcm: Mapping[str, np.ndarray]
    camera: CameraIntrinsics
    board_from_camera: np.ndarray
    source: str = field(default="<memory>")

    @property
    def rr(self) -> float:
        """The ring radius rr (m), the paper's threshold for ``at`` and ``on``."""
        return self.ring_radius

    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(self.board_from_rcm)

    @property
    def base_center(self) -> np.ndarray:
        """p_b, the centre of the base (m)."""
        return np.zeros(3)

    def peg_tip(self, peg_id: str) -> np.ndarray:
        """(3,) tip of peg ``peg_id``."""
        try:
            return np.asarray(self.pegs[peg_id], dtype=float)
        except KeyError:
            raise SceneError(self.source, f"no peg {peg_id!r} (pegs: {', '.join(self.pegs)})") from None

    def arm_side(self, arm: str) -> float:
        """+1 or -1: the sign of y of the half of the board ``arm`` reaches (the dashed line is y = 0)."""
        return 1.0 if self.board_from_rcm[arm][1, 3] >= 0 else -1.0

    def arm_for_point(self, point: np.ndarray) -> str:
        """The arm whose half of the board holds ``point`` (y = 0 goes to the first arm)."""
        y = float(np.asarray(point)[1])
        for arm in self.arms:
            if self.arm_side(arm) * y >= 0:
                return arm
        return self.arms[0]

    def initial_ring_center(self, color: str) -> np.ndarray:
        """(3,) where ring ``color`` starts: lying flat on the plate, around its peg or at its place."""
        where = self.layout[color]
        xy = self.peg_tip(where)[:2] if isinstance(where, str) else np.asarray(where, dtype=float)
        return np.array([xy[0], xy[1], self.tube_radius])

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of this scene (the file format above)."""
        return {
            "format": FORMAT,
            "board": {"plate_size_m": list(map(float, self.plate_size)), "peg_radius_m": self.peg_radius,
                      "peg_height_m": self.peg_height},
            "pegs": {k: [float(v[0]), float(v[1])] for k, v in self.pegs.items()},
            "rings": {"radius_m": self.ring_radius, "tube_radius_m": self.tube_radius,
                      "layout": {c: (w if isinstance(w, str) else [float(w[0]), float(w[1])])
                                 for c, w in self.layout.items()}},
            "arms": {a: {"board_from_rcm": np.asarray(T, float).tolist()} for a, T in self.board_from_rcm.items()},
            "camera": {"width": self.camera.width, "height": self.camera.height, "fx": self.camera.fx,
                       "fy": self.camera.fy, "cx": self.camera.cx, "cy": self.camera.cy,
                       "board_from_camera": np.asarray(self.board_from_camera, float).tolist()},
        }


# --------------------------------------------------------------------------------------------- parsing

def _get(obj: Mapping[str, Any], key: str, where: str, kind: str = "object") -> Any:
    if not isinstance(obj, dict):
        raise SceneError(where, f"expected an object, got {type(obj).__name__}")
    if key not in obj:
        raise SceneError(f"{where}{'.' if ': ' in where else ': '}{key}", f"missing; expected {kind}")
    return obj[key]


def _number(v: Any, where: str, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SceneError(where, f"expected a finite number, got {v!r}")
    if positive and v <= 0:
        raise SceneError(where, f"expected a positive number, got {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise SceneError(where, f"expected a number in [{lo}, {hi}], got {v!r}")
    return float(v)


def _vector(v: Any, n: int, where: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        raise SceneError(where, f"expected a list of {n} numbers, got {v!r}")
    return np.array([_number(x, f"{where}[{i}]") for i, x in enumerate(v)])


def _pose(v: Any, where: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != 4 or not all(isinstance(r, list) and len(r) == 4 for r in v):
        raise SceneError(where, "expected a 4x4 homogeneous matrix as a list of 4 rows of 4 numbers")
    T = np.array([[_number(x, f"{where}[{i}][{j}]") for j, x in enumerate(r)] for i, r in enumerate(v)])
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-9):
        raise SceneError(where, f"expected the last row to be [0, 0, 0, 1], got {T[3].tolist()}")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise SceneError(where, "expected a rotation (orthonormal, determinant +1) in the top-left 3x3 block")
    return T


def scene_from_dict(obj: Any, where: str = "<scene>") -> Scene:
    """Validate a decoded scene object; :class:`SceneError` names the first bad key and what was expected."""
    if not isinstance(obj, dict):
        raise SceneError(where, f"expected a JSON object, got {type(obj).__name__}")
    fmt = obj.get("format")
    if fmt != FORMAT:
        raise SceneError(f"{where}: format", f"expected {FORMAT!r}, got {fmt!r}")
    board = _get(obj, "board", where)
    plate = _vector(_get(board, "plate_size_m", f"{where}: board", "[x, y, thickness] in m"), 3,
                    f"{where}: board.plate_size_m")
    if np.any(plate <= 0):
        raise SceneError(f"{where}: board.plate_size_m", f"expected positive sizes, got {plate.tolist()}")
    peg_r = _number(_get(board, "peg_radius_m", f"{where}: board", "a number (m)"), f"{where}: board.peg_radius_m",
                    positive=True)
    peg_h = _number(_get(board, "peg_height_m", f"{where}: board", "a number (m)"), f"{where}: board.peg_height_m",
                    positive=True)
    pegs_obj = _get(obj, "pegs", where, "an object peg id -> [x, y]")
    if not isinstance(pegs_obj, dict) or set(pegs_obj) != set(PEG_IDS):
        got = sorted(pegs_obj) if isinstance(pegs_obj, dict) else type(pegs_obj).__name__
        raise SceneError(f"{where}: pegs", f"expected exactly the pegs {', '.join(PEG_IDS)}, got {got}")
    pegs: dict[str, np.ndarray] = {}
    for pid in PEG_IDS:
        xy = _vector(pegs_obj[pid], 2, f"{where}: pegs.{pid}")
        if abs(xy[0]) > plate[0] / 2 - peg_r or abs(xy[1]) > plate[1] / 2 - peg_r:
            raise SceneError(f"{where}: pegs.{pid}", f"expected a place on the plate (|x| <= {plate[0] / 2}, "
                             f"|y| <= {plate[1] / 2}), got {xy.tolist()}")
        pegs[pid] = np.array([xy[0], xy[1], peg_h])
    rings = _get(obj, "rings", where)
    rr = _number(_get(rings, "radius_m", f"{where}: rings", "a number (m)"), f"{where}: rings.radius_m", positive=True)
    tube = _number(_get(rings, "tube_radius_m", f"{where}: rings", "a number (m)"), f"{where}: rings.tube_radius_m",
                   positive=True)
    if rr - tube <= peg_r:
        raise SceneError(f"{where}: rings.radius_m", f"expected the ring's hole (radius_m - tube_radius_m = "
                         f"{rr - tube:.4f}) to be wider than a peg (radius {peg_r})")
    layout_obj = _get(rings, "layout", f"{where}: rings", "an object colour -> peg id or [x, y]")
    if not isinstance(layout_obj, dict) or set(layout_obj) != set(COLORS):
        got = sorted(layout_obj) if isinstance(layout_obj, dict) else type(layout_obj).__name__
        raise SceneError(f"{where}: rings.layout", f"expected exactly the rings {', '.join(COLORS)}, got {got}")
    layout: dict[str, str | tuple[float, float]] = {}
    for color in COLORS:
        w = layout_obj[color]
        key = f"{where}: rings.layout.{color}"
        if isinstance(w, str):
            if w not in pegs:
                raise SceneError(key, f"expected a peg id ({', '.join(PEG_IDS)}) or [x, y], got {w!r}")
            layout[color] = w
        else:
            xy = _vector(w, 2, key)
            if abs(xy[0]) > plate[0] / 2 - rr or abs(xy[1]) > plate[1] / 2 - rr:
                raise SceneError(key, f"expected a place where the ring lies on the plate (|x| <= "
                                 f"{plate[0] / 2 - rr:.4f}, |y| <= {plate[1] / 2 - rr:.4f}), got {xy.tolist()}")
            layout[color] = (float(xy[0]), float(xy[1]))
    used = [w for w in layout.values() if isinstance(w, str)]
    if len(used) != len(set(used)):
        raise SceneError(f"{where}: rings.layout", f"expected at most one ring per peg, got {used}")
    arms_obj = _get(obj, "arms", where, "an object arm -> {board_from_rcm}")
    if not isinstance(arms_obj, dict) or not arms_obj:
        raise SceneError(f"{where}: arms", "expected a non-empty object arm name -> {\"board_from_rcm\": 4x4}")
    board_from_rcm = {arm: _pose(_get(a, "board_from_rcm", f"{where}: arms.{arm}", "a 4x4 matrix"),
                                 f"{where}: arms.{arm}.board_from_rcm") for arm, a in arms_obj.items()}
    cam = _get(obj, "camera", where)
    ck = f"{where}: camera"
    width, height = (_get(cam, k, ck, "an integer (pixels)") for k in ("width", "height"))
    for k, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 8192:
            raise SceneError(f"{ck}.{k}", f"expected an integer number of pixels in [16, 8192], got {v!r}")
    intr = CameraIntrinsics(width=width, height=height,
                            fx=_number(_get(cam, "fx", ck, "a number (px)"), f"{ck}.fx", positive=True),
                            fy=_number(_get(cam, "fy", ck, "a number (px)"), f"{ck}.fy", positive=True),
                            cx=_number(_get(cam, "cx", ck, "a number (px)"), f"{ck}.cx", 0, width),
                            cy=_number(_get(cam, "cy", ck, "a number (px)"), f"{ck}.cy", 0, height))
    T_cam = _pose(_get(cam, "board_from_camera", ck, "a 4x4 matrix"), f"{ck}.board_from_camera")
    return Scene(plate_size=(float(plate[0]), float(plate[1]), float(plate[2])), peg_radius=peg_r, peg_height=peg_h,
                 pegs=pegs, ring_radius=rr, tube_radius=tube, layout=layout, board_from_rcm=board_from_rcm,
                 camera=intr, board_from_camera=T_cam, source=where)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file; :class:`SceneError` names the file and key at fault."""
    return scene_from_dict(read_json(path, SceneError, "scene file"), str(path))


def write_scene(scene: Scene, path: str | Path) -> Path:
    """Write ``scene`` as a scene file (atomically); returns the path."""
    return write_json(path, scene.to_dict())


def default_scene() -> Scene:
    """The paper's setup (ringseg/data/default_scene.json, made by :func:`make_default_scene`)."""
    return load_scene(DEFAULT_SCENE_PATH)


def scene_path_for(recording: str | Path) -> Path:
    """The scene file beside a recording: ``run.bag -> run.scene.json`` (a folder: ``run/ -> run.scene.json``)."""
    p = Path(recording)
    if p.is_dir() or not p.suffix:
        return p.with_name(p.name + ".scene.json")
    return p.with_name(p.stem + ".scene.json")


def scene_for_recording(recording: str | Path, override: str | Path | None = None) -> Scene:
    """The scene of a recording: ``override`` if given, else the one beside it, else :func:`default_scene`."""
    if override is not None:
        return load_scene(override)
    beside = scene_path_for(recording)
    return load_scene(beside) if beside.exists() else default_scene()


# ------------------------------------------------------------------------------------ default scene

def rcm_pose(position: tuple[float, float, float], arm_towards_y: float) -> np.ndarray:
    """An RCM pose with z up and the arm's body (the RCM frame's +y, the yaw axis) pointing along
    board +y (``arm_towards_y`` = +1) or -y (-1). At q = 0 the instrument then points straight down."""
    T = np.eye(4)
    if arm_towards_y < 0:
        T[:3, :3] = np.diag([-1.0, -1.0, 1.0])
    T[:3, 3] = position
    return T


def camera_above(height: float, position_xy: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """A camera looking straight down at the board from ``height``: image x = board x, image down = board -y."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = (position_xy[0], position_xy[1], height)
    return T


def make_default_scene() -> Scene:
    """The paper's setup: PSM1 on +y, PSM2 on -y, each with two grey and two coloured pegs in its half;
    rings on grey pegs so that every ring must cross the dashed line (Test A's standard conditions);
    a RealSense D435-like colour camera 0.35 m above the board centre."""
    xs = (-0.0675, -0.0225, 0.0225, 0.0675)
    row = 0.045
    pegs = {"grey0": (xs[0], row), "blue": (xs[1], row), "yellow": (xs[2], row), "grey1": (xs[3], row),
            "grey2": (xs[0], -row), "red": (xs[1], -row), "green": (xs[2], -row), "grey3": (xs[3], -row)}
    obj = {
        "format": FORMAT,
        "board": {"plate_size_m": [0.20, 0.16, 0.01], "peg_radius_m": 0.003, "peg_height_m": 0.015},
        "pegs": {k: list(pegs[k]) for k in PEG_IDS},
        "rings": {"radius_m": 0.015, "tube_radius_m": 0.002,
                  "layout": {"red": "grey0", "green": "grey1", "blue": "grey2", "yellow": "grey3"}},
        "arms": {"PSM1": {"board_from_rcm": rcm_pose((0.0, 0.08, 0.13), +1).tolist()},
                 "PSM2": {"board_from_rcm": rcm_pose((0.0, -0.08, 0.13), -1).tolist()}},
        "camera": {"width": 640, "height": 480, "fx": 615.0, "fy": 615.0, "cx": 319.5, "cy": 239.5,
                   "board_from_camera": camera_above(0.35).tolist()},
    }
    return scene_from_dict(obj, "<default scene>")


if __name__ == "__main__":  # regenerate ringseg/data/default_scene.json
    print(write_scene(make_default_scene(), DEFAULT_SCENE_PATH))
