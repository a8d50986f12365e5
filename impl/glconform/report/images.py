"""The pictures a report adds to a run's images, all vectorized numpy: a contrast-stretched difference heat map,
a category overlay, and the packed pixel planes the page's pixel inspector reads.

Arrays here have row 0 at the bottom (GL's origin) like every glconform image; glconform.imagefile flips rows when
writing PNG files. The inspector planes stay bottom-up so that pixel (x, y) is element y * width + x."""

from __future__ import annotations

import base64
import zlib

import numpy as np

from ..compare.verdict import CATEGORIES

# Heat-map colour stops (position in [0, 1], RGB); the page draws its scale from the same stops.
HEAT_STOPS = (
    (0.0, (0, 0, 0)),
    (0.12, (40, 11, 84)),
    (0.35, (120, 28, 109)),
    (0.6, (212, 72, 66)),
    (0.8, (250, 153, 8)),
    (1.0, (252, 255, 164)),
)
# A difference of 1 LSB must stay visible when the worst pixel is 255 LSB away: non-zero values start here.
HEAT_FLOOR = 0.12

# One colour per category (index as in CATEGORIES); "match" is never painted.
CATEGORY_COLOURS = {
    "match": (0, 0, 0),
    "diamond-exit: allowed": (100, 255, 218),
    "diamond-exit: violation": (213, 0, 249),
    "gap": (255, 23, 68),
    "double hit": (255, 145, 0),
    "edge ownership": (255, 234, 0),
    "coverage": (118, 255, 3),
    "shading": (41, 121, 255),
    "depth test": (0, 229, 255),
    "provoking vertex": (255, 64, 129),
    "blending": (255, 112, 67),
    "interpolation": (124, 77, 255),
    "w ignored": (174, 234, 0),
}
# The category overlay's background: the base image's Rec. 709 luma, dimmed to OVERLAY_GREY + OVERLAY_GAIN * luma
OVERLAY_GREY, OVERLAY_GAIN = 24, 0.3
LUMA_WEIGHTS = (0.2126, 0.7152, 0.0722)
UNKNOWN_COLOUR = (255, 255, 255)  # a category index outside CATEGORIES (a corrupt map) shows white
_PALETTE = np.array([CATEGORY_COLOURS[name] for name in CATEGORIES] + [UNKNOWN_COLOUR], np.uint8)


def hex_colour(rgb: tuple[int, int, int]) -> str:
    return "#%02x%02x%02x" % tuple(rgb)


def difference_magnitude(expected: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """Per pixel, the largest absolute channel difference (0-255), as PixelReport.difference defines it."""
    if expected.shape != actual.shape:
        raise ValueError(f"images differ in size: {expected.shape[1]}x{expected.shape[0]} "
                         f"vs {actual.shape[1]}x{actual.shape[0]}")
    return np.abs(expected.astype(np.int16) - actual.astype(np.int16)).max(axis=2).astype(np.uint8)


def heat_map(diff: np.ndarray) -> tuple[np.ndarray, int]:
    """An RGBA heat map of a (H, W) difference, stretched so the largest difference is the top colour.
    Returns the image and that largest difference (the scale's upper label). The report's page draws the same
    map from its pixel planes (report.js heatUrl, the same stops, floor and rounding)."""
    peak = int(diff.max()) if diff.size else 0
    t = np.zeros(diff.shape, np.float64)
    if peak > 0:
        nonzero = diff > 0
        t[nonzero] = HEAT_FLOOR + (1.0 - HEAT_FLOOR) * (diff[nonzero].astype(np.float64) / peak)
    positions = [p for p, _ in HEAT_STOPS]
    out = np.empty(diff.shape + (4,), np.uint8)
    for c in range(3):
        out[..., c] = np.rint(np.interp(t, positions, [rgb[c] for _, rgb in HEAT_STOPS])).astype(np.uint8)
    out[..., 3] = 255
    return out, peak


def category_overlay(categories: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """RGBA: every non-match pixel in its category's colour over a dimmed grey copy of `base` (for context)."""
    cats = np.minimum(categories.astype(np.intp), len(CATEGORIES))
    out = np.empty(categories.shape + (4,), np.uint8)
    if base is not None and base.shape[:2] == categories.shape:
        luma = base[..., :3].astype(np.float64) @ np.array(LUMA_WEIGHTS)
        grey = np.rint(OVERLAY_GREY + luma * OVERLAY_GAIN).astype(np.uint8)
    else:
        grey = np.full(categories.shape, OVERLAY_GREY, np.uint8)
    out[..., :3] = grey[..., None]
    painted = cats > 0
    out[painted, :3] = _PALETTE[cats[painted]]
    out[..., 3] = 255
    return out


def category_counts(categories: np.ndarray) -> dict[str, int]:
    """Pixels per non-match category in a category map (indices outside CATEGORIES count as 'unknown')."""
    counts = np.bincount(np.minimum(categories.ravel().astype(np.intp), len(CATEGORIES)),
                         minlength=len(CATEGORIES) + 1)
    names = list(CATEGORIES) + ["unknown"]
    return {names[i]: int(c) for i, c in enumerate(counts) if i > 0 and c > 0}


def pack_plane(image: np.ndarray) -> str:
    """One image's raw bytes (bottom-up rows), zlib-compressed and base64-encoded for a data file; the page
    inflates it with DecompressionStream('deflate'). Raw bytes, not PNG: a canvas would premultiply alpha and
    lose the exact RGB values of translucent pixels."""
    return base64.b64encode(zlib.compress(np.ascontiguousarray(image).tobytes(), 6)).decode("ascii")


def unpack_plane(text: str, width: int, height: int, channels: int) -> np.ndarray:
    """The inverse of pack_plane (for tests and tools)."""
    raw = zlib.decompress(base64.b64decode(text))
    return np.frombuffer(raw, np.uint8).reshape(height, width, channels) if channels > 1 else \
        np.frombuffer(raw, np.uint8).reshape(height, width)
