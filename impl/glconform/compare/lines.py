"""Line rule checks: the allowed deviations from the diamond-exit rule (GL 4.6 section 14.5.1), one by one.

Per segment, the expected fragments are the diamond-exit fragments of the reference geometry (snapped at the
reference's subpixel bits); the backend's fragments are the covered pixels of its image, each given to a segment:
first to the segments whose diamond-exit fragments contain it (those for which it is an inner fragment before those
for which it is a first or last one), else to the nearest segment whose window-space centre line passes within
CAPTURE_PX of the pixel centre. With additive blending a pixel value of k units is k fragments (duplicates and
omissions are visible); without blending a pixel is one fragment.

This module reads the images into a LineContext; compare.line_rules holds the four rules over it:
  rule 1  a correspondence between the produced and the diamond-exit fragments, in both directions;
  rule 2  the fragment count differs from diamond-exit's by at most one;
  rule 3  x-major: no two fragments in a column (y-major: in a row);
  rule 4  at an endpoint shared by two segments both x-major in the same x direction or both y-major in the same
          y direction: no fragment produced by both (checked with additive blending only), and no omitted fragment
          interrupting continuity.

Wide lines (14.5.2.1: a column or row of w fragments per step) are checked per column (row) group.

Where segments cross or overlap the image does not say which segment produced a pixel; a fragment is held against
rules 1-3 only if no other segment it fits could have produced it (so a violation is never a reading artefact).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..reference.framebuffer import to_unorm8
from ..reference.geometry import AttributeLayout, Primitives
from ..scene import Scene
from ..scene.arrays import read_only_view
from . import line_rules
from .line_rules import ALLOWED, VIOLATION  # noqa: F401 (the line categories, re-exported)
from .line_rules import ExpectedGroups, LineContext
from .keys import run_starts, unique
from .pixels import LineRaster, PixelFacts, channel_max, hit_counts
from .proximity import near_points, neighbourhood_walk, segment_neighbourhood, segments_near_segments
from .verdict import Finding

CAPTURE_PX = 3.0      # a fragment further than this from every segment is not a line fragment: "coverage"
NEAR_PX = 1.5         # an additional hit on a pixel goes to another segment only if it passes this close


@dataclass
class LineResult:
    allowed: np.ndarray      # flat pixel ids
    violation: np.ndarray
    coverage: np.ndarray
    handled: np.ndarray      # (N,) bool: the line-differing pixels (coverage or hit count differs)
    findings: list[Finding] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    allowance: np.ndarray | None = None  # (N,) extra LSB the shading gate grants line pixels (line_t_px)


def _segment_colours(scene: Scene, lines: Primitives, layout: AttributeLayout, seg: np.ndarray, pid: np.ndarray,
                     width: int, s: float) -> np.ndarray:
    """The RGBA8 colour one fragment of segment seg at pixel pid adds: the interpolated vertex colour at the pixel
    centre (14.5.1 eq. 14.5, without the perspective weights: enough to tell 1 hit from 2)."""
    if scene.shade_model == "flat":
        return to_unorm8(lines.flat[seg, :4])
    a = lines.vertices[seg, 0] / s
    d = (lines.vertices[seg, 1] - lines.vertices[seg, 0]) / s
    centre = np.stack([pid % width + 0.5, pid // width + 0.5], axis=1)
    t = np.clip(((centre - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-30), 0.0, 1.0)[:, None]
    c = (1 - t) * lines.attributes[seg, 0, layout.FRONT] + t * lines.attributes[seg, 1, layout.FRONT]
    return to_unorm8(c)


def _gradient(lines: Primitives, layout: AttributeLayout, seg: np.ndarray, s: float, flat: bool) -> np.ndarray:
    """Largest per-channel change of a segment's colour per pixel along it, in LSB."""
    if flat or layout.stage != "colour":
        return np.zeros(len(seg))
    c = lines.attributes[seg][:, :, layout.FRONT]
    length = np.hypot(*((lines.vertices[seg, 1] - lines.vertices[seg, 0]) / s).T)
    return channel_max(np.abs(c[:, 1] - c[:, 0])) * 255.0 / np.maximum(length, 1.0)


