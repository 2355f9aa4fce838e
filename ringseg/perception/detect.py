"""A whole RGB-D frame (or coloured cloud) -> the Table I quantities with confidences.

Per colour: HSV mask (small blobs dropped), back-projection of the masked pixels only, the ring by
RANSAC first (its points removed), then the pegs by RANSAC. The board plate gives the plane (a check
of the calibration) and the base centre p_b. Objects not found are listed in
``Detection.missing`` with the reason; nothing is guessed.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from ringseg.core.errors import InputFileError, ParameterError
from ringseg.core.model import COLORS, PEG_IDS, ObjectPoses, RGBDFrame
from ringseg.perception.cloud import backproject, check_cloud, check_frame
from ringseg.perception.colour import DEFAULT_HSV_RANGES, HSVBox, check_ranges, color_mask, to_hsv
from ringseg.perception.peg_fit import PegFit, fit_peg
from ringseg.perception.plane import PlaneFit, fit_plane, plate_centre
from ringseg.perception.ring_fit import RingFit, fit_ring

#: Peg axes (x, y) of the twin's default scene (m): the default names of grey pegs found.
DEFAULT_PEG_LAYOUT: dict[str, tuple[float, float]] = {
    "red": (-0.0225, -0.045), "green": (0.0225, -0.045), "blue": (-0.0225, 0.045), "yellow": (0.0225, 0.045),
    "grey0": (-0.0675, 0.045), "grey1": (0.0675, 0.045), "grey2": (-0.0675, -0.045), "grey3": (0.0675, -0.045)}


@dataclass(frozen=True)
class PerceptionConfig:
    """Perception parameters (m unless said).

    Attributes:
        hsv_ranges: colour -> HSV boxes (see :mod:`ringseg.perception.colour`); needs the four ring
            colours, ``grey`` and ``board``.
        tube_radius: ring tube (minor) radius rt; the ring radius rr is the centre-line radius.
        peg_radius: peg cylinder radius.
        peg_height: the pegs' nominal tip height, used only to reject cylinders whose top is
            elsewhere (a grey jaw is not a grey peg); None: any height up to ``max_height``.
        peg_ids: the pegs to look for (coloured ones by colour, grey ones ``grey0``..).
        peg_layout: peg id -> nominal (x, y) used only to *name* the grey pegs found (nearest within
            ``layout_tolerance``, one to one); None names them by increasing x. Defaults to the
            twin's default scene; pass the scene's layout for another scene.
        stride: pixel step for objects; ``board_stride`` for the board plate.
        min_blob_pixels: connected components of a colour mask smaller than this are noise.
        max_height: highest peg top above the board.
        detect_base: find the plate's plane and centre p_b.
        ray_residuals: fit rings by their depth residuals along the camera's rays (unbiased under
            depth noise) rather than by geometric distance; needs the camera pose (not for clouds).
        seed: RANSAC seed (deterministic).
    """

    hsv_ranges: Mapping[str, list[HSVBox]] = field(default_factory=lambda: dict(DEFAULT_HSV_RANGES))
    tube_radius: float = 0.002
    peg_radius: float = 0.003
    peg_height: float | None = 0.015
    peg_ids: tuple[str, ...] = PEG_IDS
    peg_layout: Mapping[str, tuple[float, float]] | None = field(default_factory=lambda: dict(DEFAULT_PEG_LAYOUT))
    layout_tolerance: float = 0.015
    stride: int = 2
    board_stride: int = 6
    min_blob_pixels: int = 12
    max_height: float = 0.08
    ring_tolerance: float = 0.0015
    min_points: int = 20
    detect_base: bool = True
    ray_residuals: bool = True
    seed: int = 0


@dataclass(frozen=True)
class Detection:
    """What :func:`detect` found.

    Attributes:
        poses: :class:`ObjectPoses` (board frame) with ``confidence`` per object id.
        missing: object id (``ring:red``, ``peg:grey1``, ``base``) -> why it was not found.
        rings, pegs: the fits (for drawing and diagnostics), by colour / peg id.
        plane: the board plate's plane, or None.
        pixels: colour -> masked pixel count.
        seconds: time taken.
    """

    poses: ObjectPoses
    missing: Mapping[str, str]
    rings: Mapping[str, RingFit]
    pegs: Mapping[str, PegFit]
    plane: PlaneFit | None
    pixels: Mapping[str, int]
    seconds: float


def _check_config(cfg: PerceptionConfig, ring_radius: float) -> None:
    if not (np.isfinite(ring_radius) and ring_radius > 0):
        raise ParameterError("ring_radius", f"expected a positive radius in m, got {ring_radius}")
    if not (0 < cfg.tube_radius < ring_radius) or not (0 < cfg.peg_radius < ring_radius - cfg.tube_radius):
        raise ParameterError("PerceptionConfig", "expected 0 < peg_radius < ring_radius - tube_radius and "
                             f"0 < tube_radius < ring_radius (got rr={ring_radius}, rt={cfg.tube_radius}, "
                             f"rp={cfg.peg_radius})")
    need = [c for c in (*COLORS, "grey", *(("board",) if cfg.detect_base else ())) if c not in cfg.hsv_ranges]
    if need:
        raise ParameterError("PerceptionConfig.hsv_ranges", f"missing ranges for {', '.join(need)}")
    check_ranges(cfg.hsv_ranges)
    if cfg.stride < 1 or cfg.board_stride < 1:
        raise ParameterError("PerceptionConfig.stride", "expected strides >= 1")


def _clean_mask(mask: np.ndarray, min_pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel (rows, cols) of ``mask`` outside connected components smaller than ``min_pixels``;
    the labelling runs on the mask's bounding box only."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return rows, cols
    r0, c0 = rows.min(), cols.min()
    crop = mask[r0:rows.max() + 1, c0:cols.max() + 1].astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(crop, connectivity=8)
    good = stats[:, cv2.CC_STAT_AREA] >= min_pixels
    good[0] = False
    keep = good[lab[rows - r0, cols - c0]]
    return rows[keep], cols[keep]


def _name_grey(tips: list[np.ndarray], ids: list[str], cfg: PerceptionConfig) -> list[str | None]:
    if not tips:
        return []
    if cfg.peg_layout is None:
        order = np.argsort([t[0] for t in tips])
        names: list[str | None] = [None] * len(tips)
        for rank, i in enumerate(order):
            names[i] = ids[rank] if rank < len(ids) else None
        return names
    known = [i for i in ids if i in cfg.peg_layout]
    if not known:
        return [None] * len(tips)
    ref = np.array([cfg.peg_layout[i] for i in known], float)
    cost = np.linalg.norm(np.array(tips)[:, None, :2] - ref[None], axis=2)
    r, c = linear_sum_assignment(cost)
    names = [None] * len(tips)
    for i, j in zip(r, c):
        if cost[i, j] < cfg.layout_tolerance:
            names[i] = known[j]
    return names


def _detect_points(by_colour: Mapping[str, np.ndarray], board: tuple[np.ndarray, np.ndarray] | None, ring_radius: float,
                   cfg: PerceptionConfig, t0: float, pixels: Mapping[str, int],
                   board_clipped: bool = False, camera: np.ndarray | None = None) -> Detection:
    rng = np.random.default_rng(cfg.seed)
    search = cfg.peg_radius + 0.5 * (ring_radius - cfg.tube_radius - cfg.peg_radius)
    rings: dict[str, RingFit] = {}
    pegs: dict[str, PegFit] = {}
    missing: dict[str, str] = {}
    peg_kw = dict(max_height=cfg.max_height, peg_height=cfg.peg_height,
                  camera_xy=None if camera is None else camera[:2], rng=rng)
    for colour in (*COLORS, "grey"):
        pts = by_colour.get(colour, np.zeros((0, 3)))
        ids = [p for p in cfg.peg_ids if (p.rstrip("0123456789") == colour)]
        remaining = np.ones(len(pts), bool)
        if colour != "grey":  # the ring first: its tight inliers never include the peg it surrounds
            ring, why = fit_ring(pts, ring_radius, cfg.tube_radius, tolerance=cfg.ring_tolerance,
                                 min_points=cfg.min_points, viewpoint=camera if cfg.ray_residuals else None,
                                 rng=rng)
            if ring is None:
                missing[f"ring:{colour}"] = f"no {colour} pixels" if len(pts) == 0 else why
            else:
                rings[colour] = ring
                remaining &= ~ring.inliers
        found: list[PegFit] = []
        why = ""
        for _ in ids:
            fit, why = fit_peg(pts[remaining], cfg.peg_radius, search, **peg_kw)
            if fit is None:
                break
            found.append(fit)
            idx = np.nonzero(remaining)[0]
            remaining[idx[fit.inliers]] = False
        names = [colour] * len(found) if colour != "grey" else _name_grey([f.tip for f in found], ids, cfg)
        for fit, name in zip(found, names):
            if name is not None and name in ids:
                pegs[name] = fit
        for pid in ids:
            if pid not in pegs:
                missing[f"peg:{pid}"] = (f"no {colour} pixels" if len(pts) == 0 else why or "not matched to the layout")
    plane = None
    base = None
    if cfg.detect_base:
        surface, outline = board if board is not None else (np.zeros((0, 3)), np.zeros((0, 3)))
        plane = fit_plane(surface, rng=rng) if len(surface) >= 50 else None
        if plane is None:
            missing["base"] = "the board plate is not visible"
        elif board_clipped:
            missing["base"] = "the board plate is cut by the image border: its centre is unknown"
        else:
            base = plate_centre(outline, plane)
            if base is None:
                missing["base"] = "the board plate's outline is not on its plane"
    conf = {f"ring:{c}": f.confidence for c, f in rings.items()}
    conf.update({f"peg:{k}": f.confidence for k, f in pegs.items()})
    if base is not None and plane is not None:
        conf["base"] = float(np.clip(1.0 - plane.rms / 0.002, 0, 1))
    poses = ObjectPoses(rings={c: f.centre for c, f in rings.items()},
                        pegs={k: f.tip for k, f in pegs.items()}, base=base, ring_radius=ring_radius,
                        confidence=conf)
    return Detection(poses=poses, missing=missing, rings=rings, pegs=pegs, plane=plane, pixels=dict(pixels),
                     seconds=time.perf_counter() - t0)


def detect(frame: RGBDFrame, *, ring_radius: float, config: PerceptionConfig | None = None,
           where: str = "frame") -> Detection:
    """Perceive one RGB-D frame (board_from_camera needed): rings, pegs and base in the board frame.

    ``ring_radius`` is rr (m, the ring's centre-line radius). Raises ``InputFileError`` naming
    ``where`` for a frame that cannot be used, ``ParameterError`` for a bad configuration.
    """
    t0 = time.perf_counter()
    cfg = config or PerceptionConfig()
    _check_config(cfg, ring_radius)
    check_frame(frame, where)
    depth = frame.depth_m
    if not np.nanmax(depth, initial=0.0) > 0:  # all zero, NaN or negative (NaN > 0 is False)
        raise InputFileError(where, "the depth image has no valid value (all zero or NaN)")
    s = cfg.stride
    hsv = to_hsv(frame.rgb[::s, ::s]) if s > 1 else to_hsv(frame.rgb)
    ok_s = depth[::s, ::s] > 0  # NaN compares False
    colours = (*COLORS, "grey")
    label = np.zeros(ok_s.shape, np.uint8)  # 1 + index of the colour, 0 for none
    for i in range(len(colours) - 1, -1, -1):  # the first colour written last: it wins
        label[color_mask(hsv, list(cfg.hsv_ranges[colours[i]]))] = i + 1
    label[~ok_s] = 0
    rows, cols = _clean_mask(label > 0, max(1, cfg.min_blob_pixels // (s * s)))  # one labelling for all
    which = label[rows, cols]
    pts, keep = backproject(frame, rows * s, cols * s)
    which = which[keep]
    inside = (pts[:, 2] > -0.005) & (pts[:, 2] < cfg.max_height + 0.05)
    by_colour: dict[str, np.ndarray] = {}
    pixels: dict[str, int] = {}
    for i, colour in enumerate(colours):
        sel = which == i + 1
        pixels[colour] = int(sel.sum()) * s * s
        by_colour[colour] = pts[sel & inside]
    board = None
    clipped = False
    if cfg.detect_base:  # the plate's surface (sparse) for its plane, its outline for its centre
        mb = color_mask(hsv, list(cfg.hsv_ranges["board"])) & ok_s
        m8 = mb.view(np.uint8)  # 0 and 1
        edge = m8 & ~cv2.erode(m8, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)
        er, ec = np.nonzero(edge)
        if len(er):
            clipped = bool(er.min() == 0 or ec.min() == 0 or er.max() == mb.shape[0] - 1 or ec.max() == mb.shape[1] - 1)
        b = max(1, cfg.board_stride // s)
        sr, sc = np.nonzero(mb[::b, ::b])
        surface, _ = backproject(frame, sr * b * s, sc * b * s)
        outline, _ = backproject(frame, er * s, ec * s)
        board = (surface, outline)
    return _detect_points(by_colour, board, ring_radius, cfg, t0, pixels, clipped,
                          camera=np.asarray(frame.board_from_camera, float)[:3, 3])


def detect_cloud(cloud: np.ndarray, *, ring_radius: float, config: PerceptionConfig | None = None,
                 board_from_camera: np.ndarray | None = None, where: str = "cloud") -> Detection:
    """Perceive an (n, 6) x y z r g b cloud (m; colours 0..255, or 0..1).

    The cloud is in the board frame, or in the camera frame when ``board_from_camera`` (4, 4) is
    given (then rings are also fitted by their residuals along the rays from the camera). Every point
    is used (subsample the cloud to go faster). The plate's outline cannot be checked against an
    image border here: p_b is the centre of the board-coloured points' enclosing rectangle.
    """
    t0 = time.perf_counter()
    cfg = config or PerceptionConfig()
    _check_config(cfg, ring_radius)
    a = check_cloud(cloud, where)
    camera = None
    if board_from_camera is not None:
        T = np.asarray(board_from_camera, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ParameterError(f"{where}: board_from_camera", f"expected a finite (4, 4) transform, got {T.shape}")
        a = np.hstack([a[:, :3] @ T[:3, :3].T + T[:3, 3], a[:, 3:]])
        camera = T[:3, 3]
    hsv = to_hsv(np.clip(a[:, 3:6], 0, 255).astype(np.uint8))
    xyz = a[:, :3]
    by_colour = {}
    pixels = {}
    for colour in (*COLORS, "grey"):
        m = color_mask(hsv, list(cfg.hsv_ranges[colour])) & (xyz[:, 2] > -0.005) & (xyz[:, 2] < cfg.max_height + 0.05)
        by_colour[colour] = xyz[m]
        pixels[colour] = int(m.sum())
    plate = xyz[color_mask(hsv, list(cfg.hsv_ranges["board"]))] if cfg.detect_base else None
    board = (plate, plate) if plate is not None else None
    return _detect_points(by_colour, board, ring_radius, cfg, t0, pixels, camera=camera)


def config_for_scene(scene, **overrides) -> PerceptionConfig:
    """A :class:`PerceptionConfig` with the dimensions and peg layout of a scene (any object with
    ``tube_radius``, ``peg_radius``, ``peg_height`` and ``pegs``: id -> (3,) tip, e.g. the twin's
    ``Scene``), plus ``overrides``."""
    layout = {k: (float(v[0]), float(v[1])) for k, v in scene.pegs.items()}
    kw = dict(tube_radius=float(scene.tube_radius), peg_radius=float(scene.peg_radius),
              peg_height=float(scene.peg_height), peg_layout=layout, peg_ids=tuple(scene.pegs))
    kw.update(overrides)
    return PerceptionConfig(**kw)
