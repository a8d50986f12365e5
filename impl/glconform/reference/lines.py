"""Line segments by the exact diamond-exit rule (GL 4.6 section 14.5.1), in integer arithmetic.

Coordinates are snapped window coordinates in units of 1/S pixel, S = 2^subpixel_bits (S even, so pixel centres
c*S + S/2 are integers). Boundary cases are settled by perturbing both endpoints by -(eps, eps^2), eps -> 0+, which
is evaluated symbolically: every comparison below is exact.

Why per-column (x-major) evaluation is exact: for |slope| <= 1, the L1 distance from a diamond's centre to the
points of the line is smallest at the centre's column, so the line meets the open diamond of centre (Cx, Cy) iff
|y(Cx) - Cy| < S/2, i.e. exactly one diamond per column whose centre lies within the segment's x range. Beyond the
range, the only diamonds the segment can meet are those containing an endpoint. The fragments are therefore: one per
column centre in [min x, max x) (the range is half-open because of the perturbation), plus the diamond containing
p_a, minus the diamond containing p_b (lines are half-open).

Segments clipped at the guard band are rasterized from their whole snapped segment (endpoints beyond int64, held as
Python ints in object arrays), with the columns restricted to the viewport (`window`), so that what lies in the
viewport is exactly the original segment's (GL 4.6 section 13.7: a clipped endpoint lies on the original segment).
"""

from __future__ import annotations

import numpy as np

from ..scene.arrays import read_only_view

# column fragments evaluated per batch of segments: keeps the per-fragment temporaries in cache
BATCH = 1 << 18


def line_width_px(line_width: float) -> int:
    """A line width in fragments: rounded to the nearest integer, 0 acting as 1 (GL 4.6 section 14.5.2.1)."""
    return max(int(np.floor(line_width + 0.5)), 1)


