"""Triangle coverage: the tie band, edge ownership, gaps and double hits (GL 4.6 section 14.6.1).

GL mandates no tie rule for centres exactly on an edge, only that a centre on an edge shared by two triangles is
produced exactly once, and lets implementations snap to their own subpixel grid. So:
- a pixel whose centre lies within the tie band of a triangle edge (the snapping uncertainty of both sides) may
  differ in coverage: `edge ownership`, allowed;
- outside the band, differing coverage is `coverage`, a failure;
- in a watertight scene counted with additive blending (every triangle the same colour, so a pixel holds k units
  for k hits), a centre inside the mesh read 0 times is a `gap` and one read twice or more is a `double hit`, band or
  no band: ownership may move between triangles, never vanish or double. Within BOUNDARY_ZONE_PX of the mesh's outer
  boundary a missing pixel is a boundary question (ownership or coverage), not a crack between triangles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..reference.framebuffer import to_unorm8
from ..reference.geometry import AttributeLayout, Primitives
from ..scene import Scene
from .pixels import PixelFacts, hit_counts
from .proximity import near_mask
from .verdict import Finding

BOUNDARY_ZONE_PX = 1.0
MAX_FINDING_PIXELS = 1000
CHUNK = 1 << 21  # (pixel, triangle) pairs per batch when testing which triangles hold a pixel centre


@dataclass
class TriangleResult:
    gap: np.ndarray          # flat pixel ids
    double: np.ndarray
    ownership: np.ndarray
    coverage: np.ndarray
    handled: np.ndarray      # (N,) bool: categorized here; the rest of the region is left to the shading gates
    findings: list[Finding] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def triangle_edges(tris: Primitives) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window-space edges (before snapping: the true edge both implementations snap) and their triangle."""
    w = tris.window[:, :, :2]
    p0 = w[:, [0, 1, 2]].reshape(-1, 2)
    p1 = w[:, [1, 2, 0]].reshape(-1, 2)
    return p0, p1, np.repeat(np.arange(len(w)), 3)


def _vertex_colours(tris: Primitives, layout: AttributeLayout, flat: bool) -> np.ndarray | None:
    """(n, 3, 4) colour of each vertex as drawn (front or back by facing), or None when fragments are lit."""
    if layout.stage != "colour":
        return None
    if flat:
        c = np.where(tris.front[:, None], tris.flat[:, layout.FRONT], tris.flat[:, layout.BACK])
        return np.repeat(c[:, None], 3, axis=1)
    return np.where(tris.front[:, None, None], tris.attributes[:, :, layout.FRONT], tris.attributes[:, :, layout.BACK])


def _unit_colour(colours: np.ndarray | None) -> np.ndarray | None:
    """The RGBA8 colour every fragment adds when all triangles have one colour (counting scenes), else None."""
    if colours is None or len(colours) == 0:
        return None
    c = to_unorm8(colours.reshape(-1, 4))
    return c[0] if np.all(c == c[0]) else None


def _boundary_edges(tris: Primitives) -> np.ndarray:
    """(3n,) bool: edges used by one triangle only (by snapped endpoints, either direction): the outer boundary."""
    v = tris.vertices
    a = v[:, [0, 1, 2]].reshape(-1, 2)
    b = v[:, [1, 2, 0]].reshape(-1, 2)
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    lo = np.where(swap[:, None], b, a)
    hi = np.where(swap[:, None], a, b)
    _, inv, counts = np.unique(np.concatenate([lo, hi], axis=1), axis=0, return_inverse=True, return_counts=True)
    return counts[inv.reshape(-1)] == 1


