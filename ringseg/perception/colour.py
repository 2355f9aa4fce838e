"""Colour segmentation in HSV (OpenCV: H in [0, 180), S and V in [0, 255]).

A colour's range is a list of boxes ``(lo (3,), hi (3,))``; a pixel belongs to the colour when it is
inside any box (red wraps around H = 0 and takes two). :func:`fit_hsv_ranges` learns the boxes from a
labelled frame (e.g. the twin's segmentation image).
"""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np

from ringseg.core.errors import ParameterError

HSVBox = tuple[tuple[int, int, int], tuple[int, int, int]]

#: Default ranges (fitted to the twin's renders with fit_hsv_ranges, then widened): saturated ring and
#: peg colours, low-saturation mid-value grey pegs, the pale green board.
DEFAULT_HSV_RANGES: dict[str, list[HSVBox]] = {
    "red": [((0, 110, 60), (8, 255, 255)), ((170, 110, 60), (179, 255, 255))],
    "yellow": [((20, 110, 60), (35, 255, 255))],
    "green": [((45, 90, 50), (85, 255, 255))],
    "blue": [((100, 110, 50), (130, 255, 255))],
    "grey": [((0, 0, 70), (179, 40, 185))],
    "board": [((45, 30, 110), (75, 120, 230))],
}


def _contiguous(rgb: np.ndarray) -> np.ndarray:
    """``rgb`` as a C-contiguous uint8 array; a strided (h, w, 3) uint8 view (``image[::2, ::2]``) is
    copied a pixel (3 bytes) at a time, a few times faster than numpy's byte-by-byte strided copy."""
    a = np.asarray(rgb)
    if (a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3 and a.strides[2] == 1
            and not a.flags.c_contiguous and a.size):
        return np.ascontiguousarray(a.view(np.dtype("V3"))).view(np.uint8)
    return np.ascontiguousarray(a, dtype=np.uint8)


def to_hsv(rgb: np.ndarray) -> np.ndarray:
    """(h, w, 3) or (n, 3) uint8 RGB -> the same shape in OpenCV HSV."""
    a = _contiguous(rgb)
    if a.ndim == 2:
        return cv2.cvtColor(a[:, None, :], cv2.COLOR_RGB2HSV)[:, 0, :]
    return cv2.cvtColor(a, cv2.COLOR_RGB2HSV)


def check_ranges(ranges: Mapping[str, list[HSVBox]]) -> None:
    """Raise :class:`ParameterError` naming the colour when a box is malformed."""
    for name, boxes in ranges.items():
        if not boxes:
            raise ParameterError(f"hsv_ranges[{name!r}]", "expected at least one (lo, hi) box")
        for lo, hi in boxes:
            lo_a, hi_a = np.asarray(lo), np.asarray(hi)
            if lo_a.shape != (3,) or hi_a.shape != (3,) or np.any(lo_a > hi_a) or np.any(lo_a < 0) \
                    or hi_a[0] > 179 or np.any(hi_a[1:] > 255):
                raise ParameterError(f"hsv_ranges[{name!r}]",
                                     f"expected boxes lo <= hi with H in [0,179], S,V in [0,255], got {lo}, {hi}")


def color_mask(hsv: np.ndarray, boxes: list[HSVBox]) -> np.ndarray:
    """Boolean mask (same leading shape as ``hsv``) of pixels inside any of ``boxes``."""
    img = hsv if hsv.ndim == 3 else hsv[:, None, :]
    m = None
    for lo, hi in boxes:
        box = cv2.inRange(img, np.array(lo, np.uint8), np.array(hi, np.uint8))
        if m is None:
            m = box
        else:
            m |= box
    m = m.astype(bool) if m is not None else np.zeros(img.shape[:2], bool)
    return m if hsv.ndim == 3 else m[:, 0]


def fit_hsv_ranges(rgb: np.ndarray, labels: np.ndarray, classes: Mapping[int, str],
                   quantile: float = 0.01, margin: tuple[int, int, int] = (3, 25, 25),
                   min_pixels: int = 20) -> dict[str, list[HSVBox]]:
    """HSV boxes per colour from a labelled frame.

    Args:
        rgb: (h, w, 3) uint8 RGB image.
        labels: (h, w) integer label per pixel.
        classes: label value -> colour name; several labels may share a name (e.g. all grey pegs).
        quantile: the box spans the ``quantile`` .. ``1 - quantile`` range of each channel.
        margin: widening of the box per channel (H, S, V).
        min_pixels: fewer labelled pixels than this for a colour raises :class:`ParameterError`.

    Hue is circular: when a colour's hues straddle 0 (reds), two boxes are returned.
    """
    if labels.shape != rgb.shape[:2]:
        raise ParameterError("labels", f"expected shape {rgb.shape[:2]} like the image, got {labels.shape}")
    hsv = to_hsv(rgb)
    by_name: dict[str, np.ndarray] = {}
    for value, name in classes.items():
        m = labels == value
        by_name[name] = m if name not in by_name else (by_name[name] | m)
    out: dict[str, list[HSVBox]] = {}
    for name, m in by_name.items():
        px = hsv[m].astype(int)
        if len(px) < min_pixels:
            raise ParameterError(f"labels[{name!r}]", f"only {len(px)} labelled pixels, need {min_pixels}")
        s_lo, s_hi = np.quantile(px[:, 1], [quantile, 1 - quantile])
        v_lo, v_hi = np.quantile(px[:, 2], [quantile, 1 - quantile])
        sv = (max(0, int(s_lo) - margin[1]), min(255, int(s_hi) + margin[1]),
              max(0, int(v_lo) - margin[2]), min(255, int(v_hi) + margin[2]))
        h = px[:, 0]
        if sv[1] <= 45:  # achromatic: hue is meaningless
            out[name] = [((0, sv[0], sv[2]), (179, sv[1], sv[3]))]
            continue
        hs = np.where(h >= 90, h - 180, h)  # centred on 0 for reds
        use_wrap = np.ptp(hs) < np.ptp(h)
        arr = hs if use_wrap else h
        lo, hi = np.quantile(arr, [quantile, 1 - quantile])
        lo, hi = int(np.floor(lo)) - margin[0], int(np.ceil(hi)) + margin[0]
        if lo < 0 and use_wrap:
            out[name] = [((0, sv[0], sv[2]), (min(hi, 179), sv[1], sv[3])),
                         ((180 + lo, sv[0], sv[2]), (179, sv[1], sv[3]))]
        else:
            out[name] = [((max(lo, 0), sv[0], sv[2]), (min(hi, 179), sv[1], sv[3]))]
    return out
