"""Triangle coverage: the tie band, edge ownership, gaps and double hits (GL 4.6 section 14.6.1).

GL mandates no tie rule for centres exactly on an edge, only that a centre on an edge shared by two polygons lying on
either side of it (identical endpoints) is produced by exactly one of them, and lets implementations snap to their
own subpixel grid. So:
- an edge is shared where the triangles using it (by snapped endpoints, either direction) lie as many on one side as
  on the other: across it the mesh covers the plane the same number of times, whoever owns it. The reference is
  rendered at the backend's subpixel bits, so an edge shared in the reference is shared for the backend;
- a centre on or within the tie band of a shared edge is produced by exactly one of its two triangles; more widely,
  a centre within CRACK_PX of a shared edge and not within the band of a boundary edge (one whose two sides differ)
  is covered exactly as many times in every conforming image as in the reference's: fewer is a `gap` (a crack
  between the triangles), more a `double hit` (the neighbour across the edge reaching over it), whichever triangle
  owns the edge and however near the mesh's outer boundary it lies. Hits are counted with additive blending where
  every triangle has one colour (a pixel holds k units for k hits); otherwise a centre there left at the clear
  colour is a gap, and double hits are invisible (the verdict says so where it matters);
- elsewhere, a pixel within the tie band of an edge may differ in coverage: `edge ownership`, allowed (a centre on a
  boundary edge, a mesh's outer vertex included, is a boundary question); outside the band, differing coverage is
  `coverage`, a failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..reference.framebuffer import to_unorm8
from ..reference.geometry import AttributeLayout, Primitives
from ..scene import Scene
from .keys import run_starts, unique, unique_rows
from .pixels import PixelFacts, TriangleRaster, channel_max, hit_counts, memoized_arrays
from .proximity import boxes_holding, near_any, near_points
from .verdict import Finding

CRACK_PX = 1.0  # a triangle taking (or leaving) a pixel across a shared edge does so within a pixel of the edge
NEIGHBOUR_PX = 1.5  # how far from its edges a triangle may produce a pixel another triangle owns
MAX_FINDING_PIXELS = 1000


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


@dataclass
class MeshEdges:
    """The distinct edges of the triangles that produce fragments (non-zero snapped area), in window coordinates."""

    p0: np.ndarray       # (m, 2) float64 endpoints, pixels
    p1: np.ndarray
    shared: np.ndarray   # (m,) bool: as many triangles on each side (14.6.1 "on either side of a common edge")
    edge: np.ndarray     # (r,) for each use of an edge by a triangle: the edge
    triangle: np.ndarray  # (r,) and the triangle (index into tris)


def mesh_edges(tris: Primitives, bits: int) -> MeshEdges:
    """Edges by snapped endpoints, either direction. Oriented counter-clockwise, a triangle traverses its edge with
    its interior on the left, so the triangles on the two sides of an edge traverse it in opposite directions: an
    edge whose traversals cancel is shared, any other is a boundary of the covered region."""
    return MeshEdges(*memoized_arrays(tris, ("mesh edges", bits), lambda: _mesh_edges(tris, bits)))


def _mesh_edges(tris: Primitives, bits: int) -> tuple[np.ndarray, ...]:
    v = np.asarray(tris.vertices, dtype=np.int64).reshape(-1, 3, 2)
    area = (v[:, 1, 0] - v[:, 0, 0]) * (v[:, 2, 1] - v[:, 0, 1]) - (v[:, 2, 0] - v[:, 0, 0]) * (v[:, 1, 1] - v[:, 0, 1])
    live = np.flatnonzero(area != 0)
    v = v[live]
    cw = area[live] < 0
    v[cw] = v[cw][:, [0, 2, 1]]
    a = v[:, [0, 1, 2]].reshape(-1, 2)
    b = v[:, [1, 2, 0]].reshape(-1, 2)
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    lo = np.where(swap[:, None], b, a)
    hi = np.where(swap[:, None], a, b)
    if len(lo) == 0:
        z, e = np.zeros((0, 2)), np.zeros(0, np.int64)
        return z, z.copy(), np.zeros(0, bool), e, e.copy()
    keys, inv = unique_rows(np.concatenate([lo, hi], axis=1))
    net = np.bincount(inv, weights=np.where(swap, -1, 1), minlength=len(keys))
    s = float(1 << bits)
    return keys[:, :2] / s, keys[:, 2:] / s, net == 0, inv, np.repeat(live, 3)


def _neighbours(pids: np.ndarray, facts: PixelFacts, tris: Primitives, colours: np.ndarray, band: float,
                raster: TriangleRaster) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(pixel, triangle) pairs for the triangles with an edge within NEIGHBOUR_PX of each pixel centre (a triangle
    that takes a pixel it should not is that close), with the RGBA8 colour the triangle gives the pixel
    (perspective-correct barycentrics at the centre, clamped to the triangle) and whether the centre lies in the
    triangle or within `band` of it."""
    W, H = facts.width, facts.height
    n = len(tris.order)
    p0, p1, owner = triangle_edges(tris)
    row, seg, _ = near_points(pids, p0, p1, NEIGHBOUR_PX, W, H)
    near_keys = pids[row] * n + owner[seg]
    # and the triangles that hold the centre well inside: where triangles overlap (depth test, later triangles on
    # top), moving one triangle's edge shows the one underneath, whose own edges may be far away
    w2 = tris.window[:, :, :2]
    over = boxes_holding(pids, w2.min(axis=1) - 1.0, w2.max(axis=1) + 1.0, W, H)  # snapping moves < 1 px
    t_in, xy_in, _ = raster.fragments(over, wanted=pids)
    pairs = unique(np.concatenate([near_keys, (xy_in[:, 1] * W + xy_in[:, 0]) * n + over[t_in]]))
    pid, tri = pairs // n, pairs % n
    w = tris.window[tri, :, :2]
    c = np.stack([pid % W + 0.5, pid // W + 0.5], axis=1)
    area = ((w[:, 1, 0] - w[:, 0, 0]) * (w[:, 2, 1] - w[:, 0, 1])
            - (w[:, 2, 0] - w[:, 0, 0]) * (w[:, 1, 1] - w[:, 0, 1]))
    safe = np.where(area == 0, 1e-30, area)
    lam = np.empty((len(pid), 3))
    inside = area != 0
    for e in range(3):
        a, b = w[:, (e + 1) % 3], w[:, (e + 2) % 3]
        d = b - a
        f = (d[:, 0] * (c[:, 1] - a[:, 1]) - d[:, 1] * (c[:, 0] - a[:, 0])) * np.sign(safe)  # > 0 inside
        inside &= f >= -band * np.hypot(d[:, 0], d[:, 1])
        lam[:, e] = f / np.abs(safe)
    lam = np.clip(lam, 0.0, 1.0) * tris.inv_w[tri]  # 14.6.1 eq. 14.9: perspective-correct weights
    lam /= np.maximum(lam.sum(axis=1, keepdims=True), 1e-30)
    return pid, tri, to_unorm8(np.einsum("nk,nkc->nc", lam, colours[tri])), inside


def _other_fragments(pids: np.ndarray, in_band: np.ndarray, facts: PixelFacts, tris: Primitives,
                     colours: np.ndarray | None, band: float, shading_lsb: int, raster: TriangleRaster) -> np.ndarray:
    """For pixels covered in both images whose colour differs beyond the gate: whether the difference is which
    triangle produced the pixel rather than how it was shaded.
    - centre in the tie band: two triangles hold it (within the band) and give it colours more than the gate
      apart (edge ownership moved across a colour edge);
    - anywhere: the backend's colour is what a neighbouring triangle gives the pixel and the reference's is not,
      by more than continuous shading explains (that triangle's gradient over the distance).
    Triangles sharing interpolated vertex colours agree on their shared edge, so a difference there is shading."""
    out = np.zeros(len(pids), bool)
    if colours is None or len(pids) == 0 or len(tris.order) < 2:
        return out
    N = facts.width * facts.height
    pid, tri, c, inside = _neighbours(pids, facts, tris, colours, band, raster)
    hit = np.zeros(N, bool)
    # tie band: spread of the colours of the triangles holding the centre
    sel = inside & in_band[pid]
    if sel.any():
        sp, sc = pid[sel], c[sel]
        starts = np.flatnonzero(run_starts(sp))  # pairs are sorted by pixel
        count = np.diff(np.append(starts, len(sp)))
        spread = channel_max(np.maximum.reduceat(sc, starts) - np.minimum.reduceat(sc, starts))
        hit[sp[starts][(count >= 2) & (spread > shading_lsb)]] = True
    to_actual = channel_max(np.abs(c - facts.actual[pid]))
    to_expected = channel_max(np.abs(c - facts.expected[pid]))
    # the steepest neighbour bounds how far continuous shading can stray across NEIGHBOUR_PX (the triangle that
    # holds the pixel in the reference is one of them)
    grad = _gradient(tris, colours)[tri]
    starts = np.flatnonzero(run_starts(pid))
    steepest = np.repeat(np.maximum.reduceat(grad, starts), np.diff(np.append(starts, len(pid))))
    continuity = 2 * NEIGHBOUR_PX * steepest
    hit[pid[(to_actual <= shading_lsb) & (to_expected > shading_lsb + continuity)]] = True
    return hit[pids]


def _gradient(tris: Primitives, colours: np.ndarray) -> np.ndarray:
    """(n,) the largest per-channel colour gradient of each triangle, LSB per pixel."""
    w = tris.window[:, :, :2]
    e = np.stack([w[:, 1] - w[:, 0], w[:, 2] - w[:, 0]], axis=1)          # (n, 2, 2) rows: edge vectors
    dc = np.stack([colours[:, 1] - colours[:, 0], colours[:, 2] - colours[:, 0]], axis=1) * 255.0  # (n, 2, 4)
    det = e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]
    safe = np.where(det == 0, 1.0, det)
    inv = np.stack([np.stack([e[:, 1, 1], -e[:, 0, 1]], axis=1),
                    np.stack([-e[:, 1, 0], e[:, 0, 0]], axis=1)], axis=1) / safe[:, None, None]
    g = np.einsum("nij,njc->nic", inv, dc)                                 # (n, 2, 4): d colour / dx, dy
    return np.where(det == 0, 0.0, channel_max(np.hypot(g[:, 0], g[:, 1])))


def _finding(category: str, pids: np.ndarray, width: int, message: str) -> Finding:
    shown = pids[:MAX_FINDING_PIXELS]
    more = f" (first {MAX_FINDING_PIXELS} listed)" if len(pids) > MAX_FINDING_PIXELS else ""
    first = (int(pids[0] % width), int(pids[0] // width))
    return Finding(category, category, f"{message}, e.g. {first}{more}",
                   tuple((int(p % width), int(p // width)) for p in shown))


@dataclass
class SharedCentres:
    """Pixel centres near shared edges, (N,) bool masks, and which triangles share those edges."""

    on_edge: np.ndarray   # on or within the tie band of a shared edge: one of its two triangles produces it
    judged: np.ndarray    # covered as many times as in the reference by every conforming image (see below)
    sharing: np.ndarray   # sorted pixel * n + triangle keys: the triangles sharing an edge CRACK_PX from the pixel


def shared_edge_centres(tris: Primitives, bits: int, band: float, width: int, height: int,
                        asked: np.ndarray) -> SharedCentres:
    """judged: within max(band, CRACK_PX) of a shared edge and farther than `band` from every boundary edge. Across a
    shared edge the mesh covers the plane as often on one side as on the other, so whoever owns the edge, a
    conforming image covers these centres as many times as the reference: one hit fewer is a crack between the two
    triangles, one more is the neighbour across the edge reaching over it. (A centre on a boundary edge, such as a
    shared edge's endpoint on the mesh's outer boundary, is a boundary question: the reference's top-left rule
    leaves a square mesh's lower-left corner out, its bottom-left rule takes it.) The masks are found at the pixels
    asked ((N,) bool; false elsewhere), sharing for those pixels."""
    edges = mesh_edges(tris, bits)
    N = width * height
    ids = np.flatnonzero(edges.shared)
    pids = np.flatnonzero(asked)
    row, seg, dist = near_points(pids, edges.p0[ids], edges.p1[ids], max(band, CRACK_PX), width, height)
    pid = pids[row]
    on_edge, near = np.zeros(N, bool), np.zeros(N, bool)
    on_edge[pid[dist <= band]] = True
    near[pid] = True
    # each (pixel, shared edge) with each triangle using that edge
    order = np.argsort(edges.edge, kind="stable")
    uses = np.bincount(edges.edge, minlength=len(edges.shared))
    first = np.cumsum(uses) - uses
    e = ids[seg]
    n_rows = uses[e]
    rows = order[np.repeat(first[e], n_rows) + np.arange(n_rows.sum()) - np.repeat(np.cumsum(n_rows) - n_rows, n_rows)]
    sharing = unique(np.repeat(pid, n_rows) * max(len(tris.order), 1) + edges.triangle[rows])
    if not near.any():
        return SharedCentres(on_edge, near, sharing)
    boundary = ~edges.shared
    near_ids = np.flatnonzero(near)
    judged = np.zeros(N, bool)
    judged[near_ids] = ~near_any(near_ids, edges.p0[boundary], edges.p1[boundary], band, width, height)
    return SharedCentres(on_edge, judged, sharing)


def _pair_colours(pids: np.ndarray, facts: PixelFacts, tris: Primitives, colours: np.ndarray, band: float,
                  raster: TriangleRaster, sharing: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(pixel, colour, shares the edge) for the triangles near each pixel (see _neighbours), the colour in RGBA8
    or, for a backend without destination alpha, RGB."""
    pid, tri, c, _ = _neighbours(pids, facts, tris, colours, band, raster)
    return pid, c[:, :4 if facts.alpha_compared else 3], np.isin(pid * max(len(tris.order), 1) + tri, sharing)


def _additive_hits(pids: np.ndarray, facts: PixelFacts, tris: Primitives, colours: np.ndarray | None, band: float,
                   shading_lsb: int, raster: TriangleRaster, sharing: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Additive blending, triangles of different colours: (gap, double) for centres near a shared edge whose value
    is the expected one less, or plus, the colour a triangle sharing the edge gives the centre (one hit fewer or
    one more; the sum saturates at 255)."""
    none = np.zeros(len(pids), bool)
    if colours is None or len(pids) == 0:
        return none, none.copy()
    pid, c, pair = _pair_colours(pids, facts, tris, colours, band, raster, sharing)
    pid, c = pid[pair], c[pair]
    k = c.shape[1]
    e, a, clear = facts.expected[pid, :k], facts.actual[pid, :k], facts.clear[:k]
    gate = 2 * shading_lsb  # two fragments' rounding
    more = (channel_max(np.abs(np.minimum(e + c, 255) - a)) <= gate) & (channel_max(c) > gate)
    fewer = (channel_max(np.abs(np.maximum(e - c, clear) - a)) <= gate) & (channel_max(c) > gate)
    N = facts.width * facts.height
    gap, double = np.zeros(N, bool), np.zeros(N, bool)
    gap[pid[fewer & ~more]] = True
    double[pid[more & ~fewer]] = True
    return gap[pids] & ~double[pids], double[pids] & ~gap[pids]


def _beneath(pids: np.ndarray, facts: PixelFacts, tris: Primitives, colours: np.ndarray | None, band: float,
             shading_lsb: int, raster: TriangleRaster, sharing: np.ndarray) -> np.ndarray:
    """For centres near a shared edge, covered in both images with colours beyond the gate: whether the backend
    shows a triangle that does not share the edge (what lies beneath the mesh) and neither triangle that does:
    the centre was produced by neither of them, a gap (14.6.1 "neither = gap" where colours tell triangles apart)."""
    out = np.zeros(len(pids), bool)
    if colours is None or len(pids) == 0:
        return out
    pid, c, pair = _pair_colours(pids, facts, tris, colours, band, raster, sharing)
    shows = channel_max(np.abs(c - facts.actual[pid, :c.shape[1]])) <= shading_lsb
    N = facts.width * facts.height
    other = np.zeros(N, bool)
    own = np.zeros(N, bool)
    other[pid[shows & ~pair]] = True
    own[pid[shows & pair]] = True
    return (other & ~own)[pids]


def _hits(facts: PixelFacts, unit: np.ndarray, pids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hit counts of both images at pixels pids (additive blending, one colour for every triangle): k units for k
    hits."""
    out = []
    for values, cov in ((facts.expected, facts.covered_e), (facts.actual, facts.covered_a)):
        out.append(np.where(cov[pids], np.maximum(hit_counts(values[pids], facts.clear, unit), 1), 0))
    return out[0], out[1]


def _judged_note(facts: PixelFacts, counting: bool) -> str | None:
    if counting:
        return None
    if not facts.additive:
        return "shared edges without additive blending: gaps are found, double hits are invisible"
    return None  # different colours added: a hit more or fewer is told by the colour it adds


def classify_triangles(scene: Scene, facts: PixelFacts, tris: Primitives, layout: AttributeLayout, band: float,
                       region: np.ndarray, shading_lsb: int, bits: int,
                       raster: TriangleRaster | None = None) -> TriangleResult:
    """bits: the subpixel bits tris.vertices are snapped to (the reference's); raster: their fragments, shared
    with the comparison's other steps."""
    W, H = facts.width, facts.height
    raster = TriangleRaster(tris.vertices, bits, W, H) if raster is None else raster
    notes: list[str] = []
    p0, p1, _ = triangle_edges(tris)
    differs = facts.differs & region
    # every category is of differing pixels: the steps below are per differing pixel (position k of `asked`)
    asked = np.flatnonzero(differs)  # only differing pixels ask for the bands
    in_band = np.zeros(W * H, bool)
    in_band[asked] = near_any(asked, p0, p1, band, W, H)
    shared = shared_edge_centres(tris, bits, band, W, H, differs)
    covered_e, covered_a = facts.covered_e[asked], facts.covered_a[asked]
    beyond = facts.diff[asked] > shading_lsb  # past the shading gate
    judged = shared.judged[asked] & covered_e
    colours = _vertex_colours(tris, layout, scene.shade_model == "flat")
    # hit counts: with additive blending and one colour for every triangle, a pixel holds k units for k hits
    count_e, count_a = covered_e, covered_a  # a covered pixel is one hit (0 or 1, compared only)
    unit = _unit_colour(colours) if facts.additive else None
    if unit is not None and not facts.alpha_compared:
        unit = unit.copy()
        unit[3] = 0  # never count in a channel the backend does not have
    counting = unit is not None and bool(np.any(unit > 0))
    if counting:
        count_e, count_a = _hits(facts, unit, asked)
    # centres on shared edges: covered as often as in the reference (14.6.1), else a gap or a double hit
    gap = judged & (count_a < count_e)
    double = judged & (count_a > count_e)
    if counting and hit_counts(facts.expected, facts.clear, unit).max() <= 1:
        # a mesh covering every pixel at most once: a centre on a shared edge hit twice was produced by both
        # triangles, also where the edge meets the outer boundary (no tie rule takes a boundary vertex twice)
        double |= shared.on_edge[asked] & (count_a >= 2)
    if not counting:  # colour tells triangles apart: a centre showing what lies beneath the mesh is a gap too
        k = np.flatnonzero(judged & covered_a & beyond)
        if facts.additive:  # one hit fewer or more of a triangle sharing the edge
            fewer, more = _additive_hits(asked[k], facts, tris, colours, band, shading_lsb, raster, shared.sharing)
            gap[k[fewer]] = True
            double[k[more]] = True
        else:
            gap[k[_beneath(asked[k], facts, tris, colours, band, shading_lsb, raster, shared.sharing)]] = True
    if judged.any() and (note := _judged_note(facts, counting)):
        notes.append(note)
    cdiff = (count_e != count_a) & ~double & ~gap
    # covered in both with the same count, colour beyond the gate: another triangle's fragment (ownership in the
    # band, coverage outside it), else left to the shading gates
    k = np.flatnonzero(~cdiff & ~gap & ~double & covered_e & covered_a & beyond)
    cdiff[k[_other_fragments(asked[k], in_band, facts, tris, colours, band, shading_lsb, raster)]] = True
    band_k = in_band[asked]
    handled = np.zeros(W * H, bool)
    handled[asked[gap | double | cdiff]] = True
    g, d, o, c = asked[gap], asked[double], asked[cdiff & band_k], asked[cdiff & ~band_k]

    findings = []
    if len(g):
        findings.append(_finding("gap", g, W, f"gap: {len(g)} pixel centre(s) on (or within {CRACK_PX:g} px of) an "
                                              f"edge shared by two triangles produced by neither"))
    if len(d):
        findings.append(_finding("double hit", d, W, f"double hit: {len(d)} pixel centre(s) on (or within "
                                                     f"{CRACK_PX:g} px of) an edge shared by two triangles produced "
                                                     f"by both"))
    if len(c):
        findings.append(_finding("coverage", c, W, f"coverage: {len(c)} pixel(s) covered differently (in one image "
                                                   f"only, or by another triangle), farther than {band:.4g} px "
                                                   f"from every edge"))
    if len(o):
        findings.append(_finding("edge ownership", o, W, f"edge ownership: {len(o)} pixel centre(s) within "
                                                         f"{band:.4g} px of an edge owned differently"))
    return TriangleResult(g, d, o, c, handled, findings, notes)