def _floor_div_exact(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """floor(num/den) and whether the division is exact, for den > 0."""
    q = np.floor_divide(num, den)
    return q, (num - q * den) == 0


def _endpoint_diamond(p: np.ndarray, s: int) -> tuple[np.ndarray, np.ndarray]:
    """The fragment whose open diamond contains p - (eps, eps^2), and whether such a diamond exists.

    Diamonds are inscribed in their pixel squares, so only the square containing the perturbed point can hold it:
    that square is ceil(p/S) - 1 in each axis. With u, v the offsets from its centre, |u - eps| + |v - eps^2| < S/2
    holds iff |u| + |v| < S/2, or |u| + |v| = S/2 and u > 0 (the eps term decides; it is never zero)."""
    h = s // 2
    pix = -np.floor_divide(-p, s) - 1
    u = p[..., 0] - (pix[..., 0] * s + h)
    v = p[..., 1] - (pix[..., 1] * s + h)
    l1 = np.abs(u) + np.abs(v)
    return pix, (l1 < h) | ((l1 == h) & (u > 0))


def _coordinates(p) -> np.ndarray:
    """(n, 2) snapped coordinates: int64, or Python ints (object dtype) as given for segments beyond int64."""
    p = np.asarray(p)
    return (p if p.dtype == object else p.astype(np.int64)).reshape(-1, 2)


def diamond_exit_fragments(a: np.ndarray, b: np.ndarray, subpixel_bits: int,
                           window: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Fragments of segments a[i] -> b[i] ((n, 2) int64 snapped coordinates, or object arrays of Python ints).

    Returns (segment index, (k, 2) fragment x, y), each segment's fragments ordered from a to b. Fragments outside
    the viewport are included; the caller discards them. window=(width, height) evaluates only the columns from -1
    to the viewport's far edge (the rest cannot reach the viewport; a diamond holding an endpoint beyond them lies
    outside it too), so a segment of any length costs its columns in the viewport."""
    s = 1 << subpixel_bits
    h = s // 2
    a = _coordinates(a)
    b = _coordinates(b)
    n = len(a)
    d = b - a
    x_major = (np.abs(d[:, 0]) >= np.abs(d[:, 1])).astype(bool)
    # Work in (major, minor) axes; for y-major segments the perturbation is -(eps^2, eps) in these axes.
    major = np.where(x_major, 0, 1)
    minor = 1 - major
    rows = np.arange(n)
    am, an = a[rows, major], a[rows, minor]
    dm, dn = d[rows, major], d[rows, minor]
    lo, hi = np.minimum(am, am + dm), np.maximum(am, am + dm)
    # column centres c*S + h in [lo, hi): c from ceil((lo-h)/S) to ceil((hi-h)/S) - 1
    c_lo = -np.floor_divide(-(lo - h), s)
    c_hi = -np.floor_divide(-(hi - h), s) - 1
    if window is not None:
        c_lo = np.maximum(c_lo, -1)
        c_hi = np.minimum(c_hi, np.where(x_major, window[0], window[1]))
    count = np.maximum(c_hi - c_lo + 1, 0).astype(np.int64)
    if n > 1 and count.sum() > BATCH:
        return _in_batches(a, b, count, subpixel_bits, window)
    seg = np.repeat(rows, count)
    step = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    # Per segment, everything but the step along it: column = col0 + cdir * step, and the minor coordinate at the
    # column centre y = an + dn (centre - am) / dm written as num / den with den > 0 and num linear in the step:
    # num = n0 + nstep * step (the same integers as evaluating it at each centre, gathered once per fragment).
    forward = dm > 0
    col0 = np.where(forward, c_lo, c_hi)
    cdir = np.where(forward, 1, -1)
    sign = np.where(dm < 0, -1, 1)
    n0 = (an * dm + dn * (col0 * s + h - am)) * sign
    nstep = dn * cdir * s * sign
    den = dm * sign * s
    col = col0[seg] + cdir[seg] * step
    q, exact = _floor_div_exact(n0[seg] + nstep[seg] * step, den[seg])
    # On an exact diamond corner the perturbation moves the line by slope*eps - eps^2 (x-major) or by
    # -eps + slope*eps^2 (y-major) along the minor axis: up for a positive x-major slope, down otherwise.
    up = x_major & (dn * dm > 0).astype(bool)
    row = np.where(exact.astype(bool) & ~up[seg], q - 1, q)
    frag = np.empty((len(seg), 2), a.dtype)
    xm = x_major[seg]
    frag[:, 0] = np.where(xm, col, row)
    frag[:, 1] = np.where(xm, row, col)

    start_pix, start_in = _endpoint_diamond(a, s)
    end_pix, end_in = _endpoint_diamond(b, s)
    start_in, end_in = start_in.astype(bool), end_in.astype(bool)
    # Column fragments come grouped by segment, in order from a to b. The diamond holding p_a lies in the first
    # column or just before it, and the one holding p_b in the last column or just past it, so only the first and
    # last column fragments can coincide with them: no sorting is needed.
    first = np.cumsum(count) - count
    has = count > 0
    last = first + count - 1
    same_start = np.zeros(n, bool)
    same_start[has] = np.all(frag[first[has]] == start_pix[has], axis=1)
    drop_last = np.zeros(n, bool)
    drop_last[has] = end_in[has] & np.all(frag[last[has]] == end_pix[has], axis=1)
    keep = np.ones(len(seg), bool)
    keep[last[drop_last]] = False
    # the start diamond is produced unless it is a column fragment already or is the end's diamond (half-open)
    extra = start_in & ~same_start & ~(end_in & np.all(start_pix == end_pix, axis=1))
    seg, frag = seg[keep], frag[keep]
    kept = count - drop_last
    at = (np.cumsum(kept) - kept)[extra]
    return np.insert(seg, at, np.flatnonzero(extra)), np.insert(frag, at, start_pix[extra], axis=0)


def _in_batches(a: np.ndarray, b: np.ndarray, count: np.ndarray, subpixel_bits: int,
                window: tuple[int, int] | None) -> tuple[np.ndarray, np.ndarray]:
    """diamond_exit_fragments over runs of segments of about BATCH column fragments each, concatenated in segment
    order: the same fragments, with a working set that stays in cache."""
    ends = np.cumsum(count)
    cuts = np.searchsorted(ends, np.arange(BATCH, int(ends[-1]), BATCH), side="right")
    cuts = np.unique(np.concatenate([[0], cuts, [len(a)]]))
    segs, frags = [], []
    for i, j in zip(cuts[:-1], cuts[1:]):
        seg, frag = diamond_exit_fragments(a[i:j], b[i:j], subpixel_bits, window)
        segs.append(seg + i)
        frags.append(frag)
    return np.concatenate(segs), np.concatenate(frags)


def wide_line_fragments(a: np.ndarray, b: np.ndarray, width: int, subpixel_bits: int,
                        window: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Non-antialiased wide lines (14.5.2.1): the segment moved by -(w-1)/2 along the minor axis is rasterized,
    and each fragment becomes a column (x-major) or row (y-major) of w fragments starting at it."""
    if width <= 1:
        return diamond_exit_fragments(a, b, subpixel_bits, window)
    s = 1 << subpixel_bits
    a = _coordinates(a)
    b = _coordinates(b)
    d = b - a
    minor = np.where((np.abs(d[:, 0]) >= np.abs(d[:, 1])).astype(bool), 1, 0)
    shift = np.zeros(a.shape, np.int64)
    shift[np.arange(len(a)), minor] = (width - 1) * s // 2
    seg, frag = diamond_exit_fragments(a - shift, b - shift, subpixel_bits, window)
    k = np.arange(width)
    seg_w = np.repeat(seg, width)
    frag_w = np.repeat(frag, width, axis=0)
    frag_w[np.arange(len(frag_w)), minor[seg_w]] += np.tile(k, len(seg))
    return seg_w, frag_w


def segment_fragments(vertices: np.ndarray, exact_ends: dict[int, tuple[int, int, int, int]], width: int,
                      subpixel_bits: int, view: tuple[int, int], compiled: bool = False
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The fragments of a Primitives' lines ((n, 2, 2) int64 snapped vertices), each segment's in order: lines
    clipped at the guard band (exact_ends: row -> the whole snapped segment) take the fragments of their whole
    segment over the viewport `view` = (width, height) and one column around it, the others all theirs (outside
    the viewport too). Fragment coordinates are int64 (the far fragments are cut to the viewport's neighbourhood).
    compiled: the int64 segments by kernels.line_fragment_list (the same fragments; this module's functions are
    what the tests hold it to)."""
    if compiled:
        from . import kernels  # imported on first use: importing numba takes ~0.7 s
        seg, xy = kernels.line_fragment_list(read_only_view(np.ascontiguousarray(vertices, np.int64)), subpixel_bits,
                                             width)
    else:
        seg, xy = wide_line_fragments(vertices[:, 0], vertices[:, 1], width, subpixel_bits)
    if not exact_ends:
        return seg, xy
    rows = np.array(sorted(exact_ends))
    ends = np.array([exact_ends[r] for r in rows], dtype=object).reshape(-1, 2, 2)
    far_seg, far_xy = wide_line_fragments(ends[:, 0], ends[:, 1], width, subpixel_bits, view)
    near_view = ((far_xy[:, 0] >= -1) & (far_xy[:, 0] <= view[0]) & (far_xy[:, 1] >= -1)
                 & (far_xy[:, 1] <= view[1])).astype(bool)
    near = ~np.isin(seg, rows)
    seg = np.concatenate([seg[near], rows[far_seg[near_view]]])
    xy = np.concatenate([xy[near], far_xy[near_view].astype(np.int64)])
    by_segment = np.argsort(seg, kind="stable")
    return seg[by_segment], xy[by_segment]
