"""Line rule checks: the allowed deviations from the diamond-exit rule (GL 4.6 section 14.5.1), one by one.

Per segment, the expected fragments are the diamond-exit fragments of the reference geometry (snapped at the
reference's subpixel bits); the backend's fragments are the covered pixels of its image, each given to a segment:
first to the segments whose diamond-exit fragments contain it, else to the nearest segment whose window-space
centre line passes within CAPTURE_PX of the pixel centre. With additive blending a pixel value of k units is k
fragments (duplicates are visible); without blending a pixel is one fragment.

Rules (the "corresponding fragment" of rule 1 is the diamond-exit fragment in the same column for x-major lines,
row for y-major lines; a fragment in a column without one corresponds to the neighbouring columns' fragments):
  rule 1  each fragment within one unit in x and y of its corresponding diamond-exit fragment;
  rule 2  the fragment count differs from diamond-exit's by at most one;
  rule 3  x-major: no two fragments in a column (y-major: in a row);
  rule 4  at an endpoint shared by two segments both x-major in the same x direction or both y-major in the same
          y direction: no fragment produced by both (checked with additive blending only), and no omitted fragment
          interrupting continuity (the columns around the joint stay filled and 8-connected).

Wide lines (14.5.2.1: a column or row of w fragments per step) are checked per column (row) group: rule 1 against
the span of the diamond-exit group, rule 2 as "the count differs by at most one group (w fragments)", rule 3 as
"at most w fragments per column".

Where segments cross or overlap the image does not say which segment produced a pixel; a fragment is held against
rules 1-3 only if no other segment it fits could have produced it (so a violation is never a reading artefact).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..reference.framebuffer import to_unorm8
from ..reference.geometry import AttributeLayout, Primitives
from ..reference.lines import wide_line_fragments
from ..scene import Scene
from .pixels import PixelFacts, hit_counts
from .proximity import segment_neighbourhood
from .verdict import Finding

CAPTURE_PX = 3.0      # a fragment further than this from every segment is not a line fragment: "coverage"
NEAR_PX = 1.5         # an additional hit on a pixel goes to another segment only if it passes this close
JOINT_REACH = 2       # columns (rows) each side of a joint checked for continuity (rule 4)
MAX_FINDING_PIXELS = 1000

ALLOWED = "diamond-exit: allowed"
VIOLATION = "diamond-exit: violation"


@dataclass
class LineResult:
    allowed: np.ndarray      # flat pixel ids
    violation: np.ndarray
    coverage: np.ndarray
    handled: np.ndarray      # (N,) bool: the line-differing pixels (coverage or hit count differs)
    findings: list[Finding] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    allowance: np.ndarray | None = None  # (N,) extra LSB the shading gate grants line pixels (line_t_px)


def _xy(pids: np.ndarray, width: int) -> tuple[tuple[int, int], ...]:
    pids = np.unique(pids)[:MAX_FINDING_PIXELS]
    return tuple((int(p % width), int(p // width)) for p in pids)


def _frag_xy(frags: np.ndarray) -> tuple[tuple[int, int], ...]:
    return tuple((int(x), int(y)) for x, y in frags[:MAX_FINDING_PIXELS])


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


def _describe(lines: Primitives, i: int, s: float, x_major: bool) -> str:
    a = lines.vertices[i, 0] / s
    b = lines.vertices[i, 1] / s
    return (f"segment {i} (draw {int(lines.draw_index[i])}, primitive {int(lines.primitive_index[i])}: "
            f"({a[0]:.2f}, {a[1]:.2f}) -> ({b[0]:.2f}, {b[1]:.2f}), {'x' if x_major else 'y'}-major)")


def _groups(major: np.ndarray, minor: np.ndarray, weight: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per distinct major coordinate: (coordinate, min minor, max minor, summed weight)."""
    if len(major) == 0:
        z = np.zeros(0, np.int64)
        return z, z, z, z
    order = np.argsort(major, kind="stable")
    m, n = major[order], minor[order]
    w = np.ones(len(m), np.int64) if weight is None else weight[order]
    starts = np.flatnonzero(np.r_[True, m[1:] != m[:-1]])
    return (m[starts], np.minimum.reduceat(n, starts), np.maximum.reduceat(n, starts),
            np.add.reduceat(w, starts))


