"""Per-fragment operations and the framebuffer: colour conversion, depth test, blending (GL 4.6 chapter 17)."""

from __future__ import annotations

import numpy as np

from ..scene.model import DEPTH_FUNCS

DEPTH_BITS = 32


def to_unorm8(color: np.ndarray) -> np.ndarray:
    """round(clamp(c) * 255), round to nearest (GL 4.6 section 2.3.5.2)."""
    return np.floor(np.clip(color, 0.0, 1.0) * 255.0 + 0.5).astype(np.int64)


def cleared_rgba8(width: int, height: int, clear_color) -> np.ndarray:
    """An (height, width, 4) uint8 image holding the clear colour in every pixel (glClear, GL 4.6 section 17.4.3):
    filled as one 32-bit word per pixel, about 50x faster than broadcasting the four channels."""
    word = to_unorm8(np.asarray(clear_color, dtype=np.float64)).astype(np.uint8).view(np.uint32)[0]  # its 4 bytes
    image = np.empty((height, width, 4), np.uint8)
    image.view(np.uint32).fill(word)
    return image


def compose(width: int, height: int, clear_color, pixel: np.ndarray, depth: np.ndarray, rgba8: np.ndarray,
            order: np.ndarray, blend: str, depth_test: bool, depth_func: str = "less",
            clear_depth: float = 1.0) -> np.ndarray:
    """Resolve fragments (pixel index y*width + x, window depth, int RGBA, submission order) into an image.

    Fragments reach a pixel in submission order; with the depth test on, each passes when its depth compares by
    depth_func with the stored depth (the buffer cleared to clear_depth, depth writes on: GL 4.6 section 17.3.4),
    with depths stored as DEPTH_BITS fixed-point values. Without blending the last passing fragment wins; additive
    blending sums the passing fragments onto the clear colour, clamped (GL_ONE, GL_ONE on a normalized buffer)."""
    image = np.tile(to_unorm8(np.asarray(clear_color, dtype=np.float64)), (height * width, 1))  # 10x a broadcast
    if len(pixel) and not depth_test:
        # no depth test: order matters only for "last wins", found without sorting
        if blend == "additive":
            for c in range(4):
                image[:, c] += np.bincount(pixel, weights=rgba8[:, c], minlength=width * height).astype(np.int64)
            np.minimum(image, 255, out=image)
        else:
            last = np.full(width * height, -1, np.int64)
            np.maximum.at(last, pixel, order)
            win = np.flatnonzero(order == last[pixel])
            # one primitive never produces a pixel twice; if it did, the later fragment wins
            if np.bincount(pixel[win], minlength=width * height).max(initial=0) > 1:
                _, first_from_end = np.unique(pixel[win][::-1], return_index=True)
                win = win[::-1][first_from_end]
            image[pixel[win]] = rgba8[win]
        return image.reshape(height, width, 4).astype(np.uint8)
    if len(pixel) == 0:
        return image.reshape(height, width, 4).astype(np.uint8)
    idx = np.lexsort((order, pixel))
    pixel, depth, rgba8 = pixel[idx], depth[idx], rgba8[idx]
    group_start = np.ones(len(pixel), bool)
    group_start[1:] = pixel[1:] != pixel[:-1]
    passed = depth_passes(to_fixed(depth), group_start, depth_func, int(to_fixed(np.float64(clear_depth))))
    pixel, rgba8 = pixel[passed], rgba8[passed]
    if len(pixel) == 0:
        return image.reshape(height, width, 4).astype(np.uint8)
    group_start = np.ones(len(pixel), bool)
    group_start[1:] = pixel[1:] != pixel[:-1]
    if blend == "additive":
        starts = np.flatnonzero(group_start)
        sums = np.add.reduceat(rgba8, starts, axis=0)
        targets = pixel[starts]
        image[targets] = np.minimum(image[targets] + sums, 255)
    else:
        last = np.ones(len(pixel), bool)
        last[:-1] = pixel[1:] != pixel[:-1]
        image[pixel[last]] = rgba8[last]
    return image.reshape(height, width, 4).astype(np.uint8)


def to_fixed(depth) -> np.ndarray:
    """Window depth in [0, 1] as a DEPTH_BITS fixed-point integer (finer than any GL implementation's buffer, so
    equal depths compare equal exactly and distinct depths of the scenes stay distinct)."""
    top = (1 << DEPTH_BITS) - 1
    return np.clip(np.floor(np.asarray(depth, dtype=np.float64) * top + 0.5), 0, top).astype(np.int64)


def _prior_extreme(fixed: np.ndarray, group_start: np.ndarray, clear: int, lowest: bool) -> np.ndarray:
    """Per fragment, the minimum (lowest) or maximum of the clear value and all earlier depths at its pixel.

    Integers let a segmented running minimum be computed in one accumulate: each pixel's group is offset below
    (for a minimum) all earlier groups, so no group sees another's values, and the offset is undone exactly."""
    sign = 1 if lowest else -1
    group = np.cumsum(group_start) - 1
    shifted = sign * fixed - (group << (DEPTH_BITS + 1))
    prior = np.empty_like(shifted)
    prior[0] = 0
    prior[1:] = np.minimum.accumulate(shifted)[:-1]
    prior = np.where(group_start, sign * clear, np.minimum(prior + (group << (DEPTH_BITS + 1)), sign * clear))
    return sign * prior


def depth_passes(fixed: np.ndarray, group_start: np.ndarray, depth_func: str, clear: int) -> np.ndarray:
    """Which fragments (grouped by pixel, in submission order within a group) pass the depth test.

    The stored depth is the last passing fragment's (or the clear value), which each function lets us name without
    a sequential scan: LESS/LEQUAL pass only fragments at or below the stored value, so the stored value is the
    minimum of the clear value and every earlier depth (a failing fragment lies above it and never lowers it);
    GREATER/GEQUAL the same with the maximum; EQUAL never changes the stored value; with NOTEQUAL a failing
    fragment equals the stored value, so the stored value is always the previous fragment's depth."""
    if depth_func == "always":
        return np.ones(len(fixed), bool)
    if depth_func == "never":
        return np.zeros(len(fixed), bool)
    if depth_func in ("less", "lequal"):
        prior = _prior_extreme(fixed, group_start, clear, lowest=True)
        return fixed < prior if depth_func == "less" else fixed <= prior
    if depth_func in ("greater", "gequal"):
        prior = _prior_extreme(fixed, group_start, clear, lowest=False)
        return fixed > prior if depth_func == "greater" else fixed >= prior
    if depth_func == "equal":
        return fixed == clear
    if depth_func == "notequal":
        previous = np.empty_like(fixed)
        previous[0] = clear
        previous[1:] = fixed[:-1]
        return fixed != np.where(group_start, clear, previous)
    raise ValueError(f"depth_func {depth_func!r}; allowed values: {', '.join(DEPTH_FUNCS)}")
