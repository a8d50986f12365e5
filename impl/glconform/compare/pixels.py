"""Per-pixel facts both classifiers start from: the clear colour, coverage, the difference, hit counts.

Images are (H, W, 4) uint8 with row 0 at the bottom; everything here works on flat pixel ids y * W + x.

Expected coverage is where the reference has a fragment (its fragment footprint), never "differs from the clear
colour": a lit fragment may well be black. The actual image has no fragments to look at, so its coverage is read from
its pixel values (scenes clear to a colour their fragments cannot take). A backend without destination alpha
(alpha_bits 0) has no alpha to compare: alpha takes no part in its difference nor in its coverage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..objectmemo import ObjectMemo
from ..reference.framebuffer import to_unorm8
from ..reference.geometry import Primitives
from ..reference.lines import line_width_px, segment_fragments
from ..reference.triangles import TIE_RULES
from ..scene import Scene
from ..scene.arrays import read_only_view
from .proximity import boxes_holding

FOOTPRINT_MARGIN_PX = 2.0  # the classifiers look at differing pixels and their 3x3 neighbourhood


@dataclass
class PixelFacts:
    width: int
    height: int
    clear: np.ndarray        # (4,) int64, the clear colour as stored in RGBA8
    expected: np.ndarray     # (N, 4) int16, flat
    actual: np.ndarray       # (N, 4) int16, flat
    diff: np.ndarray         # (N,) int16, max per-channel absolute difference (PixelReport.difference)
    covered_e: np.ndarray    # (N,) bool, the reference has a fragment there (see pixel_facts)
    covered_a: np.ndarray    # (N,) bool, actual differs from the clear colour (in the compared channels)
    additive: bool           # glBlendFunc(GL_ONE, GL_ONE): pixel values are sums of fragment colours
    alpha_compared: bool = True  # False for a backend without destination alpha: its alpha is not read

    @property
    def differs(self) -> np.ndarray:
        return self.diff > 0


class TriangleRaster:
    """The reference's fragments of one comparison's triangles ((n, 3, 2) snapped vertices), for the steps that each
    ask for a subset of them, often only at some pixels: the compiled walk (reference.kernels) of triangles.py's
    exact row spans lists only those (the same arrays, in the same order, as triangle_fragments gives for the
    subset, filtered to the pixels: the tests hold it to that)."""

    def __init__(self, vertices: np.ndarray, bits: int, width: int, height: int):
        self.vertices = read_only_view(np.ascontiguousarray(vertices, dtype=np.int64).reshape(-1, 3, 2))
        self.bits, self.width, self.height = bits, width, height

    def holds(self, vertices: np.ndarray, bits: int) -> bool:
        return bits == self.bits and np.array_equal(vertices, self.vertices)

    def fragments(self, subset: np.ndarray, tie_rule: str = TIE_RULES[0], wanted: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """triangle_fragments(vertices[subset]) for triangle indices `subset` (index into subset), only at the
        pixels `wanted` (sorted, distinct flat pixel ids) when it is given."""
        from ..reference import kernels  # numba: imported on first use, not with the package
        subset = np.ascontiguousarray(subset, dtype=np.int64)
        every = wanted is None
        ids = np.zeros(0, np.int64) if every else np.ascontiguousarray(wanted, dtype=np.int64)
        index, xy, edges = kernels.triangle_fragment_edges(self.vertices, subset, self.bits, self.width,
                                                           self.height, _top_left(tie_rule), ids, every)
        v = self.vertices[subset]
        area = ((v[:, 1, 0] - v[:, 0, 0]) * (v[:, 2, 1] - v[:, 0, 1])
                - (v[:, 2, 0] - v[:, 0, 0]) * (v[:, 1, 1] - v[:, 0, 1]))
        weights = edges / np.abs(area)[index][:, None]  # triangle_fragments' division, the same float64 values
        flip = area[index] < 0  # undo the reorientation: weights follow the caller's vertex order
        weights[flip] = weights[flip][:, [0, 2, 1]]
        return index, xy, weights

    def footprint(self, subset: np.ndarray, tie_rule: str = TIE_RULES[0]) -> np.ndarray:
        """(N,) bool: the pixels of fragments(subset, tie_rule), without listing them."""
        from ..reference import kernels
        mask = np.zeros(self.height * self.width, bool)
        kernels.triangle_footprint(self.vertices, np.ascontiguousarray(subset, dtype=np.int64), self.bits, self.width,
                                   self.height, _top_left(tie_rule), mask)
        return mask


def _top_left(tie_rule: str) -> bool:
    if tie_rule not in TIE_RULES:
        raise ValueError(f"tie_rule {tie_rule!r}; allowed values: {', '.join(TIE_RULES)}")
    return tie_rule == TIE_RULES[0]


# what the comparator derives from a scene's primitives, kept per process while they live (window_primitives'
# memoized, read-only arrays): a run compares each scene's reference with several backends' images in one process
DERIVED_MEMO_BYTES = 64 << 20
_derived = ObjectMemo(DERIVED_MEMO_BYTES)


def memoized_arrays(primitives: Primitives, key, make):
    """make(), a tuple of arrays derived from `primitives` alone (and key), kept while they live when their arrays
    are read-only (nothing then changes the values under the memo); the arrays are returned read-only."""
    found = _derived.get(primitives, key)
    if found is None:
        found = make()
        for a in found:
            a.setflags(write=False)
        if not primitives.vertices.flags.writeable:
            _derived.put(primitives, key, found, sum(a.nbytes for a in found))
    return found


class LineRaster:
    """The reference's diamond-exit (wide-line) fragments of one comparison's segments, rasterized once and shared by
    the footprint and the line rules: every segment's fragments in segment order, in the viewport or not
    (reference.lines.segment_fragments, as reference.renderer.line_fragments rasterizes them)."""

    def __init__(self, scene: Scene, lines: Primitives, bits: int):
        self.lines, self.bits, self.width, self.height = lines, bits, scene.width, scene.height
        self.line_width = line_width_px(scene.line_width)
        self._fragments: tuple[np.ndarray, np.ndarray] | None = None
        self._pixel_ids: tuple[np.ndarray, np.ndarray] | None = None

    def fragments(self) -> tuple[np.ndarray, np.ndarray]:
        """(segment, (k, 2) x y) of every fragment (read-only arrays)."""
        if self._fragments is None:
            lines, viewport = self.lines, (self.width, self.height)
            self._fragments = memoized_arrays(lines, (self.line_width, self.bits) + viewport, lambda: segment_fragments(
                lines.vertices, lines.exact_ends, self.line_width, self.bits, viewport, compiled=True))
        return self._fragments

    def pixel_ids(self) -> tuple[np.ndarray, np.ndarray]:
        """(inside, pid): per fragment of fragments(), whether it lies in the viewport and its pixel id there (0
        outside); read-only arrays, kept with the fragments (the footprint, the line rules and the shading bounds
        each read them)."""
        if self._pixel_ids is None:
            W, H = self.width, self.height

            def make() -> tuple[np.ndarray, np.ndarray]:
                xy = self.fragments()[1]
                inside = (xy[:, 0] >= 0) & (xy[:, 0] < W) & (xy[:, 1] >= 0) & (xy[:, 1] < H)
                return inside, np.where(inside, xy[:, 1] * W + xy[:, 0], 0)
            self._pixel_ids = memoized_arrays(self.lines, ("pixel ids", self.line_width, self.bits, W, H), make)
        return self._pixel_ids


def category_mask(cats: np.ndarray, ids) -> np.ndarray:
    """np.isin(cats, ids) for a category map (uint8 indices into verdict.CATEGORIES): one table lookup a pixel."""
    table = np.zeros(256, bool)
    table[list(ids)] = True
    return table[cats]


def channel_max(values: np.ndarray) -> np.ndarray:
    """(k, c) -> (k,): the largest of each row's channels (values.max(axis=1), without numpy's slow reduction over
    a short last axis)."""
    out = values[:, 0].copy()
    for c in range(1, values.shape[1]):
        np.maximum(out, values[:, c], out=out)
    return out


def rgba8_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,): the largest per-channel |a - b| of RGBA8 rows ((k, 4) uint8), without widening."""
    return channel_max(np.maximum(a, b) - np.minimum(a, b))