def _ownership_visible(pids: np.ndarray, width: int, tris: Primitives, colours: np.ndarray | None, band: float,
                       shading_lsb: int) -> np.ndarray:
    """For pixels covered in both images whose colour differs and whose centre is in the tie band: whether giving the
    centre to another triangle holding it (within the band) changes its colour by more than shading_lsb. Only then
    is the difference edge ownership; triangles sharing interpolated vertex colours agree on their shared edge, so
    a difference there is shading."""
    out = np.zeros(len(pids), bool)
    if colours is None or len(pids) == 0 or len(tris.order) < 2:
        return out
    w = tris.window[:, :, :2]
    area = ((w[:, 1, 0] - w[:, 0, 0]) * (w[:, 2, 1] - w[:, 0, 1])
            - (w[:, 2, 0] - w[:, 0, 0]) * (w[:, 1, 1] - w[:, 0, 1]))
    live = np.flatnonzero(area != 0)
    if len(live) < 2:
        return out
    w, area, colours = w[live], area[live], colours[live]
    orient = np.sign(area)
    step = max(CHUNK // len(live), 1)
    for start in range(0, len(pids), step):
        p = pids[start:start + step]
        cx = (p % width + 0.5)[:, None]
        cy = (p // width + 0.5)[:, None]
        lam = np.empty((len(p), len(live), 3))
        inside = np.ones((len(p), len(live)), bool)
        for e in range(3):
            a, b = w[:, (e + 1) % 3], w[:, (e + 2) % 3]
            dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
            f = (dx * (cy - a[:, 1]) - dy * (cx - a[:, 0])) * orient  # > 0 inside
            inside &= f >= -band * np.hypot(dx, dy)
            lam[:, :, e] = f / np.abs(area)
        lam = np.clip(lam, 0.0, 1.0)
        lam /= np.maximum(lam.sum(axis=2, keepdims=True), 1e-30)
        rgba = to_unorm8(np.einsum("ptk,tkc->ptc", lam, colours))
        big = np.where(inside[:, :, None], rgba, -1).max(axis=1)
        small = np.where(inside[:, :, None], rgba, 256).min(axis=1)
        spread = (big - small).max(axis=1)
        out[start:start + step] = (inside.sum(axis=1) >= 2) & (spread > shading_lsb)
    return out


def _finding(category: str, pids: np.ndarray, width: int, message: str) -> Finding:
    shown = pids[:MAX_FINDING_PIXELS]
    more = f" (first {MAX_FINDING_PIXELS} listed)" if len(pids) > MAX_FINDING_PIXELS else ""
    first = (int(pids[0] % width), int(pids[0] // width))
    return Finding(category, category, f"{message}, e.g. {first}{more}",
                   tuple((int(p % width), int(p // width)) for p in shown))


def classify_triangles(scene: Scene, facts: PixelFacts, tris: Primitives, layout: AttributeLayout, band: float,
                       region: np.ndarray, shading_lsb: int) -> TriangleResult:
    W, H = facts.width, facts.height
    N = W * H
    notes: list[str] = []
    p0, p1, _ = triangle_edges(tris)
    in_band = near_mask(p0, p1, band, W, H)
    colours = _vertex_colours(tris, layout, scene.shade_model == "flat")
    counting = False
    count_e = facts.covered_e.astype(np.int64)
    count_a = facts.covered_a.astype(np.int64)
    zone = np.zeros(N, bool)
    if scene.watertight:
        unit = _unit_colour(colours)
        if facts.additive and unit is not None and np.any(unit > 0):
            counting = True
            for count, values, cov in ((count_e, facts.expected, facts.covered_e),
                                       (count_a, facts.actual, facts.covered_a)):
                c = hit_counts(values, facts.clear, unit)
                count[:] = np.where(cov, np.maximum(c, 1), 0)
        elif not facts.additive:
            notes.append("watertight scene without additive blending: gaps are found, double hits are invisible")
        else:
            notes.append("watertight scene whose triangles differ in colour: hits cannot be counted, "
                         "gaps are found, double hits are not")
        edge_is_boundary = _boundary_edges(tris)
        zone = near_mask(p0[edge_is_boundary], p1[edge_is_boundary], max(BOUNDARY_ZONE_PX, band), W, H)

    differs = facts.differs & region
    if scene.watertight:
        interior = (count_e == 1) & ~zone
        double = differs & (count_a >= 2) & (count_a > count_e) & (count_e <= 1) if counting else np.zeros(N, bool)
        gap = differs & interior & (count_a == 0)
        cdiff = differs & (count_e != count_a) & ~double & ~gap
    else:
        double = gap = np.zeros(N, bool)
        cdiff = differs & (facts.covered_e != facts.covered_a)
    ownership = cdiff & in_band
    coverage = cdiff & ~in_band
    # covered in both with the same count, colour differs: edge ownership if the centre is on an edge where the
    # triangles holding it have different colours, else left to the shading gates
    colour_diff = differs & ~cdiff & ~gap & ~double & facts.covered_e & facts.covered_a
    q = np.flatnonzero(colour_diff & in_band)
    visible = _ownership_visible(q, W, tris, colours, band, shading_lsb)
    ownership[q[visible]] = True
    handled = gap | double | ownership | coverage

    findings = []
    g, d, o, c = (np.flatnonzero(m) for m in (gap, double, ownership, coverage))
    if len(g):
        findings.append(_finding("gap", g, W, f"gap: {len(g)} pixel centre(s) inside the watertight mesh produced "
                                              f"by no triangle"))
    if len(d):
        findings.append(_finding("double hit", d, W, f"double hit: {len(d)} pixel centre(s) produced by two or "
                                                     f"more triangles"))
    if len(c):
        findings.append(_finding("coverage", c, W, f"coverage: {len(c)} pixel(s) covered in one image only, "
                                                   f"farther than {band:.4g} px from every edge"))
    if len(o):
        findings.append(_finding("edge ownership", o, W, f"edge ownership: {len(o)} pixel centre(s) within "
                                                         f"{band:.4g} px of an edge owned differently"))
    return TriangleResult(g, d, o, c, handled, findings, notes)