_KEY = np.int64(1 << 24)  # (segment, column) keys: columns are within the guard band, |c| < 2^23


class _Rule1:
    """Rule 1 for any (segment, fragment) pairs at once: the fragment lies within one unit of the diamond-exit
    fragments of the same column (row, for y-major segments); in a column without any, within one unit of those
    of a neighbouring column, or of a pixel holding an endpoint (what drawing the closed segment adds; a segment
    inside one diamond has no diamond-exit fragment at all)."""

    def __init__(self, seg_e, xy_e, x_major, vertices, s):
        self.x_major = x_major
        major = np.where(x_major[seg_e], xy_e[:, 0], xy_e[:, 1])
        minor = np.where(x_major[seg_e], xy_e[:, 1], xy_e[:, 0])
        keys, lo, hi, _ = _groups(seg_e * _KEY + major, minor)
        self.keys, self.lo, self.hi = keys, lo, hi
        self.ends = np.floor(vertices / s).astype(np.int64)  # (n, 2, 2) pixels holding the endpoints

    def _look(self, seg, m, n, offset):
        if len(self.keys) == 0:
            z = np.zeros(len(seg), bool)
            return z, z
        key = seg * _KEY + m + offset
        pos = np.clip(np.searchsorted(self.keys, key), 0, len(self.keys) - 1)
        has = self.keys[pos] == key
        return has, has & (n >= self.lo[pos] - 1) & (n <= self.hi[pos] + 1)

    def ok(self, seg: np.ndarray, xy: np.ndarray) -> np.ndarray:
        xm = self.x_major[seg]
        m = np.where(xm, xy[:, 0], xy[:, 1])
        n = np.where(xm, xy[:, 1], xy[:, 0])
        has0, ok0 = self._look(seg, m, n, 0)
        _, okl = self._look(seg, m, n, -1)
        _, okr = self._look(seg, m, n, 1)
        ends = self.ends[seg]
        ok_end = np.all(np.abs(xy[:, None, :] - ends) <= 1, axis=2).any(axis=1)
        return np.where(has0, ok0, okl | okr | ok_end)


def _gradient(lines: Primitives, layout: AttributeLayout, seg: np.ndarray, s: float, flat: bool) -> np.ndarray:
    """Largest per-channel change of a segment's colour per pixel along it, in LSB."""
    if flat or layout.stage != "colour":
        return np.zeros(len(seg))
    c = lines.attributes[seg][:, :, layout.FRONT]
    length = np.hypot(*((lines.vertices[seg, 1] - lines.vertices[seg, 0]) / s).T)
    return np.abs(c[:, 1] - c[:, 0]).max(axis=1) * 255.0 / np.maximum(length, 1.0)