def clear_rgba8(scene: Scene) -> np.ndarray:
    return to_unorm8(np.asarray(scene.clear_color, dtype=np.float64))


def packed_rgba8(values: np.ndarray) -> np.ndarray:
    """(N,) uint32: each contiguous RGBA8 pixel as one word (R in the lowest byte on little-endian machines)."""
    return np.ascontiguousarray(values, dtype=np.uint8).reshape(-1, 4).view(np.uint32).reshape(-1)


def _channel_mask(channels: int) -> np.uint32:
    """The bits of the first `channels` channels of a packed pixel."""
    return np.array([[255] * channels + [0] * (4 - channels)], np.uint8).view(np.uint32)[0, 0]


def footprint(scene: Scene, lines: LineRaster | None, tris: Primitives, raster: TriangleRaster, tie_rule: str,
              where: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(line pixels, triangle pixels): (N,) bool masks of the pixels where the reference has a fragment. With
    `where` ((N,) bool), only the triangles whose bounding box comes within FOOTPRINT_MARGIN_PX of one of its pixels
    are rasterized: exact at those pixels and their neighbours, which is all the classifiers look at."""
    W, H = scene.width, scene.height
    subset = np.arange(len(tris.vertices))
    if where is not None and len(subset):
        # the pixels x in [floor(lo - r - 1/2), ceil(hi + r - 1/2)] of each triangle's box grown by r: boxes_holding
        # takes the centres inside [lo', hi'], which are those pixels for lo' = floor(...) + 1/2, hi' = ceil(...) + 1/2
        w = tris.window[:, :, :2]
        lo = np.floor(w.min(axis=1) - FOOTPRINT_MARGIN_PX - 0.5) + 0.5
        hi = np.ceil(w.max(axis=1) + FOOTPRINT_MARGIN_PX - 0.5) + 0.5
        subset = boxes_holding(np.flatnonzero(where), lo, hi, W, H)
    line_mask = np.zeros(W * H, bool)
    if lines is not None and len(lines.lines.order):
        inside, pid = lines.pixel_ids()
        line_mask[pid[inside]] = True
    return line_mask, raster.footprint(subset, tie_rule)


def reference_coverage(scene: Scene, drawn: np.ndarray, lines: LineRaster, tris: Primitives, raster: TriangleRaster,
                       where: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(covered, triangle footprint): where the reference drawn at the raster's subpixel bits has a fragment (exact
    at `where`, the pixels that differ, and their neighbours; see footprint). Centres exactly on an edge depend on
    the tie rule the expected image was rendered with (GL mandates none): it is the rule whose footprint holds
    every pixel the expected image visibly draws (drawn: (N,) bool, its pixels other than the clear colour; top-left
    unless another rule explains more). A pixel the expected image draws outside every footprint is covered too (an
    expected image from elsewhere)."""
    asked = drawn if where is None else drawn & where
    line_mask, tri_mask = footprint(scene, lines, tris, raster, TIE_RULES[0], where)
    unexplained = int((asked & ~(line_mask | tri_mask)).sum())
    for rule in TIE_RULES[1:]:
        if not unexplained or not len(tris.order):
            break
        other = footprint(scene, None, tris, raster, rule, where)[1]
        left = int((asked & ~(line_mask | other)).sum())
        if left < unexplained:
            tri_mask, unexplained = other, left
    return line_mask | tri_mask | drawn, tri_mask


def pixel_facts(scene: Scene, expected: np.ndarray, actual: np.ndarray, alpha_bits: int = 8) -> PixelFacts:
    """The facts of two images. covered_e is read from the expected image's values here (any channel off the clear
    colour); compare() replaces it with the reference's fragments (reference_coverage over the pixels that
    differ). alpha_bits 0: the actual image's alpha is replaced by the expected's, so that nothing downstream
    compares it."""
    from . import kernels  # numba: imported on first use, not with the package
    clear = clear_rgba8(scene)
    channels = 4 if alpha_bits > 0 else 3
    # read-only whether the images are (golden images, lent GL images) or not: one compiled kernel (read_only_view)
    e8, a8 = (read_only_view(np.ascontiguousarray(image, dtype=np.uint8).reshape(-1, 4)) for image in (expected, actual))
    e16, a16, diff, covered_e, covered_a = kernels.pixel_differences(
        e8, a8, packed_rgba8(e8), packed_rgba8(a8), packed_rgba8(clear.astype(np.uint8))[0], _channel_mask(channels))
    return PixelFacts(width=scene.width, height=scene.height, clear=clear, expected=e16, actual=a16, diff=diff,
                      covered_e=covered_e, covered_a=covered_a, additive=scene.blend == "additive",
                      alpha_compared=channels == 4)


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
