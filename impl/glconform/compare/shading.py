"""Shading: the per-pixel bound and count gate on pixels covered in both images, and image statistics.

Bound: a pixel fails when a channel lies outside its interval [lo, hi]: by default the error model's
(compare.error_model: float32 lighting, interpolation at the backend's subpixel precision, unorm conversion),
widened by tolerance.shading_slack_lsb; with tolerance.shading_model false, expected +- tolerance.shading_lsb. Either
way the line-gradient allowance (compare.lines, line_t_px) widens line pixels, and the expected value itself is
always inside.
Count gate: the scene fails when more than tolerance.shading_count pixels fail the bound.
Statistics (whole image, all four channels): mean and max absolute error in LSB, MSE, PSNR in dB (absent when the
images are identical: it is infinite), and the mean of NVIDIA's FLIP map through OpenImageIO's
ImageBufAlgo.FLIP_diff (LDR, RGB; absent when OpenImageIO lacks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import Scene
from .error_model import PixelBounds, pixel_bounds
from .pixels import packed_rgba8
from .verdict import Tolerance

# FLIP filters span a few dozen pixels at the default viewing distance; a crop this much larger than the
# differing pixels' bounding box gives the same map inside it (identical pixels far from any difference are 0)
FLIP_MARGIN = 48


@dataclass
class Bounds:
    lo: np.ndarray  # (m, 4) int64 lowest acceptable RGBA8 value, one row per pixel of ids
    hi: np.ndarray  # (m, 4) int64 highest
    model: PixelBounds | None  # the error model's terms (None: the constant gate)
    ids: np.ndarray  # (m,) sorted flat pixel ids the rows hold


def bounds(scene: Scene, expected: np.ndarray, tolerance: Tolerance, reference_bits: int, backend_bits: int | None,
           allowance: np.ndarray | None = None, ids: np.ndarray | None = None, raster=None,
           primitives: tuple | None = None, line_raster=None) -> Bounds:
    """Per-pixel [lo, hi] for the (N, 4) flat expected image, at the sorted pixel ids `ids` (default: all);
    raster, primitives and line_raster: the comparison's triangle fragments (compare.pixels.TriangleRaster),
    window primitives and line fragments (compare.pixels.LineRaster), shared."""
    ids = np.arange(len(expected)) if ids is None else np.asarray(ids, np.int64)
    expected = np.asarray(expected[ids], dtype=np.int64)
    extra = np.zeros(len(ids), np.int64) if allowance is None else np.floor(allowance[ids]).astype(np.int64)
    if not tolerance.shading_model:
        margin = (tolerance.shading_lsb + extra)[:, None]
        return Bounds(expected - margin, expected + margin, None, ids)
    model = pixel_bounds(scene, reference_bits, backend_bits, allowance, ids, raster, primitives, line_raster)
    slack = int(tolerance.shading_slack_lsb)
    lo = np.where(model.covered[:, None], model.lo, expected - extra[:, None]) - slack
    hi = np.where(model.covered[:, None], model.hi, expected + extra[:, None]) + slack
    return Bounds(np.minimum(lo, expected), np.maximum(hi, expected), model, ids)


def gate(actual: np.ndarray, b: Bounds) -> np.ndarray:
    """(m,) bool: the pixels of b.ids with a channel outside [lo, hi]; actual: the (N, 4) flat image."""
    a = np.asarray(actual)[b.ids]
    return ((a < b.lo) | (a > b.hi)).any(axis=1)


def excess(actual: np.ndarray, b: Bounds) -> np.ndarray:
    """(m, 4) LSB by which each channel of the pixels of b.ids lies outside its bound (0 inside)."""
    a = np.asarray(actual)[b.ids].astype(np.int64)
    return np.maximum(np.maximum(b.lo - a, a - b.hi), 0)


def bound_at(b: Bounds, actual: np.ndarray, pixel: int, width: int) -> dict:
    """The bound at one pixel (one of b.ids), in its channel furthest outside (else its widest channel), and its
    terms."""
    r = int(np.searchsorted(b.ids, pixel))
    one = Bounds(b.lo[r:r + 1], b.hi[r:r + 1], None, b.ids[r:r + 1])
    out = excess(actual, one)[0]
    channel = int(np.argmax(out)) if out.any() else int(np.argmax(b.hi[r] - b.lo[r]))
    report = {"x": int(pixel % width), "y": int(pixel // width), "channel": "RGBA"[channel],
              "value": int(actual[pixel, channel]), "lo": int(b.lo[r, channel]), "hi": int(b.hi[r, channel]),
              "model": b.model is not None}
    if b.model is not None:
        report["terms"] = b.model.terms_at(pixel, channel)
    return report


def bound_stats(bound: dict | None) -> dict[str, float]:
    """The bound at its worst pixel as flat statistics (results carry floats): lo, hi and each term's LSB."""
    if bound is None:
        return {}
    out = {"bound_lo": float(bound["lo"]), "bound_hi": float(bound["hi"])}
    for name, value in (bound.get("terms") or {}).items():
        out[f"bound_{name.replace(' ', '_')}_lsb"] = float(value)
    return out


