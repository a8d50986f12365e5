"""The four allowed deviations from the diamond-exit rule (GL 4.6 section 14.5.1), one function per rule, over the
LineContext that compare.lines reads from the images.

Rule 1 is a correspondence between the produced fragments of a segment and its diamond-exit fragments, one to one
and order-preserving along the major axis: a produced fragment in column m (x-major; row for y-major) corresponds to
the diamond-exit fragment of column m - d, with one offset d in {-1, 0, 1} for the whole segment (an algorithm that
steps one column at a time keeps its offset; d = 1 is, e.g., a line drawn one unit later along its major axis). It
holds in both directions:
  - every produced fragment lies within one unit (x and y) of its corresponding fragment; a fragment just past
    either end of the shifted range (Bresenham's final endpoint) corresponds to the end fragment of the segment and
    must lie within one unit of it: it is the one extra fragment rule 2 allows;
  - every diamond-exit fragment has a corresponding fragment, except the first and the last: 14.5.1 allows other
    algorithms "because the initial and final conditions of the diamond-exit rule may be difficult to implement",
    so rule 2's one-fragment allowance is one at an end, never a hole inside a segment. (Where the viewport or a
    triangle's region cuts a segment, the fragments next to the cut count as ends: their correspondents may lie
    beyond it.)
A segment with no diamond-exit fragment at all (inside one diamond) may produce one fragment (rule 2) within one
unit of a pixel holding an endpoint. Wide lines correspond per column group: a fragment within one unit of the
corresponding group's span, and every inner group matched by a column of w fragments (14.5.2.1: the width-1
fragment becomes a column of w).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..reference.geometry import Primitives
from ..scene import Scene
from .keys import run_starts, unique, unique_rows
from .pixels import PixelFacts, memoized_arrays
from .verdict import Finding

ALLOWED = "diamond-exit: allowed"
VIOLATION = "diamond-exit: violation"
JOINT_REACH = 2       # columns (rows) each side of a joint checked for continuity (rule 4)
MAX_FINDING_PIXELS = 1000
OFFSETS = (0, 1, -1)  # rule 1 major-axis offsets, in order of preference when several explain the image equally
_OFF = np.int64(1 << 30)   # (segment, major) keys: major coordinates are within the guard band, |c| < 2^30
_KEY = np.int64(1 << 31)


def pixel_xy(pids: np.ndarray, width: int) -> tuple[tuple[int, int], ...]:
    pids = unique(np.asarray(pids, dtype=np.int64))[:MAX_FINDING_PIXELS]
    return tuple(zip((pids % width).tolist(), (pids // width).tolist()))


def frag_xy(frags: np.ndarray) -> tuple[tuple[int, int], ...]:
    return tuple(map(tuple, np.asarray(frags[:MAX_FINDING_PIXELS], dtype=np.int64).reshape(-1, 2).tolist()))


@dataclass
class LineContext:
    """What the rules read: the segments, their diamond-exit fragments, the backend's fragments given to segments
    (a_*: one row per (segment, pixel), sorted by segment), and the pixels the rules mark as violations."""
    scene: Scene
    facts: PixelFacts
    lines: Primitives
    W: int
    H: int
    s: float                      # subpixel units per pixel
    width: int                    # line width in fragments (14.5.2.1)
    x_major: np.ndarray           # (n,) bool
    delta: np.ndarray             # (n, 2) v1 - v0, subpixel units
    additive: bool
    seg_e: np.ndarray             # diamond-exit fragments, ordered by segment (all, in the viewport or not)
    xy_e: np.ndarray
    use_e: np.ndarray             # in the viewport and the region: counted
    pid_e: np.ndarray
    groups: "ExpectedGroups" = None  # type: ignore[assignment]
    line_diff: np.ndarray = None  # type: ignore[assignment]  (N,) bool: the pixels that are a fragment question
    a_seg: np.ndarray = None      # type: ignore[assignment]
    a_pid: np.ndarray = None      # type: ignore[assignment]
    a_hits: np.ndarray = None     # type: ignore[assignment]
    a_fit: np.ndarray = None      # type: ignore[assignment]
    a_movable: np.ndarray = None  # type: ignore[assignment]  fits another segment too: never blamed on this one
    a_kept: np.ndarray = None     # type: ignore[assignment]  hits it holds in every reading (rule 3)
    a_bounds: np.ndarray = None   # type: ignore[assignment]
    optional: np.ndarray = None   # type: ignore[assignment]  (n,) pixels that fit a segment but went to another
    may_seg: np.ndarray = None    # type: ignore[assignment]  (segment, pixel) pairs that may be read as the
    may_pid: np.ndarray = None    # type: ignore[assignment]  segment's fragment (rule 1's "has a fragment")
    touched: np.ndarray = None    # type: ignore[assignment]  segments with differing pixels
    violation: np.ndarray = None  # type: ignore[assignment]
    unmatched: tuple | None = None  # (per a-row, per diamond-exit row) bool, see _unmatched
    joints: tuple | None = None     # (i, j) segments meeting head to tail, running the same way (see joints)
    notes: list[str] = field(default_factory=list)
    failed: set = field(default_factory=set)  # segments that break rule 1, 2 or 3
    segment_ids: np.ndarray | None = None  # each segment's index in the scene (a context of some of them only)
    _named: tuple | None = field(default=None, repr=False)  # what name() and prim() print, as Python values
    _name_of: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.violation = np.zeros(self.W * self.H, bool)

    @property
    def N(self) -> int:
        return self.W * self.H

    @property
    def n_seg(self) -> int:
        return len(self.lines.order)

    @property
    def slack(self) -> int:
        """Rule 2: one fragment, or one column group of a wide line."""
        return 1 if self.width == 1 else self.width

    def major(self, seg: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xm = self.x_major[seg]
        return np.where(xm, xy[:, 0], xy[:, 1]), np.where(xm, xy[:, 1], xy[:, 0])

    def frags_of(self, i: int):
        sl = slice(self.a_bounds[i], self.a_bounds[i + 1])
        pid = self.a_pid[sl]
        return pid, np.stack([pid % self.W, pid // self.W], axis=1), self.a_hits[sl]

    def expected_of(self, i: int):
        sl = slice(self.groups.e_bounds[i], self.groups.e_bounds[i + 1])
        return self.xy_e[sl], self.use_e[sl], self.pid_e[sl]

    def mark(self, pids) -> None:
        pids = np.asarray(pids, np.int64)
        self.violation[pids[self.line_diff[pids]]] = True

    def number(self, i: int) -> int:
        """Segment i's index in the scene (what findings call it)."""
        return i if self.segment_ids is None else int(self.segment_ids[i])

    def _names(self) -> tuple:
        """(window coordinates, draw, primitive, x-major) of every segment as Python lists: findings name
        thousands of segments."""
        if self._named is None:
            self._named = ((self.lines.vertices / self.s).tolist(), self.lines.draw_index.tolist(),
                           self.lines.primitive_index.tolist(), self.x_major.tolist())
        return self._named

    def name(self, i: int) -> str:
        """How findings name segment i (each name made once: a segment may break several rules)."""
        found = self._name_of.get(i)
        if found is None:
            window, draw, primitive, x_major = self._names()
            (ax, ay), (bx, by) = window[i][0][:2], window[i][1][:2]
            found = self._name_of[i] = (
                f"segment {self.number(i)} (draw {int(draw[i])}, primitive {int(primitive[i])}: "
                f"({ax:.2f}, {ay:.2f}) -> ({bx:.2f}, {by:.2f}), {'x' if x_major[i] else 'y'}-major)")
        return found

    def prim(self, i: int) -> tuple[tuple[int, int], ...]:
        _, draw, primitive, _ = self._names()
        return ((int(draw[i]), int(primitive[i])),)