def classify_lines(scene: Scene, facts: PixelFacts, lines: Primitives, layout: AttributeLayout, bits: int,
                   region: np.ndarray, shading_lsb: int, line_t_px: float) -> LineResult:
    """Categorize the line-differing pixels of `region` ((N,) bool) and check the four rules.

    Where segments cross or overlap (corners, reversals, crossings) the image cannot tell which segment produced a
    pixel (without blending it may even hold fragments of several): a fragment is held against a rule only if no
    other segment it fits could have produced it. Additive blending still shows duplicates at joints (rule 4)."""
    W, H = facts.width, facts.height
    N = W * H
    n_seg = len(lines.order)
    empty = np.zeros(0, np.int64)
    handled = np.zeros(N, bool)
    if n_seg == 0:
        return LineResult(empty, empty, empty, handled)
    width = max(int(np.floor(scene.line_width + 0.5)), 1)
    s = float(1 << bits)
    v0, v1 = lines.vertices[:, 0], lines.vertices[:, 1]
    delta = v1 - v0
    x_major = np.abs(delta[:, 0]) >= np.abs(delta[:, 1])
    notes: list[str] = []
    additive = facts.additive

    # expected fragments (diamond-exit), all of them for rule 1 look-ups; counted ones inside viewport and region
    seg_e, xy_e = wide_line_fragments(v0, v1, width, bits)
    in_view = (xy_e[:, 0] >= 0) & (xy_e[:, 0] < W) & (xy_e[:, 1] >= 0) & (xy_e[:, 1] < H)
    pid_e = np.where(in_view, xy_e[:, 1] * W + xy_e[:, 0], 0)
    use_e = in_view & region[pid_e]
    rule1 = _Rule1(seg_e, xy_e, x_major, lines.vertices, s)

    relevant = region & (facts.covered_e | facts.covered_a)
    capture = CAPTURE_PX + (width - 1) / 2
    cs, cx, cy, cd = segment_neighbourhood(v0 / s, v1 / s, capture, W, H)
    cp = cy * W + cx
    keep = relevant[cp]
    cs, cp, cd = cs[keep], cp[keep], cd[keep]
    exp_keys = np.unique(pid_e[use_e] * n_seg + seg_e[use_e])
    key = cp * n_seg + cs
    pos = np.clip(np.searchsorted(exp_keys, key), 0, max(len(exp_keys) - 1, 0))
    expecting = (exp_keys[pos] == key) if len(exp_keys) else np.zeros(len(key), bool)
    # per pixel: the segments that expect it first, then by distance
    order = np.lexsort((cd, ~expecting, cp))
    cs, cp, cd, expecting = cs[order], cp[order], cd[order], expecting[order]
    first = np.r_[True, cp[1:] != cp[:-1]] if len(cp) else np.zeros(0, bool)
    group_start = np.maximum.accumulate(np.where(first, np.arange(len(cp)), 0)) if len(cp) else empty
    rank = np.arange(len(cp)) - group_start
    fits = rule1.ok(cs, np.stack([cp % W, cp // W], axis=1)) if len(cp) else np.zeros(0, bool)
    colour_stage = layout.stage == "colour"
    colours = _segment_colours(scene, lines, layout, cs, cp, W, s) if colour_stage and len(cp) else None

    # fragments per pixel: with additive blending, value / unit; otherwise one per covered pixel
    count_e = facts.covered_e.astype(np.int64)
    count_a = facts.covered_a.astype(np.int64)
    if additive and len(cp):
        if colour_stage:
            p0, unit = cp[first], colours[first]
            for count, values, cov in ((count_e, facts.expected, facts.covered_e),
                                       (count_a, facts.actual, facts.covered_a)):
                c = hit_counts(values[p0], facts.clear, unit)
                count[p0] = np.where(cov[p0], np.maximum(c, 1), 0)
        else:
            notes.append("line hit counts not read: per-fragment lighting leaves no per-hit unit colour")
    line_diff = relevant & facts.differs & (count_e != count_a)
    # covered in both, colour beyond the gate, where segments of different colours fit: which segment's fragment
    # ended on top is a question of fragments (which segment produced the pixel), not of shading
    if colours is not None and not additive:
        act_fit = fits & facts.covered_a[cp]
        fp, fc = cp[act_fit], colours[act_fit]  # still grouped by pixel
        if len(fp):
            starts = np.flatnonzero(np.r_[True, fp[1:] != fp[:-1]])
            spread = np.zeros(N, np.int64)
            spread[fp[starts]] = (np.maximum.reduceat(fc, starts) - np.minimum.reduceat(fc, starts)).max(axis=1)
            line_diff |= (relevant & facts.covered_e & facts.covered_a & (facts.diff > shading_lsb)
                          & (spread > shading_lsb))
    handled[line_diff] = True

    # assign the backend's fragments (pixel, segment, hits)
    act = facts.covered_a[cp]
    if additive:
        c = count_a[cp]
        kept = act & (rank < c) & (expecting | (cd <= NEAR_PX + (width - 1) / 2) | (rank == 0))
    else:
        kept = act & (expecting | (rank == 0))
    a_seg, a_pid, a_fit = cs[kept], cp[kept], fits[kept]
    a_hits = np.ones(len(a_seg), np.int64)
    if additive and len(a_pid):
        given = np.bincount(a_pid, minlength=N)
        rest = np.maximum(count_a[a_pid] - given[a_pid], 0)
        a_hits += np.where(rank[kept] == 0, rest, 0)
    # where segments cross or overlap, the image does not say which segment a fragment (or a hit) came from: a
    # fragment given to one segment that fits another is movable, and a pixel that fits a segment but went to
    # another is optional for it; rules 1-3 hold if some reading of the image satisfies them
    fit_count = np.bincount(cp[act & fits], minlength=N) if len(cp) else np.zeros(N, np.int64)
    a_movable = (fit_count[a_pid] - a_fit) >= 1
    optional = np.bincount(cs[act & fits & ~kept], minlength=n_seg)

    e_only_pairs = use_e & line_diff[pid_e] & ~facts.covered_a[pid_e]
    owned = np.zeros(N, bool)
    owned[a_pid[line_diff[a_pid]]] = True
    owned[pid_e[e_only_pairs]] = True
    coverage = np.flatnonzero(line_diff & ~owned)

    # shading allowance: t stepped along the major axis instead of projected (see compare.tolerance)
    allowance = np.zeros(N)
    if line_t_px > 0 and len(cp):
        allowance[cp[first]] = line_t_px * _gradient(lines, layout, cs[first], s, scene.shade_model == "flat")

    # per segment: sort pairs by segment for slicing
    ao = np.argsort(a_seg, kind="stable")
    a_seg, a_pid, a_hits, a_fit, a_movable = a_seg[ao], a_pid[ao], a_hits[ao], a_fit[ao], a_movable[ao]
    a_bounds = np.searchsorted(a_seg, np.arange(n_seg + 1))
    e_bounds = np.searchsorted(seg_e, np.arange(n_seg + 1))  # diamond-exit output is ordered by segment
    touched = np.unique(np.concatenate([a_seg[line_diff[a_pid]], seg_e[e_only_pairs]]))

    findings: list[Finding] = []
    violation = np.zeros(N, bool)
    # (Finding, pixel ids) of allowed deviations, kept only where no violation claims the pixels
    allowed_findings: list[tuple[Finding, np.ndarray]] = []

    def frags_of(i):
        sl = slice(a_bounds[i], a_bounds[i + 1])
        pid = a_pid[sl]
        xy = np.stack([pid % W, pid // W], axis=1)
        return pid, xy, a_hits[sl]

    def expected_of(i):
        sl = slice(e_bounds[i], e_bounds[i + 1])
        return xy_e[sl], use_e[sl], pid_e[sl]

    def mark(pids):
        pids = np.asarray(pids, np.int64)
        violation[pids[line_diff[pids]]] = True

    prim = lambda i: ((int(lines.draw_index[i]), int(lines.primitive_index[i])),)  # noqa: E731
    slack = 1 if width == 1 else width  # rule 2: one fragment, or one column group of a wide line

    for i in touched:
        i = int(i)
        mj = 0 if x_major[i] else 1
        mn = 1 - mj
        pid, xy, hits = frags_of(i)
        sl = slice(a_bounds[i], a_bounds[i + 1])
        fit, movable = a_fit[sl], a_movable[sl]
        exy, e_use, e_pid = expected_of(i)
        name = _describe(lines, i, s, bool(x_major[i]))
        axis = "column" if mj == 0 else "row"
        m, n = xy[:, mj], xy[:, mn]
        # rule 1: deviation of at most one unit from the corresponding fragment (unless another segment fits it)
        bad = ~fit & ~movable
        if bad.any():
            ref = exy[np.isin(exy[:, mj], m[bad])]
            findings.append(Finding(
                VIOLATION, "rule 1",
                f"rule 1: {name}: {int(bad.sum())} fragment(s) more than one unit from the corresponding "
                f"diamond-exit fragment, e.g. {tuple(int(v) for v in xy[bad][0])}",
                _frag_xy(xy[bad]), prim(i), _frag_xy(ref)))
            mark(pid[bad])
            mark(e_pid[e_use & np.isin(exy[:, mj], m[bad])])
        # rule 2: the count differs by at most one (wide lines: by one column group)
        total = int(hits.sum())
        low, high = total - int(movable.sum()), total + int(optional[i])
        want = int(e_use.sum())
        counted = e_pid[e_use]
        extra = pid[~np.isin(pid, counted)]
        missing = counted[~np.isin(counted, pid)]
        rule2_ok = low - slack <= want <= high + slack
        if not rule2_ok:
            got = low if want < low else high
            findings.append(Finding(
                VIOLATION, "rule 2",
                f"rule 2: {name}: {got} fragments where diamond-exit has {want} (may differ by {slack})",
                _xy(extra, W), prim(i), _xy(missing, W)))
            mark(extra)
            mark(missing)
        # rule 3: no two fragments in one column (row); wide lines: at most `width` per column
        cols, _, _, per_col = _groups(m, n, np.where(movable, 0, hits))
        crowded = cols[per_col > width]
        if len(crowded):
            sel = np.isin(m, crowded)
            findings.append(Finding(
                VIOLATION, "rule 3",
                f"rule 3: {name}: {axis} {', '.join(str(int(c)) for c in crowded[:10])} "
                f"hold{'s' if len(crowded) == 1 else ''} {int(per_col[per_col > width].max())} fragments "
                f"(at most {width})",
                _frag_xy(xy[sel]), prim(i), _frag_xy(exy[np.isin(exy[:, mj], crowded)])))
            mark(pid[sel & ~movable])
        if not bad.any() and rule2_ok and not len(crowded):
            # name the allowed deviations: moved fragments (rule 1) and the count difference (rule 2)
            x_extra = np.stack([extra % W, extra // W], axis=1) if len(extra) else np.zeros((0, 2), np.int64)
            x_miss = np.stack([missing % W, missing // W], axis=1) if len(missing) else np.zeros((0, 2), np.int64)
            moved = np.isin(x_extra[:, mj], x_miss[:, mj])
            lost = np.isin(x_miss[:, mj], x_extra[:, mj])
            if moved.any():
                allowed_findings.append((Finding(
                    ALLOWED, "rule 1",
                    f"rule 1: {name}: {int(moved.sum())} fragment(s) moved by one unit from diamond-exit",
                    _frag_xy(x_extra[moved]), prim(i), _frag_xy(x_miss[lost])), np.r_[extra[moved], missing[lost]]))
            if (~moved).any() or (~lost).any():
                what = []
                if (~moved).any():
                    what.append(f"{int((~moved).sum())} extra")
                if (~lost).any():
                    what.append(f"{int((~lost).sum())} omitted")
                allowed_findings.append((Finding(
                    ALLOWED, "rule 2",
                    f"rule 2: {name}: {' and '.join(what)} fragment(s): {total} fragments where diamond-exit has "
                    f"{want} (may differ by {slack})",
                    _frag_xy(x_extra[~moved]), prim(i), _frag_xy(x_miss[~lost])),
                    np.r_[extra[~moved], missing[~lost]]))

    joint_findings, joints_checked = _joints(lines, x_major, delta, touched, s, W, additive, frags_of,
                                             expected_of, mark)
    findings.extend(joint_findings)
    if joints_checked and not additive:
        notes.append("rule 4 duplicates need additive blending to be visible; omissions were checked")
    for f, pids in allowed_findings:
        if not violation[pids].any():
            findings.append(f)

    if len(coverage):
        findings.append(Finding("coverage", "coverage",
                                f"coverage: {len(coverage)} pixel(s) differ farther than {CAPTURE_PX:g} px from every "
                                f"line segment, e.g. {_xy(coverage[:1], W)[0]}", _xy(coverage, W)))
    pix_owned = np.flatnonzero(line_diff & owned)
    viol = pix_owned[violation[pix_owned]]
    allow = pix_owned[~violation[pix_owned]]
    return LineResult(allow, viol, coverage, handled, findings, notes, allowance)


def _joints(lines, x_major, delta, touched, s, W, additive, frags_of, expected_of, mark
            ) -> tuple[list[Finding], int]:
    """Rule 4 at every endpoint shared head to tail (end of i == start of j) by segments that run the same way,
    where either segment has differing pixels. Returns the findings and how many joints were checked."""
    n = len(lines.order)
    if n < 2 or len(touched) == 0:
        return [], 0
    v0, v1 = lines.vertices[:, 0], lines.vertices[:, 1]
    pts, inv = np.unique(np.concatenate([v1, v0]), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    end_id, start_id = inv[:n], inv[n:]
    by_start = np.argsort(start_id, kind="stable")
    lo = np.searchsorted(start_id[by_start], end_id, side="left")
    hi = np.searchsorted(start_id[by_start], end_id, side="right")
    counts = hi - lo
    ii = np.repeat(np.arange(n), counts)
    jj = by_start[np.repeat(lo, counts) + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)]
    sign = np.sign(delta)
    same_x = x_major[ii] & x_major[jj] & (sign[ii, 0] == sign[jj, 0]) & (sign[ii, 0] != 0)
    same_y = ~x_major[ii] & ~x_major[jj] & (sign[ii, 1] == sign[jj, 1]) & (sign[ii, 1] != 0)
    is_touched = np.zeros(n, bool)
    is_touched[touched] = True
    sel = (ii != jj) & (same_x | same_y) & (is_touched[ii] | is_touched[jj])
    findings = []
    for i, j in zip(ii[sel].tolist(), jj[sel].tolist()):
        mj = 0 if x_major[i] else 1
        mn = 1 - mj
        axis = "column" if mj == 0 else "row"
        prims = ((int(lines.draw_index[i]), int(lines.primitive_index[i])),
                 (int(lines.draw_index[j]), int(lines.primitive_index[j])))
        joint = v1[i] / s
        where = f"segments {i} and {j} at their shared endpoint ({joint[0]:.2f}, {joint[1]:.2f})"
        m_joint = int(np.floor(joint[mj]))
        pid_i, xy_i, _ = frags_of(i)
        pid_j, xy_j, _ = frags_of(j)
        if additive:
            both = np.intersect1d(pid_i, pid_j)
            if len(both):
                findings.append(Finding(
                    VIOLATION, "rule 4",
                    f"rule 4: {where}: duplicate fragment(s) {', '.join(str((int(p % W), int(p // W))) for p in both[:5])}"
                    f" produced by both segments",
                    _xy(both, W), prims, ()))
                mark(both)
        xy = np.concatenate([xy_i, xy_j])
        near = np.abs(xy[:, mj] - m_joint) <= JOINT_REACH
        xy = xy[near]
        if len(xy) == 0:
            continue
        cols, lo_n, hi_n, _ = _groups(xy[:, mj], xy[:, mn])
        span = np.arange(cols[0], cols[-1] + 1)
        missing = span[~np.isin(span, cols)]
        # consecutive filled columns must touch (8-connected): their minor spans within one unit
        adjacent = cols[1:] == cols[:-1] + 1
        broken = adjacent & ((lo_n[1:] > hi_n[:-1] + 1) | (lo_n[:-1] > hi_n[1:] + 1))
        if len(missing) or broken.any():
            exy_i, use_i, epid_i = expected_of(i)
            exy_j, use_j, epid_j = expected_of(j)
            exy = np.concatenate([exy_i, exy_j])
            epid = np.concatenate([epid_i, epid_j])[np.concatenate([use_i, use_j])]
            ex_use = exy[np.concatenate([use_i, use_j])]
            gap_cols = np.concatenate([missing, cols[1:][broken], cols[:-1][broken]])
            ref_sel = np.isin(ex_use[:, mj], gap_cols)
            what = []
            if len(missing):
                what.append(f"{axis} {', '.join(str(int(c)) for c in missing)} has no fragment")
            if broken.any():
                what.append(f"{axis}s {', '.join(f'{int(c)}-{int(c) + 1}' for c in cols[:-1][broken])} "
                            f"do not touch")
            findings.append(Finding(
                VIOLATION, "rule 4",
                f"rule 4: {where}: continuity interrupted ({'; '.join(what)})",
                _frag_xy(xy[np.isin(xy[:, mj], np.concatenate([gap_cols - 1, gap_cols, gap_cols + 1]))]),
                prims, _frag_xy(ex_use[ref_sel])))
            mark(epid[ref_sel])
            mark(np.concatenate([pid_i, pid_j])[np.isin(
                np.concatenate([xy_i, xy_j])[:, mj], np.concatenate([gap_cols, gap_cols + 1]))])
    return findings, int(sel.sum())
