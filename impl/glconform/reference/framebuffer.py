"""Per-fragment operations and the framebuffer: colour conversion, depth test, blending (GL 4.6 chapter 17)."""

from __future__ import annotations

import numpy as np


DEPTH_BITS = 32


def to_unorm8(color: np.ndarray) -> np.ndarray:
    """round(clamp(c) * 255), round to nearest (GL 4.6 section 2.3.5.2)."""
    return np.floor(np.clip(color, 0.0, 1.0) * 255.0 + 0.5).astype(np.int64)


def compose(width: int, height: int, clear_color, pixel: np.ndarray, depth: np.ndarray, rgba8: np.ndarray,
            order: np.ndarray, blend: str, depth_test: bool) -> np.ndarray:
    """Resolve fragments (pixel index y*width + x, window depth, int RGBA, submission order) into an image.

    Fragments reach a pixel in submission order. With GL_LESS a fragment passes when its depth is below every
    earlier fragment's depth at that pixel (failing ones never lower the stored depth, so the running minimum of all
    earlier depths is the stored value); depths are stored with DEPTH_BITS fixed-point bits. Without blending the last passing fragment wins; additive blending sums
    the passing fragments onto the clear colour, clamped (GL_ONE, GL_ONE on a normalized buffer)."""
    image = np.empty((height * width, 4), np.int64)
    image[:] = to_unorm8(np.asarray(clear_color, dtype=np.float64))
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
    # The depth buffer holds 32-bit fixed-point values (finer than any GL implementation's): equal depths compare
    # equal exactly, and integers let a segmented running minimum be computed by offsetting each pixel's group
    # below all earlier ones without rounding.
    top = (1 << DEPTH_BITS) - 1
    fixed = np.clip(np.floor(depth * top + 0.5), 0, top).astype(np.int64)
    group = np.cumsum(group_start) - 1
    shifted = fixed - (group << (DEPTH_BITS + 1))
    prior = np.empty_like(shifted)
    prior[0] = top
    prior[1:] = np.minimum.accumulate(shifted)[:-1]
    prior = np.where(group_start, top, prior + (group << (DEPTH_BITS + 1)))  # the buffer is cleared to 1
    passed = fixed < prior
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
