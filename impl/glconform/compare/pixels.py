"""Per-pixel facts both classifiers start from: the clear colour, coverage, the difference, hit counts.

Images are (H, W, 4) uint8 with row 0 at the bottom; everything here works on flat pixel ids y * W + x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..reference.framebuffer import to_unorm8
from ..scene import Scene


@dataclass
class PixelFacts:
    width: int
    height: int
    clear: np.ndarray        # (4,) int64, the clear colour as stored in RGBA8
    expected: np.ndarray     # (N, 4) int16, flat
    actual: np.ndarray       # (N, 4) int16, flat
    diff: np.ndarray         # (N,) int16, max per-channel absolute difference (PixelReport.difference)
    covered_e: np.ndarray    # (N,) bool, expected differs from the clear colour
    covered_a: np.ndarray    # (N,) bool, actual differs from the clear colour
    additive: bool           # glBlendFunc(GL_ONE, GL_ONE): pixel values are sums of fragment colours

    @property
    def differs(self) -> np.ndarray:
        return self.diff > 0


def clear_rgba8(scene: Scene) -> np.ndarray:
    return to_unorm8(np.asarray(scene.clear_color, dtype=np.float64))


def pixel_facts(scene: Scene, expected: np.ndarray, actual: np.ndarray) -> PixelFacts:
    """Coverage is "differs from the clear colour": a fragment whose colour equals the clear colour is invisible
    to any image comparison, so scenes draw with colours distinct from it."""
    clear = clear_rgba8(scene)
    e8 = np.ascontiguousarray(expected, dtype=np.uint8).reshape(-1, 4)
    a8 = np.ascontiguousarray(actual, dtype=np.uint8).reshape(-1, 4)
    # whole RGBA8 pixels compared as one 32-bit word each
    clear_word = clear.astype(np.uint8).view(np.uint32)[0]
    diff = (np.maximum(e8, a8) - np.minimum(e8, a8)).max(axis=1).astype(np.int16)
    return PixelFacts(width=scene.width, height=scene.height, clear=clear, expected=e8.astype(np.int16),
                      actual=a8.astype(np.int16), diff=diff, covered_e=e8.view(np.uint32)[:, 0] != clear_word,
                      covered_a=a8.view(np.uint32)[:, 0] != clear_word, additive=scene.blend == "additive")


def count_channel(unit: np.ndarray, clear: np.ndarray) -> np.ndarray:
    """The channel to count hits in, per unit colour ((n, 4) int): the largest unit that still shows two hits
    below 255 (additive blending clamps), else the largest unit."""
    unit = np.asarray(unit).reshape(-1, 4)
    room = clear[None, :] + 2 * unit <= 255
    score = np.where(room, unit * 1024, unit)
    return np.argmax(score, axis=1)


def hit_counts(values: np.ndarray, clear: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """How many fragments of colour `unit` were added onto the clear colour: round((value - clear) / unit) in the
    counting channel. values (n, 4), unit (n, 4) or (4,). A pixel whose unit is zero in every channel counts 0."""
    values = np.asarray(values).reshape(-1, 4)
    unit = np.asarray(unit, dtype=np.int64)
    if unit.ndim == 1:  # one unit colour for every pixel (counting scenes): one channel, one division
        k = int(count_channel(unit, clear)[0])
        u = int(unit[k])
        if u <= 0:
            return np.zeros(len(values), np.int64)
        return np.floor((values[:, k].astype(np.int64) - clear[k]) / u + 0.5).astype(np.int64)
    unit = unit.reshape(-1, 4)
    k = count_channel(unit, clear)
    rows = np.arange(len(values))
    u = unit[rows, k]
    num = values[rows, k].astype(np.int64) - clear[k]
    return np.where(u > 0, np.floor(num / np.maximum(u, 1) + 0.5), 0).astype(np.int64)
