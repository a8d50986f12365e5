"""Shading: the magnitude and count gates on pixels covered in both images, and image statistics.

Magnitude gate: a pixel fails when its largest per-channel difference exceeds tolerance.shading_lsb (0-255 LSB).
Count gate: the scene fails when more than tolerance.shading_count pixels fail the magnitude gate.
Statistics (whole image, all four channels): mean and max absolute error in LSB, MSE, PSNR in dB (absent when the
images are identical: it is infinite), and the mean of NVIDIA's FLIP map through OpenImageIO's
ImageBufAlgo.FLIP_diff (LDR, RGB; absent when OpenImageIO lacks it).
"""

from __future__ import annotations

import math

import numpy as np

# FLIP filters span a few dozen pixels at the default viewing distance; a crop this much larger than the
# differing pixels' bounding box gives the same map inside it (identical pixels far from any difference are 0)
FLIP_MARGIN = 48


def gate(candidates: np.ndarray, diff: np.ndarray, shading_lsb: int, allowance: np.ndarray | None = None
         ) -> np.ndarray:
    """(N,) bool: candidates whose difference exceeds the magnitude gate (plus a per-pixel allowance in LSB)."""
    limit = shading_lsb if allowance is None else shading_lsb + np.floor(allowance)
    return candidates & (diff > limit)


def statistics(expected: np.ndarray, actual: np.ndarray, diff: np.ndarray) -> dict[str, float]:
    e = np.asarray(expected, dtype=np.uint8)
    a = np.asarray(actual, dtype=np.uint8)
    err = np.maximum(e, a) - np.minimum(e, a)  # |e - a| without leaving 8 bits
    n = err.size
    mse = float(np.square(err, dtype=np.uint16).sum(dtype=np.int64)) / n if n else 0.0
    stats = {"mean_error": float(err.sum(dtype=np.int64)) / n if n else 0.0,
             "max_error": float(err.max()) if n else 0.0,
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