@dataclass
class _Candidates:
    """(segment, pixel) pairs within capture reach, grouped by pixel: per pixel the segments that expect it first
    (inner fragments before first and last ones), then by distance."""
    seg: np.ndarray
    pid: np.ndarray
    dist: np.ndarray
    expecting: np.ndarray
    inner: np.ndarray     # the segment expects the pixel, and not as its first or last fragment
    first: np.ndarray     # first pair of each pixel
    rank: np.ndarray      # position of the pair among its pixel's pairs
    fits: np.ndarray      # the pixel could be a fragment of the segment (rule 1, see _candidates)


def _candidates(ctx: LineContext, relevant: np.ndarray) -> _Candidates:
    """The (segment, pixel) pairs within capture reach of the relevant pixels ((N,) bool), grouped by pixel: the
    segments that expect a pixel first (those that cannot spare it before those for which it is a first or last
    fragment, which rule 2 lets them omit), then by distance; with whether the pixel could be the segment's fragment
    under rule 1: within one unit in x and y of one of its diamond-exit fragments, or, for a segment without any, of
    a pixel holding an endpoint. One compiled walk (kernels.line_candidates)."""
    capture = CAPTURE_PX + (ctx.width - 1) / 2
    v0, v1 = ctx.lines.vertices[:, 0] / ctx.s, ctx.lines.vertices[:, 1] / ctx.s
    walk = neighbourhood_walk(v0, v1, capture, ctx.W, ctx.H, relevant)
    if walk is None:
        none = np.zeros(0, bool)
        return _Candidates(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), none, none, none,
                           np.zeros(0, np.int64), none)
    g, e = ctx.groups, ctx.use_e
    from . import kernels  # numba: imported on first use, not with the package
    seg, pid, dist, expecting, inner, fits, rank = kernels.line_candidates(
        *walk, ctx.seg_e, ctx.xy_e[:, 0].copy(), ctx.xy_e[:, 1].copy(), g.has_e, g.ends, ctx.pid_e[e], ctx.seg_e[e],
        g.inner_e[e])  # copies: writeable whatever xy_e's length (one compiled kernel)
    return _Candidates(seg, pid, dist, expecting, inner, rank == 0, rank, fits)