@dataclass
class ExpectedGroups:
    """The diamond-exit fragments per (segment, major coordinate): the column (row) groups rule 1 corresponds, in
    the order of those keys. Each segment's groups sit in a dense range of slots, one per major coordinate from one
    before its fragments' lowest to one after their highest, so a (segment, major) lookup is an index (slots)."""
    lo: np.ndarray        # minor span of the group
    hi: np.ndarray
    used: np.ndarray      # the group holds a counted fragment (in the viewport and the region)
    whole: np.ndarray     # every fragment of the group is counted, one unit inside the viewport in the minor axis
    g_seg: np.ndarray
    g_slot: np.ndarray
    slot_group: np.ndarray  # (slots,) the group in each slot, -1 where none
    base: np.ndarray      # (n + 1,) each segment's first slot
    frag_group: np.ndarray  # per diamond-exit fragment: its group
    has_e: np.ndarray     # (n,) the segment has diamond-exit fragments
    e_lo: np.ndarray      # (n,) first and last major coordinate of all its fragments
    e_hi: np.ndarray
    inner: np.ndarray     # counted, and so are the groups before and after it: neither a first nor a last one (of
                          # the segment, or where the viewport or a triangle's region cuts it)
    inner_e: np.ndarray   # per diamond-exit fragment: counted, in an inner group
    ends: np.ndarray      # (n, 2, 2) pixels holding the endpoints
    e_bounds: np.ndarray  # (n + 1,) slices of the diamond-exit output per segment

    @classmethod
    def build(cls, ctx: LineContext) -> "ExpectedGroups":
        n, W, H = ctx.n_seg, ctx.W, ctx.H
        seg, xy = ctx.seg_e, ctx.xy_e
        major, minor = ctx.major(seg, xy)
        from . import kernels  # numba: imported on first use, not with the package
        # segments without fragments get an empty range far outside the guard band
        e_lo, e_hi, base, slot_group, g_slot, g_seg, lo, hi, used, every, frag_group = kernels.column_groups(
            seg, major, minor, ctx.use_e, n, _OFF)
        used_slot = np.zeros(len(slot_group), bool)  # the slots either side of a segment's groups hold none
        used_slot[g_slot] = used
        inner = used & used_slot[g_slot - 1] & used_slot[g_slot + 1]
        inner_e = ctx.use_e & inner[frag_group]
        ends = np.floor(ctx.lines.vertices / ctx.s).astype(np.int64)
        size = np.where(ctx.x_major[g_seg], H, W)
        whole = every & (lo >= 1) & (hi <= size - 2)
        return cls(lo, hi, used, whole, g_seg, g_slot, slot_group, base, frag_group,
                   np.bincount(seg, minlength=n) > 0, e_lo, e_hi, inner, inner_e, ends,
                   np.searchsorted(seg, np.arange(n + 1)))

    def slots(self, seg: np.ndarray, major: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(in the segment's range, slot) of each (segment, major coordinate); slot 0 outside."""
        offset = major - self.e_lo[seg] + 1
        inside = (offset >= 0) & (offset < self.base[seg + 1] - self.base[seg])
        return inside, np.where(inside, self.base[seg] + offset, 0)

    def slot_of_fragment(self) -> np.ndarray:
        """The slot of each diamond-exit fragment's group."""
        return self.g_slot[self.frag_group]

    def marked(self, seg: np.ndarray, major: np.ndarray) -> np.ndarray:
        """(slots,) bool: the slots of the (segment, major coordinate) pairs that fall in their segment's range."""
        out = np.zeros(len(self.slot_group), bool)
        inside, slot = self.slots(seg, major)
        out[slot[inside]] = True
        return out


@dataclass
class _Correspondence:
    offset: np.ndarray    # (n,) the chosen major-axis offset per segment
    bad_a: np.ndarray     # per must-fragment: no corresponding fragment within one unit
    bad_g: np.ndarray     # per group: an inner diamond-exit group without a corresponding fragment


def _correspond(ctx: LineContext, seg, xy, m, n) -> _Correspondence:
    """Rule 1 for every segment at once, under each offset; keep per segment the offset with fewest failures
    (kernels.correspondence: a fragment read by the segment's group one offset over, the groups by the fragments
    that may be read as theirs)."""
    g = ctx.groups
    may_m = np.where(ctx.x_major[ctx.may_seg], ctx.may_pid % ctx.W, ctx.may_pid // ctx.W)
    # a wide line's column holds exactly w fragments (14.5.2.1); checked where a one-unit shift stays in view
    need = np.where(g.whole, ctx.width, 1)
    from . import kernels  # numba: imported on first use, not with the package
    offsets = np.asarray(OFFSETS, np.int64)
    best, bad_a, bad_g = kernels.correspondence(
        seg, np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]), m, n, ctx.may_seg, may_m, g.e_lo,
        g.e_hi, g.base, g.slot_group, g.lo, g.hi, g.g_slot, g.g_seg, g.inner, need, g.has_e, g.ends, offsets)
    return _Correspondence(offsets[best], bad_a, bad_g)


def rule1_correspondence(ctx: LineContext) -> list[Finding]:
    """Rule 1 in both directions (see the module docstring); fragments another segment fits are never blamed."""
    must = ~ctx.a_movable
    seg, pid = ctx.a_seg[must], ctx.a_pid[must]
    xy = np.stack([pid % ctx.W, pid // ctx.W], axis=1)
    m, n = ctx.major(seg, xy)
    corr = _correspond(ctx, seg, xy, m, n)
    g = ctx.groups
    e_missing = ctx.use_e & corr.bad_g[g.frag_group]
    blamed = np.zeros(ctx.n_seg, bool)
    blamed[seg[corr.bad_a]] = True
    blamed[ctx.seg_e[e_missing]] = True
    loop = np.zeros(ctx.n_seg, bool)
    loop[ctx.touched[blamed[ctx.touched]]] = True
    # every reported segment's rows at once (seg and seg_e are sorted by segment): the fragments far from their
    # correspondent, the expected fragments within one unit of those (shifted by the offset) and the missing ones
    sel = np.flatnonzero(corr.bad_a & loop[seg])
    miss = np.flatnonzero(e_missing & loop[ctx.seg_e])
    with_sel = np.zeros(ctx.n_seg, bool)
    with_sel[seg[sel]] = True
    shifted = g.marked(seg[sel], m[sel] - corr.offset[seg[sel]])
    e_slot = g.slot_of_fragment()
    near = with_sel[ctx.seg_e] & (shifted[e_slot - 1] | shifted[e_slot] | shifted[e_slot + 1])
    near_rows = np.flatnonzero(near)
    ctx.mark(pid[sel])
    ctx.mark(ctx.pid_e[near_rows[ctx.use_e[near_rows]]])
    ctx.mark(ctx.pid_e[miss])
    return _rule1_findings(ctx, np.flatnonzero(loop), corr.offset, (seg[sel], xy[sel]),
                           (ctx.seg_e[near_rows], ctx.xy_e[near_rows]), (ctx.seg_e[miss], ctx.xy_e[miss]))


class _SegmentRows:
    """Rows sorted by segment, as findings list them: per segment the number of rows and the (x, y) of its first
    MAX_FINDING_PIXELS as Python ints (only those are converted)."""

    def __init__(self, seg: np.ndarray, xy: np.ndarray, n: int):
        self.bounds = np.searchsorted(seg, np.arange(n + 1))
        self._bounds = self.bounds.tolist()
        xy = np.asarray(xy, np.int64).reshape(-1, 2)
        self.start = self._bounds
        if len(seg) and int(np.diff(self.bounds).max()) > MAX_FINDING_PIXELS:
            listed = np.arange(len(seg)) - self.bounds[seg] < MAX_FINDING_PIXELS
            xy = xy[listed]
            self.start = np.searchsorted(seg[listed], np.arange(n + 1)).tolist()
        self.xy = list(zip(xy[:, 0].tolist(), xy[:, 1].tolist()))  # each (x, y) made once

    def count(self, i: int) -> int:
        return self._bounds[i + 1] - self._bounds[i]

    def first(self, i: int) -> tuple[int, int]:
        return self.xy[self.start[i]]

    def pixels(self, i: int) -> tuple[tuple[int, int], ...]:
        return tuple(self.xy[self.start[i]:self.start[i + 1]])


def _rule1_findings(ctx: LineContext, segments: np.ndarray, offset: np.ndarray, far, near, missing) -> list[Finding]:
    """The findings of rule1_correspondence, per segment in order: its far fragments, then its missing ones."""
    far, near, missing = (_SegmentRows(*rows, ctx.n_seg) for rows in (far, near, missing))
    findings = []
    for i in segments.tolist():
        ctx.failed.add(i)
        d = int(offset[i])
        if far.count(i):
            shift = f" (offset {d:+d} along the major axis)" if d else ""
            findings.append(Finding(
                VIOLATION, "rule 1",
                f"rule 1: {ctx.name(i)}: {far.count(i)} fragment(s) more than one unit from the corresponding "
                f"diamond-exit fragment{shift}, e.g. {far.first(i)}", far.pixels(i), ctx.prim(i), near.pixels(i)))
        if missing.count(i):
            rows = missing.pixels(i)
            findings.append(Finding(
                VIOLATION, "rule 1",
                f"rule 1: {ctx.name(i)}: {missing.count(i)} diamond-exit fragment(s) inside the segment have no "
                f"corresponding fragment, e.g. {missing.first(i)} (rule 2's one-fragment allowance is "
                f"for the first and last fragments: 14.5.1 allows other algorithms for the initial and final "
                f"conditions)", rows, ctx.prim(i), rows))
    return findings


def _unmatched(ctx: LineContext) -> tuple[np.ndarray, np.ndarray]:
    """(per a-row, per diamond-exit row) bool: the backend's fragment is not one of its segment's counted
    diamond-exit fragments, and the counted diamond-exit fragment is not one of the segment's produced ones
    (computed once for every segment)."""
    if ctx.unmatched is None:
        from . import kernels  # numba: imported on first use, not with the package
        produced = np.ones(len(ctx.a_seg), bool)
        ctx.unmatched = (~kernels.pairs_among(ctx.a_seg, ctx.a_pid, ctx.seg_e, ctx.pid_e, ctx.use_e, ctx.N),
                         ctx.use_e & ~kernels.pairs_among(ctx.seg_e, ctx.pid_e, ctx.a_seg, ctx.a_pid, produced, ctx.N))
    return ctx.unmatched


def _extra_missing(ctx: LineContext, i: int):
    """The segment's produced fragments that diamond-exit does not have, and its counted diamond-exit fragments
    that it did not produce (pixel ids, in row order)."""
    extra, missing = _unmatched(ctx)
    a_sl = slice(ctx.a_bounds[i], ctx.a_bounds[i + 1])
    e_sl = slice(ctx.groups.e_bounds[i], ctx.groups.e_bounds[i + 1])
    return ctx.a_pid[a_sl][extra[a_sl]], ctx.pid_e[e_sl][missing[e_sl]]


def _per_segment(values: np.ndarray, bounds: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Sums of values over each segment's slice bounds[i]:bounds[i + 1], for the given segments."""
    total = np.concatenate(([0], np.cumsum(values, dtype=np.int64)))
    return total[bounds[segments + 1]] - total[bounds[segments]]


def rule2_count(ctx: LineContext) -> list[Finding]:
    """Rule 2: the count differs by at most one (wide lines: by one column group); movable fragments may be
    another segment's and optional ones this segment's."""
    findings = []
    t = ctx.touched
    total = _per_segment(ctx.a_hits, ctx.a_bounds, t)
    want = _per_segment(ctx.use_e, ctx.groups.e_bounds, t)
    low, high = total - _per_segment(ctx.a_movable, ctx.a_bounds, t), total + ctx.optional[t]
    off = (want < low - ctx.slack) | (want > high + ctx.slack)  # the segments the loop below reports
    for i in t[off].tolist():
        sl = slice(ctx.a_bounds[i], ctx.a_bounds[i + 1])
        total = int(ctx.a_hits[sl].sum())
        low, high = total - int(ctx.a_movable[sl].sum()), total + int(ctx.optional[i])
        _, e_use, _ = ctx.expected_of(i)
        want = int(e_use.sum())
        if low - ctx.slack <= want <= high + ctx.slack:
            continue
        ctx.failed.add(i)
        extra, missing = _extra_missing(ctx, i)
        got = low if want < low else high
        findings.append(Finding(
            VIOLATION, "rule 2",
            f"rule 2: {ctx.name(i)}: {got} fragments where diamond-exit has {want} (may differ by {ctx.slack})",
            pixel_xy(extra, ctx.W), ctx.prim(i), pixel_xy(missing, ctx.W)))
        ctx.mark(extra)
        ctx.mark(missing)
    return findings


def _groups(major: np.ndarray, minor: np.ndarray, weight: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per distinct major coordinate: (coordinate, min minor, max minor, summed weight)."""
    if len(major) == 0:
        z = np.zeros(0, np.int64)
        return z, z, z, z
    order = np.argsort(major, kind="stable")
    m, n = major[order], minor[order]
    w = np.ones(len(m), np.int64) if weight is None else weight[order]
    starts = np.flatnonzero(run_starts(m))
    return (m[starts], np.minimum.reduceat(n, starts), np.maximum.reduceat(n, starts),
            np.add.reduceat(w, starts))


def rule3_columns(ctx: LineContext) -> list[Finding]:
    """Rule 3: no two fragments in one column (row); wide lines: at most `width` per column. A fragment another
    segment fits counts with the hits this one keeps in every reading (additive blending counts them)."""
    findings = []
    # the hits kept per (segment, major) of every segment's fragments at once: the crowded columns
    xy_a = np.stack([ctx.a_pid % ctx.W, ctx.a_pid // ctx.W], axis=1)
    a_major = ctx.major(ctx.a_seg, xy_a)[0]
    from . import kernels  # numba: imported on first use, not with the package
    per_row = kernels.column_totals(ctx.a_seg, a_major, ctx.a_kept)
    crowded_row = per_row > ctx.width
    if not crowded_row.any():
        return findings
    # sorted: by segment, then column
    crowded_keys, first = np.unique(ctx.a_seg[crowded_row] * _KEY + a_major[crowded_row] + _OFF, return_index=True)
    crowded_counts = per_row[crowded_row][first]
    key_seg = crowded_keys // _KEY
    e_crowded = ctx.groups.marked(key_seg, crowded_keys - key_seg * _KEY - _OFF)[ctx.groups.slot_of_fragment()]
    key_bounds = np.searchsorted(key_seg, np.arange(ctx.n_seg + 1))
    loop = np.zeros(ctx.n_seg, bool)
    loop[ctx.touched[np.diff(key_bounds)[ctx.touched] > 0]] = True
    # every reported segment's rows at once (a_* and seg_e are sorted by segment)
    rows = np.flatnonzero(crowded_row & loop[ctx.a_seg])
    e_rows = np.flatnonzero(e_crowded & loop[ctx.seg_e])
    ctx.mark(ctx.a_pid[rows[~ctx.a_movable[rows] | (ctx.a_kept[rows] > 0)]])
    produced = _SegmentRows(ctx.a_seg[rows], xy_a[rows], ctx.n_seg)
    expected = _SegmentRows(ctx.seg_e[e_rows], ctx.xy_e[e_rows], ctx.n_seg)
    columns = (crowded_keys - key_seg * _KEY - _OFF).tolist()
    counts = crowded_counts.tolist()
    kb = key_bounds.tolist()
    for i in np.flatnonzero(loop).tolist():
        crowded = columns[kb[i]:kb[i + 1]]
        ctx.failed.add(i)
        axis = "column" if ctx.x_major[i] else "row"
        findings.append(Finding(
            VIOLATION, "rule 3",
            f"rule 3: {ctx.name(i)}: {axis} {', '.join(str(c) for c in crowded[:10])} "
            f"hold{'s' if len(crowded) == 1 else ''} {max(counts[kb[i]:kb[i + 1]])} fragments (at most {ctx.width})",
            produced.pixels(i), ctx.prim(i), expected.pixels(i)))
    return findings


def allowed_deviations(ctx: LineContext) -> list[tuple[Finding, np.ndarray]]:
    """Name the allowed deviations of the segments that keep rules 1-3: fragments moved by one unit (rule 1) and
    the count difference (rule 2). Returned with their pixel ids: kept only where no violation claims them."""
    extra, missing = _unmatched(ctx)
    deviating = np.zeros(ctx.n_seg, bool)  # the others have nothing to name
    deviating[ctx.a_seg[extra]] = True
    deviating[ctx.seg_e[missing]] = True
    segments = [i for i in ctx.touched[deviating[ctx.touched]].tolist() if i not in ctx.failed]
    if not segments:
        return []
    at = np.asarray(segments)
    listed = np.zeros(ctx.n_seg, bool)  # only the rows of the segments named here
    listed[at] = True
    extra, missing = extra & listed[ctx.a_seg], missing & listed[ctx.seg_e]
    # every segment's rows at once (a_* and seg_e are sorted by segment): an extra fragment is moved where its
    # column (row) holds an omitted one, an omitted one lost to an extra one in its column
    g = ctx.groups
    a_xy = np.stack([ctx.a_pid % ctx.W, ctx.a_pid // ctx.W], axis=1)
    a_major, _ = ctx.major(ctx.a_seg, a_xy)
    e_major, _ = ctx.major(ctx.seg_e, ctx.xy_e)
    inside, a_slot = g.slots(ctx.a_seg, a_major)
    moved = extra & inside
    moved[moved] = g.marked(ctx.seg_e[missing], e_major[missing])[a_slot[moved]]
    lost = missing.copy()
    lost[lost] = g.marked(ctx.a_seg[extra], a_major[extra])[g.slot_of_fragment()[lost]]
    rows = {name: _DeviationRows(seg[sel], xy[sel], pid[sel], ctx.n_seg)
            for name, seg, xy, pid, sel in (("moved", ctx.a_seg, a_xy, ctx.a_pid, moved),
                                            ("extra", ctx.a_seg, a_xy, ctx.a_pid, extra & ~moved),
                                            ("lost", ctx.seg_e, ctx.xy_e, ctx.pid_e, lost),
                                            ("omitted", ctx.seg_e, ctx.xy_e, ctx.pid_e, missing & ~lost))}
    total = _per_segment(ctx.a_hits, ctx.a_bounds, at).tolist()
    want = _per_segment(ctx.use_e, ctx.groups.e_bounds, at).tolist()
    out = []
    for k, i in enumerate(segments):
        n = {name: r.count(i) for name, r in rows.items()}
        if n["moved"]:
            out.append((Finding(
                ALLOWED, "rule 1",
                f"rule 1: {ctx.name(i)}: {n['moved']} fragment(s) moved by one unit from diamond-exit",
                rows["moved"].pixels(i), ctx.prim(i), rows["lost"].pixels(i)),
                np.concatenate([rows["moved"].ids(i), rows["lost"].ids(i)])))
        if n["extra"] or n["omitted"]:
            what = [f"{n[name]} {name}" for name in ("extra", "omitted") if n[name]]
            out.append((Finding(
                ALLOWED, "rule 2",
                f"rule 2: {ctx.name(i)}: {' and '.join(what)} fragment(s): {total[k]} fragments where diamond-exit "
                f"has {want[k]} (may differ by {ctx.slack})",
                rows["extra"].pixels(i), ctx.prim(i), rows["omitted"].pixels(i)),
                np.concatenate([rows["extra"].ids(i), rows["omitted"].ids(i)])))
    return out


class _DeviationRows(_SegmentRows):
    """_SegmentRows with every row's pixel id (what a deviation's finding claims)."""

    def __init__(self, seg: np.ndarray, xy: np.ndarray, pid: np.ndarray, n: int):
        super().__init__(seg, xy, n)
        self.pid = pid

    def ids(self, i: int) -> np.ndarray:
        return self.pid[self.bounds[i]:self.bounds[i + 1]]


def joints(ctx: LineContext) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) for every endpoint shared head to tail (end of i == start of j) by segments that run the same way
    (computed once per context, and kept with the segments: see pixels.memoized_arrays)."""
    if ctx.joints is None:
        ctx.joints = memoized_arrays(ctx.lines, ("joints",), lambda: _joints(ctx))
    return ctx.joints


def _joints(ctx: LineContext) -> tuple[np.ndarray, np.ndarray]:
    n = ctx.n_seg
    v0, v1 = ctx.lines.vertices[:, 0], ctx.lines.vertices[:, 1]
    _, inv = unique_rows(np.concatenate([v1, v0]))
    end_id, start_id = inv[:n], inv[n:]
    by_start = np.argsort(start_id, kind="stable")
    lo = np.searchsorted(start_id[by_start], end_id, side="left")
    hi = np.searchsorted(start_id[by_start], end_id, side="right")
    counts = hi - lo
    ii = np.repeat(np.arange(n), counts)
    jj = by_start[np.repeat(lo, counts) + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)]
    sign = np.sign(ctx.delta)
    xm = ctx.x_major
    same_x = xm[ii] & xm[jj] & (sign[ii, 0] == sign[jj, 0]) & (sign[ii, 0] != 0)
    same_y = ~xm[ii] & ~xm[jj] & (sign[ii, 1] == sign[jj, 1]) & (sign[ii, 1] != 0)
    sel = (ii != jj) & (same_x | same_y)
    return ii[sel], jj[sel]


def _joint_pairs(ctx: LineContext) -> tuple[np.ndarray, np.ndarray]:
    """The joints (see joints) where either segment has differing pixels."""
    ii, jj = joints(ctx)
    is_touched = np.zeros(ctx.n_seg, bool)
    is_touched[ctx.touched] = True
    sel = is_touched[ii] | is_touched[jj]
    return ii[sel], jj[sel]


def rule4_joints(ctx: LineContext) -> list[Finding]:
    """Rule 4 at every joint of two segments running the same way: no duplicate (visible with additive blending
    only) and no omission interrupting continuity (the columns around the joint filled and 8-connected)."""
    if ctx.n_seg < 2 or len(ctx.touched) == 0:
        return []
    W = ctx.W
    ii, jj = _joint_pairs(ctx)
    findings = []
    for i, j in zip(ii.tolist(), jj.tolist()):
        mj = 0 if ctx.x_major[i] else 1
        mn = 1 - mj
        axis = "column" if mj == 0 else "row"
        prims = ctx.prim(i) + ctx.prim(j)
        joint = ctx.lines.vertices[i, 1] / ctx.s
        where = (f"segments {ctx.number(i)} and {ctx.number(j)} at their shared endpoint "
                 f"({joint[0]:.2f}, {joint[1]:.2f})")
        m_joint = int(np.floor(joint[mj]))
        pid_i, xy_i, _ = ctx.frags_of(i)
        pid_j, xy_j, _ = ctx.frags_of(j)
        if ctx.additive:
            both = np.intersect1d(pid_i, pid_j)
            if len(both):
                listed = ', '.join(str((int(p % W), int(p // W))) for p in both[:5])
                findings.append(Finding(
                    VIOLATION, "rule 4", f"rule 4: {where}: duplicate fragment(s) {listed} produced by both segments",
                    pixel_xy(both, W), prims, ()))
                ctx.mark(both)
        xy = np.concatenate([xy_i, xy_j])
        xy = xy[np.abs(xy[:, mj] - m_joint) <= JOINT_REACH]
        if len(xy) == 0:
            continue
        cols, lo_n, hi_n, _ = _groups(xy[:, mj], xy[:, mn])
        span = np.arange(cols[0], cols[-1] + 1)
        missing = span[~np.isin(span, cols)]
        # consecutive filled columns must touch (8-connected): their minor spans within one unit
        adjacent = cols[1:] == cols[:-1] + 1
        broken = adjacent & ((lo_n[1:] > hi_n[:-1] + 1) | (lo_n[:-1] > hi_n[1:] + 1))
        if not len(missing) and not broken.any():
            continue
        exy_i, use_i, epid_i = ctx.expected_of(i)
        exy_j, use_j, epid_j = ctx.expected_of(j)
        use = np.concatenate([use_i, use_j])
        epid = np.concatenate([epid_i, epid_j])[use]
        ex_use = np.concatenate([exy_i, exy_j])[use]
        gap_cols = np.concatenate([missing, cols[1:][broken], cols[:-1][broken]])
        ref_sel = np.isin(ex_use[:, mj], gap_cols)
        what = []
        if len(missing):
            what.append(f"{axis} {', '.join(str(int(c)) for c in missing)} has no fragment")
        if broken.any():
            what.append(f"{axis}s {', '.join(f'{int(c)}-{int(c) + 1}' for c in cols[:-1][broken])} do not touch")
        findings.append(Finding(
            VIOLATION, "rule 4",
            f"rule 4: {where}: continuity interrupted ({'; '.join(what)})",
            frag_xy(xy[np.isin(xy[:, mj], np.concatenate([gap_cols - 1, gap_cols, gap_cols + 1]))]),
            prims, frag_xy(ex_use[ref_sel])))
        ctx.mark(epid[ref_sel])
        both_xy = np.concatenate([xy_i, xy_j])
        ctx.mark(np.concatenate([pid_i, pid_j])[np.isin(both_xy[:, mj], np.concatenate([gap_cols, gap_cols + 1]))])
    if len(ii) and not ctx.additive:
        ctx.notes.append("rule 4 duplicates need additive blending to be visible; omissions were checked")
    return findings


def check(ctx: LineContext) -> list[Finding]:
    """All four rules; then the allowed deviations of the segments that keep rules 1-3, where no violation claims
    their pixels."""
    findings = rule1_correspondence(ctx) + rule2_count(ctx) + rule3_columns(ctx)
    allowed = allowed_deviations(ctx)
    findings += rule4_joints(ctx)
    findings += [f for f, pids in allowed if not ctx.violation[pids].any()]
    return findings