def bound_text(bound: dict | None, tolerance: Tolerance) -> str:
    """How a pixel's bound reads in a verdict message."""
    if bound is None:
        return ""
    text = f"{bound['channel']} {bound['value']} outside [{bound['lo']}, {bound['hi']}]" \
        if not bound["lo"] <= bound["value"] <= bound["hi"] else f"{bound['channel']} in [{bound['lo']}, {bound['hi']}]"
    if bound.get("terms"):
        parts = [f"{name} {value:.2g}" for name, value in bound["terms"].items() if value]
        text += " (bound width in LSB: " + ", ".join(parts) + ")"
    elif not bound["model"]:
        text += f" (expected +- {tolerance.shading_lsb} LSB)"
    return text


def statistics(expected: np.ndarray, actual: np.ndarray, diff: np.ndarray,
               differing: np.ndarray | None = None) -> dict[str, float]:
    """All four channels of both images; diff: the (N,) compared difference (differing_pixels). The sums run over
    the pixels whose values differ at all (the others add 0): differing, their sorted flat ids, when the caller has
    them."""
    at = np.flatnonzero(packed_rgba8(expected) != packed_rgba8(actual)) if differing is None else differing
    e = np.asarray(expected, dtype=np.uint8).reshape(-1, 4)[at]
    a = np.asarray(actual, dtype=np.uint8).reshape(-1, 4)[at]
    err = np.maximum(e, a) - np.minimum(e, a)  # |e - a| without leaving 8 bits
    n = np.asarray(expected).size
    mse = float(np.square(err, dtype=np.uint16).sum(dtype=np.int64)) / n if n else 0.0
    stats = {"mean_error": float(err.sum(dtype=np.int64)) / n if n else 0.0,
             "max_error": float(err.max()) if err.size else 0.0,
             "mse": mse,
             "differing_pixels": float(np.count_nonzero(diff))}
    if mse > 0:
        stats["psnr"] = 10.0 * math.log10(255.0 ** 2 / mse)
    return stats


def flip_available() -> bool:
    try:
        import OpenImageIO as oiio
    except ImportError:
        return False
    return hasattr(oiio.ImageBufAlgo, "FLIP_diff")


def flip_mean(expected: np.ndarray, actual: np.ndarray, diff2d: np.ndarray) -> float | None:
    """Mean of the FLIP map over the whole image (0 = identical), or None where FLIP is not available.

    Computed on the bounding box of the differing pixels plus FLIP_MARGIN (the map is 0 far from differences)."""
    if not flip_available():
        return None
    import OpenImageIO as oiio
    h, w = diff2d.shape
    ys, xs = np.nonzero(diff2d)
    if len(ys) == 0:
        return 0.0
    y0, y1 = max(int(ys.min()) - FLIP_MARGIN, 0), min(int(ys.max()) + FLIP_MARGIN + 1, h)
    x0, x1 = max(int(xs.min()) - FLIP_MARGIN, 0), min(int(xs.max()) + FLIP_MARGIN + 1, w)
    ref = oiio.ImageBuf(np.ascontiguousarray(expected[y0:y1, x0:x1, :3], dtype=np.float32) / 255.0)
    test = oiio.ImageBuf(np.ascontiguousarray(actual[y0:y1, x0:x1, :3], dtype=np.float32) / 255.0)
    out = oiio.ImageBufAlgo.FLIP_diff(ref, test, hdr=0)
    if out.has_error:
        return None
    values = np.asarray(out.get_pixels(oiio.FLOAT))[..., 0]
    return float(values.sum()) / float(h * w)