def _asked(ctx: LineContext, relevant: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """((N,) bool: the relevant pixels whose candidates the rules can read, the segments those are read for, or
    None for every one). A segment the rules check (touched) is within capture reach of a differing pixel or
    expects one; the rules read its pixels, those of the segments it meets at a joint (rule 4), and at each such
    pixel every segment within reach (who takes the pixel). So the pixels within reach of those segments, and the
    differing ones, are enough; where those segments are most of them, every relevant pixel is asked (one walk
    instead of two). With additive blending a pixel's spare hits depend on the columns of the segments holding
    it, and those on theirs (_spare_hits): every pixel is asked."""
    if ctx.additive:
        return relevant, None
    W, H = ctx.W, ctx.H
    capture = CAPTURE_PX + (ctx.width - 1) / 2
    v0, v1 = ctx.lines.vertices[:, 0] / ctx.s, ctx.lines.vertices[:, 1] / ctx.s
    differing = relevant & ctx.facts.differs
    ii, jj = line_rules.joints(ctx)

    def with_partners(checked):
        partner = np.zeros(ctx.n_seg, bool)
        partner[jj[checked[ii]]] = True
        partner[ii[checked[jj]]] = True
        return np.flatnonzero(checked | partner)
    checked = np.zeros(ctx.n_seg, bool)
    checked[ctx.seg_e[ctx.use_e & differing[ctx.pid_e]]] = True
    # where the segments expecting a differing pixel are already most of them (scattered differences), the
    # segments near one can only add to them: every pixel is asked without the pixel queries
    if 2 * len(with_partners(checked)) >= ctx.n_seg:
        return relevant, None
    _, near, _ = near_points(np.flatnonzero(differing), v0, v1, capture, W, H)
    checked[near] = True
    segments = with_partners(checked)
    if 2 * len(segments) >= ctx.n_seg:
        return relevant, None
    _, x, y, _ = segment_neighbourhood(v0[segments], v1[segments], capture, W, H, relevant)
    asked = differing.copy()
    asked[y * W + x] = True
    return asked, segments


RESTRICT_BELOW = 0.25  # a context keeps only the segments near the checked ones when those are this share or fewer
RESTRICT_PAIRS = 1 << 22  # (checked, segment) box tests segments_near_segments may make at once (dense, ~16 MB)


def _restricted(ctx: LineContext, asked: np.ndarray, checked: np.ndarray | None) -> LineContext:
    """The context of the segments the rules can read, when the checked segments (_asked) are a small part of the
    scene: every segment within capture reach of an asked pixel or expecting one is within twice the reach of a
    checked segment (an asked pixel is within reach of one, or differs, and then a segment near it is checked), so
    the segments within that distance (segments_near_segments) hold every candidate at the asked pixels and every
    diamond-exit fragment there. The others are left out, with their fragments and groups; the rules see the same
    candidates and name segments by their index in the scene (LineContext.segment_ids). Otherwise (and where the
    box tests would exceed RESTRICT_PAIRS) ctx itself."""
    if checked is None or len(checked) > RESTRICT_BELOW * ctx.n_seg or len(checked) * ctx.n_seg > RESTRICT_PAIRS:
        return ctx
    reach = CAPTURE_PX + (ctx.width - 1) / 2
    v0, v1 = ctx.lines.vertices[:, 0] / ctx.s, ctx.lines.vertices[:, 1] / ctx.s
    keep = segments_near_segments(v0, v1, checked, 2 * reach + 1.0)  # a pixel more: nothing lost to rounding
    keep[ctx.seg_e[ctx.use_e & asked[ctx.pid_e]]] = True
    segments = np.flatnonzero(keep)
    if 2 * len(segments) >= ctx.n_seg:
        return ctx
    rows = keep[ctx.seg_e]
    renumber = np.cumsum(keep) - 1
    # read-only, as the raster's (scene.arrays.read_only_view: one compiled kernel)
    seg_e, pid_e = read_only_view(renumber[ctx.seg_e[rows]]), read_only_view(ctx.pid_e[rows])
    return LineContext(scene=ctx.scene, facts=ctx.facts, lines=ctx.lines.take(segments), W=ctx.W,
                       H=ctx.H, s=ctx.s, width=ctx.width, x_major=ctx.x_major[segments], delta=ctx.delta[segments],
                       additive=ctx.additive, seg_e=seg_e, xy_e=ctx.xy_e[rows], use_e=ctx.use_e[rows],
                       pid_e=pid_e, segment_ids=segments)


def _hit_counts(ctx: LineContext, cand: _Candidates, colours) -> tuple[np.ndarray, np.ndarray]:
    """Fragments per pixel in each image: with additive blending value / unit, otherwise one per covered pixel.
    colours(rows): the colour each of those candidate pairs' fragment adds (None: no per-hit unit colour)."""
    facts = ctx.facts
    count_e = facts.covered_e.astype(np.int64)
    count_a = facts.covered_a.astype(np.int64)
    if ctx.additive and len(cand.pid):
        if colours is not None:
            p0, unit = cand.pid[cand.first], colours(np.flatnonzero(cand.first))
            for count, values, cov in ((count_e, facts.expected, facts.covered_e),
                                       (count_a, facts.actual, facts.covered_a)):
                c = hit_counts(values[p0], facts.clear, unit)
                count[p0] = np.where(cov[p0], np.maximum(c, 1), 0)
        else:
            ctx.notes.append("line hit counts not read: per-fragment lighting leaves no per-hit unit colour")
    return count_e, count_a


def _line_differences(ctx: LineContext, cand: _Candidates, relevant, count_e, count_a, colours,
                      shading_lsb: int) -> np.ndarray:
    """The pixels that are a question of fragments: coverage or hit count differs; or covered in both, colour
    beyond the gate, where segments of different colours fit (which one ended on top is a fragment question)."""
    facts = ctx.facts
    line_diff = relevant & facts.differs & (count_e != count_a)
    if colours is not None and not ctx.additive:
        beyond = relevant & facts.covered_e & facts.covered_a & (facts.diff > shading_lsb)
        rows = np.flatnonzero(cand.fits & beyond[cand.pid])  # the backend covers them: facts.covered_a
        fp, fc = cand.pid[rows], colours(rows)  # still grouped by pixel
        if len(fp):
            starts = np.flatnonzero(run_starts(fp))
            spread = np.zeros(ctx.N, np.int64)
            spread[fp[starts]] = channel_max(np.maximum.reduceat(fc, starts) - np.minimum.reduceat(fc, starts))
            line_diff |= beyond & (spread > shading_lsb)
    return line_diff


def _assign(ctx: LineContext, cand: _Candidates, count_a: np.ndarray) -> None:
    """Give the backend's fragments (pixel, segment, hits) to segments; fill ctx's a_* arrays and may_*."""
    facts, N, width = ctx.facts, ctx.N, ctx.width
    act = facts.covered_a[cand.pid]
    if ctx.additive:
        c = count_a[cand.pid]
        kept = act & (cand.rank < c) & (cand.expecting | (cand.dist <= NEAR_PX + (width - 1) / 2) | (cand.rank == 0))
    else:
        kept = act & (cand.expecting | (cand.rank == 0))
    rows = np.flatnonzero(kept)  # once, for the several arrays read there
    a_seg, a_pid = cand.seg[rows], cand.pid[rows]
    a_hits = np.ones(len(a_seg), np.int64)
    if ctx.additive and len(a_pid):
        given = np.bincount(a_pid, minlength=N)
        rest = np.maximum(count_a[a_pid] - given[a_pid], 0)
        a_hits += np.where(cand.rank[rows] == 0, rest, 0)
    # where segments cross or overlap, the image does not say which segment a fragment (or a hit) came from: a
    # fragment given to one segment that fits another is movable, and a pixel that fits a segment but went to
    # another is optional for it; rules 1-3 hold if some reading of the image satisfies them.
    # The hits a segment keeps whatever the reading (rule 3): each other segment that fits the pixel may take one (a
    # second would be a duplicate of its own); without blending a pixel is one hit, so a movable one keeps none.
    # (Whether the other segment has room in that column is not asked: where three lines overlap, which of them
    # drew which pixel is a search this reading does not make, and a false duplicate would fail a conforming image.)
    from . import kernels  # numba: imported on first use, not with the package
    (ctx.a_seg, ctx.a_pid, ctx.a_hits, ctx.a_fit, ctx.a_movable, ctx.a_kept,
     ctx.a_bounds) = kernels.kept_by_segment(cand.pid, cand.seg, cand.fits, act, kept, a_hits, count_a, ctx.n_seg)
    spare = act & cand.fits & ~kept
    spare_seg = cand.seg[spare]
    ctx.optional = np.bincount(spare_seg, minlength=ctx.n_seg)
    # without blending a covered pixel may hold a fragment of every segment it fits. With additive blending its hits
    # are counted: one may be read as this segment's only if a segment it was given to can spare it (_spare_hits): a
    # crossing pixel read one hit short holds no fragment for the segment that lost it. A few passes let crossing
    # segments that each drew a pixel the other expects exchange them.
    if ctx.additive and len(a_pid):
        end = cand.expecting[rows] & ~cand.inner[rows]
        spare &= _spare_hits(ctx, a_seg, a_pid, a_hits, end, cand, spare)
        spare_seg = cand.seg[spare]
    ctx.may_seg = np.concatenate([a_seg, spare_seg])
    ctx.may_pid = np.concatenate([a_pid, cand.pid[spare]])


def _spare_hits(ctx: LineContext, a_seg, a_pid, a_hits, end, cand: _Candidates, spare: np.ndarray,
                passes: int = 4) -> np.ndarray:
    """Which spare (segment, pixel) candidates may be read as the segment's fragment under additive blending: a
    holder spares a hit where it has another fragment in that column, more than one hit, or where the pixel is its
    first or last fragment (rule 2 lets it omit that one)."""
    N, width = ctx.N, ctx.width
    span = 2 * (ctx.W + ctx.H) + 4

    def column_keys(seg, pid):
        major, _ = ctx.major(seg, np.stack([pid % ctx.W, pid // ctx.W], axis=1))
        return seg * span + major + ctx.W + ctx.H + 2

    kept_keys = column_keys(a_seg, a_pid)
    spare_keys = column_keys(cand.seg, cand.pid)
    usable = np.zeros(len(cand.pid), bool)
    for _ in range(passes):
        keys, per_col = np.unique(np.concatenate([kept_keys, spare_keys[spare & usable]]), return_counts=True)
        held = per_col[np.searchsorted(keys, kept_keys)]
        free = np.zeros(N, bool)
        free[a_pid[(held > width) | (a_hits > 1) | end]] = True
        usable = free[cand.pid]
    return usable


def _context(scene: Scene, facts: PixelFacts, raster: LineRaster, region: np.ndarray) -> LineContext:
    W, H, lines, width = facts.width, facts.height, raster.lines, raster.line_width
    s = float(1 << raster.bits)
    v0, v1 = lines.vertices[:, 0], lines.vertices[:, 1]
    delta = v1 - v0
    # lines clipped at the guard band take their whole snapped segment's fragments (13.7: clipping moves no fragment)
    seg_e, xy_e = raster.fragments()
    in_view, pid_e = raster.pixel_ids()
    use_e = in_view & region[pid_e]
    x_major = np.abs(delta[:, 0]) >= np.abs(delta[:, 1])
    return LineContext(scene=scene, facts=facts, lines=lines, W=W, H=H, s=s, width=width, x_major=x_major,
                       delta=delta, additive=facts.additive, seg_e=seg_e, xy_e=xy_e, use_e=use_e, pid_e=pid_e)


def classify_lines(scene: Scene, facts: PixelFacts, raster: LineRaster, layout: AttributeLayout, region: np.ndarray,
                   shading_lsb: int, line_t_px: float) -> LineResult:
    """Categorize the line-differing pixels of `region` ((N,) bool) and check the four rules. raster: the
    comparison's segments (window primitives at the reference's subpixel bits) and their fragments.

    Where segments cross or overlap (corners, reversals, crossings) the image cannot tell which segment produced a
    pixel (without blending it may even hold fragments of several): a fragment is held against a rule only if no
    other segment it fits could have produced it. Additive blending still shows duplicates and omissions."""
    N = facts.width * facts.height
    empty = np.zeros(0, np.int64)
    if len(raster.lines.order) == 0:
        return LineResult(empty, empty, empty, np.zeros(N, bool))
    ctx = _context(scene, facts, raster, region)
    relevant = region & (facts.covered_e | facts.covered_a)
    asked, checked = _asked(ctx, relevant)
    ctx = _restricted(ctx, asked, checked)
    ctx.groups = ExpectedGroups.build(ctx)
    cand = _candidates(ctx, asked)
    def pair_colours(rows: np.ndarray) -> np.ndarray:  # only the pairs a step reads are coloured
        return _segment_colours(scene, ctx.lines, layout, cand.seg[rows], cand.pid[rows], ctx.W, ctx.s)
    colours = pair_colours if layout.stage == "colour" and len(cand.pid) else None
    count_e, count_a = _hit_counts(ctx, cand, colours)
    ctx.line_diff = _line_differences(ctx, cand, relevant, count_e, count_a, colours, shading_lsb)
    _assign(ctx, cand, count_a)

    e_only_pairs = ctx.use_e & ctx.line_diff[ctx.pid_e] & ~facts.covered_a[ctx.pid_e]
    owned = np.zeros(N, bool)
    owned[ctx.a_pid[ctx.line_diff[ctx.a_pid]]] = True
    owned[ctx.pid_e[e_only_pairs]] = True
    coverage = np.flatnonzero(ctx.line_diff & ~owned)
    # the segments a differing pixel was given to, and those that expect one (with additive blending a pixel read
    # short of hits may still hold a fragment: the segment that lost it is touched too)
    expects_diff = ctx.use_e & ctx.line_diff[ctx.pid_e]
    ctx.touched = unique(np.concatenate([ctx.a_seg[ctx.line_diff[ctx.a_pid]], ctx.seg_e[expects_diff]]))

    # shading allowance: t stepped along the major axis instead of projected (see compare.tolerance)
    allowance = np.zeros(N)
    if line_t_px > 0 and len(cand.pid):
        per_segment = _gradient(ctx.lines, layout, np.arange(ctx.n_seg), ctx.s, scene.shade_model == "flat")
        allowance[cand.pid[cand.first]] = line_t_px * per_segment[cand.seg[cand.first]]

    findings = line_rules.check(ctx)
    if len(coverage):
        findings.append(Finding("coverage", "coverage",
                                f"coverage: {len(coverage)} pixel(s) differ farther than {CAPTURE_PX:g} px from every "
                                f"line segment, e.g. {line_rules.pixel_xy(coverage[:1], ctx.W)[0]}",
                                line_rules.pixel_xy(coverage, ctx.W)))
    pix_owned = np.flatnonzero(ctx.line_diff & owned)
    viol = pix_owned[ctx.violation[pix_owned]]
    allow = pix_owned[~ctx.violation[pix_owned]]
    return LineResult(allow, viol, coverage, ctx.line_diff.copy(), findings, ctx.notes, allowance)
