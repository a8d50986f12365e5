"""The comparator's per-pair loops, compiled (numba): each kernel gives exactly what the numpy expression it replaces
gives (the same float operations in the same order, the same order of rows), without its sorts and temporaries.

- neighbourhood: the (segment, pixel) pairs within a radius, per segment, column, row (proximity.segment_neighbourhood);
- line_candidates: those pairs grouped by pixel, those whose segment expects the pixel first, each with whether it is
  within one unit of a diamond-exit fragment of its segment (compare.lines);
- kept_by_segment: the kept pairs, the backend's fragments, grouped by segment with their hits (compare.lines);
- tile_pairs: the (pixel, box) pairs of point queries, boxes binned into tiles (compare.proximity);
- column_groups: the diamond-exit fragments grouped by (segment, major coordinate) in dense slots (line_rules);
- pairs_among: whether (segment, pixel) pairs are among others (line_rules' unmatched fragments);
- column_totals: the hits per (segment, major coordinate) of the produced fragments (line_rules' rule 3);
- correspondence: rule 1 under each major-axis offset (line_rules);
- stable_order, segment_runs: a radix argsort; the runs of two arrays sorted by segment, side by side;
- pixel_differences: two images' widened copies, per-pixel difference and drawn masks in one pass (pixels.pixel_facts).
Rows "sorted by segment" are checked (a ValueError otherwise): the per-segment kernels mark one segment's pixels at
a time in an array of the viewport and clear them after.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _distance(px, py, ax, ay, bx, by):
    # proximity.point_segment_distance for one point
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    rx, ry = px - ax, py - ay
    t = (rx * dx + ry * dy) / length2 if length2 > 0 else 0.0
    t = min(max(t, 0.0), 1.0)
    return math.hypot(rx - t * dx, ry - t * dy)


BAND_MARGIN = 1e-6  # pixels added to a column's band (_column_rows): far beyond float64 rounding at window sizes


@njit(cache=True, inline="always")
def _band(radius, slope):
    # |v - v(u)| of the pixel centres within radius of a line of that slope (minor per major), with BAND_MARGIN
    return radius * math.sqrt(1.0 + slope * slope) + BAND_MARGIN


@njit(cache=True)
def _band_cells(live, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, radius):
    """How many cells the neighbourhood walks visit (segments in order, then columns, then the rows of a column,
    _column_rows): a bound on the pairs they give, counted per column."""
    cells = 0
    for s in live:
        band = _band(radius, slope[s])
        for c in range(ncol[s]):
            first, last = _column_rows(c_lo[s] + c, lo_u[s], hi_u[s], u0[s], v0[s], slope[s], reach[s], band)
            cells += max(last - first + 1, 0)
    return cells


@njit(cache=True)
def neighbourhood(live, p0, p1, x_major, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, radius, width, height,
                  where, use_where):
    """(segment, x, y, distance) of every pixel centre within radius of a live segment: segments in order, then
    columns (rows for y-major) upwards, then the rows of a column upwards (_column_rows). The cells are counted per
    column first, to size the output."""
    bound = _band_cells(live, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, radius)
    seg = np.empty(bound, np.int64)
    xs = np.empty(bound, np.int64)
    ys = np.empty(bound, np.int64)
    ds = np.empty(bound, np.float64)
    k = 0
    for s in live:
        band = _band(radius, slope[s])
        for c in range(ncol[s]):
            col = c_lo[s] + c
            first, last = _column_rows(col, lo_u[s], hi_u[s], u0[s], v0[s], slope[s], reach[s], band)
            for row in range(first, last + 1):
                x, y = (col, row) if x_major[s] else (row, col)
                if not (0 <= x < width and 0 <= y < height and (not use_where or where[y * width + x])):
                    continue
                d = _distance(x + 0.5, y + 0.5, p0[s, 0], p0[s, 1], p1[s, 0], p1[s, 1])
                if d <= radius:
                    seg[k], xs[k], ys[k], ds[k] = s, x, y, d
                    k += 1
    return seg[:k], xs[:k], ys[:k], ds[:k]


@njit(cache=True, inline="always")
def _column_rows(col, lo_u, hi_u, u0, v0, slope, reach, band):
    """The minor coordinates [first, last] of a column's cells: those within reach of the centre line at the column
    centre clamped to the segment, and within band of the unclamped line there (a pixel centre within radius of the
    segment is within radius of its line: |v - v(u)| <= radius * sqrt(1 + slope^2); band adds a margin for
    rounding, and the distance still decides)."""
    uc = min(max(col + 0.5, lo_u), hi_u)
    centre = np.int64(math.floor(v0 + (uc - u0) * slope))
    line = v0 + (col + 0.5 - u0) * slope
    first = max(centre - reach, np.int64(math.ceil(line - band - 0.5)))
    last = min(centre + reach, np.int64(math.floor(line + band - 0.5)))
    return first, last


RADIX_BITS = 11  # digits of the stable radix sort (a 2048-entry histogram stays in the first-level cache)


@njit(cache=True)
def stable_order(keys):
    """np.argsort(keys, kind="stable") of integer keys: a least-significant-digit radix sort of keys - min, so
    the cost follows the rows and the number of digits of the key range, never the range itself. Each pass
    scatters the previous order (the first, the rows) by one digit of their keys."""
    n = len(keys)
    if n < 2:
        return np.arange(n)
    lo = keys.min()
    span = keys.max() - lo
    size = 1 << RADIX_BITS
    mask = size - 1
    order = np.empty(n, np.int64)
    previous = np.empty(n, np.int64)
    count = np.empty(size + 1, np.int64)
    shift = 0
    while True:
        count[:] = 0
        for i in range(n):
            count[((keys[i] - lo) >> shift & mask) + 1] += 1
        for d in range(size):
            count[d + 1] += count[d]
        for i in range(n):
            r = i if shift == 0 else previous[i]
            d = (keys[r] - lo) >> shift & mask
            order[count[d]] = r
            count[d] += 1
        shift += RADIX_BITS
        if shift >= 64 or (span >> shift) == 0:  # a span past 2^63 wraps negative: then all 64 bits, unsigned
            return order
        order, previous = previous, order


@njit(cache=True)
def _check_sorted(seg):
    for i in range(1, len(seg)):
        if seg[i] < seg[i - 1]:
            raise ValueError("rows must be sorted by segment")


@njit(cache=True)
def segment_runs(seg, key_seg):
    """The runs of equal segments in seg, each with the rows of the same segment in key_seg (both sorted by
    segment): (segment, [a, b) in seg, [c, d) in key_seg) per run, as an (r, 5) array."""
    _check_sorted(seg)
    _check_sorted(key_seg)
    runs = np.empty((len(seg), 5), np.int64)
    r = 0
    i = j = 0
    while i < len(seg):
        s = seg[i]
        end = i
        while end < len(seg) and seg[end] == s:
            end += 1
        while j < len(key_seg) and key_seg[j] < s:
            j += 1
        key_end = j
        while key_end < len(key_seg) and key_seg[key_end] == s:
            key_end += 1
        runs[r, 0], runs[r, 1], runs[r, 2], runs[r, 3], runs[r, 4] = s, i, end, j, key_end
        r += 1
        i = end
    return runs[:r]


@njit(cache=True)
def line_candidates(live, p0, p1, x_major, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, radius, width, height,
                    where, use_where, frag_seg, frag_x, frag_y, has_frag, ends, exp_pid, exp_seg, exp_inner):
    """compare.lines' candidates: the (segment, pixel) pairs of neighbourhood(...) (the same cells, the same
    distances), each with whether the pixel fits its segment (rule 1's "could be a fragment of it": a fragment of
    the segment among frag_* within one unit in x and y, or, for a segment without any (has_frag), one of the
    pixels ends[seg] ((n, 2, 2))), whether the segment expects the pixel (a counted diamond-exit fragment (exp_pid,
    exp_seg)) and whether as an inner one (exp_inner of its first such fragment). In the pairs' order: by pixel,
    then expecting and inner before expecting before the rest, then by distance, ties in the neighbourhood's order
    (np.lexsort((distance, pixel * 4 + ~expecting * 2 + ~inner)) of its rows), with each pair's position among its
    pixel's pairs. frag_* and exp_* are sorted by segment. One segment at a time, its fragments are marked in a grid
    of the viewport grown by a pixel, its expected pixels in a pixel array, and its pairs read there.
    Returns (segment, pixel, distance, expecting, inner, fits, position)."""
    _check_sorted(exp_seg)  # segment_runs checks the others
    seg, xs, ys, dist = neighbourhood(live, p0, p1, x_major, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, radius,
                                      width, height, where, use_where)
    k = len(seg)
    W2 = width + 2
    grid = np.zeros(W2 * (height + 2), np.bool_)
    mark = np.full(width * height, -1, np.int32)  # the first expected row at each pixel (rows < 2^31)
    pid = np.empty(k, np.int64)
    fits = np.empty(k, np.bool_)
    tier = np.empty(k, np.int64)
    for s, i, i_end, f, f_end in segment_runs(seg, frag_seg):
        e, e_end = np.searchsorted(exp_seg, s), np.searchsorted(exp_seg, s + 1)
        _mark_fragments(grid, frag_x, frag_y, f, f_end, width, height, True)
        for q in range(e, e_end):
            if mark[exp_pid[q]] < 0:
                mark[exp_pid[q]] = np.int32(q)
        for a in range(i, i_end):
            x, y = xs[a], ys[a]
            pid[a] = y * width + x
            fits[a] = _fits_grid(grid, x, y, W2) if has_frag[s] else _fits_ends(ends, s, x, y)
            q = mark[pid[a]]
            tier[a] = 3 if q < 0 else (0 if exp_inner[q] else 1)
        _mark_fragments(grid, frag_x, frag_y, f, f_end, width, height, False)
        for q in range(e, e_end):
            mark[exp_pid[q]] = -1
    order, position = _pixel_order(pid, dist, tier)
    out_seg = np.empty(k, np.int64)
    out_pid = np.empty(k, np.int64)
    out_dist = np.empty(k, np.float64)
    expecting = np.empty(k, np.bool_)
    inner = np.empty(k, np.bool_)
    out_fits = np.empty(k, np.bool_)
    for a in range(k):
        q = order[a]
        out_seg[a], out_pid[a], out_dist[a], out_fits[a] = seg[q], pid[q], dist[q], fits[q]
        expecting[a], inner[a] = tier[q] < 3, tier[q] == 0
    return out_seg, out_pid, out_dist, expecting, inner, out_fits, position


@njit(cache=True, inline="always")
def _mark_fragments(grid, frag_x, frag_y, f, f_end, width, height, value):
    # the fragments of the viewport grown by a pixel (those further out are never within one unit of it)
    for g in range(f, f_end):
        if -1 <= frag_x[g] <= width and -1 <= frag_y[g] <= height:
            grid[(frag_y[g] + 1) * (width + 2) + frag_x[g] + 1] = value


@njit(cache=True, inline="always")
def _fits_grid(grid, x, y, W2):
    c0 = (y + 1) * W2 + x + 1
    return (grid[c0 - W2 - 1] or grid[c0 - W2] or grid[c0 - W2 + 1] or grid[c0 - 1] or grid[c0]
            or grid[c0 + 1] or grid[c0 + W2 - 1] or grid[c0 + W2] or grid[c0 + W2 + 1])


@njit(cache=True, inline="always")
def _fits_ends(ends, s, x, y):
    for k in range(2):
        if abs(x - ends[s, k, 0]) <= 1 and abs(y - ends[s, k, 1]) <= 1:
            return True
    return False


@njit(cache=True)
def _pixel_order(pid, dist, tier):
    """The rows' order by pixel, then tier, then distance, ties in row order, and each row's position among its
    pixel's rows in that order: a stable radix sort by pixel, then an insertion sort of each pixel's few rows."""
    n = len(pid)
    order = stable_order(pid)
    position = np.empty(n, np.int64)
    first = 0
    for a in range(n + 1):
        if a < n and pid[order[a]] == pid[order[first]]:
            continue
        for c in range(first + 1, a):  # stable
            row = order[c]
            b = c - 1
            while b >= first and (tier[order[b]] > tier[row]
                                  or (tier[order[b]] == tier[row] and dist[order[b]] > dist[row])):
                order[b + 1] = order[b]
                b -= 1
            order[b + 1] = row
        for c in range(first, a):
            position[c] = c - first
        first = a
    return order, position


@njit(cache=True)
def kept_by_segment(pid, seg, fits, act, kept, hits, count_a, n_seg):
    """compare.lines._assign's fragments: the kept candidate pairs (kept; pairs sorted by pixel; hits: per kept
    pair, in order), grouped by segment (a counting sort: by pixel within one), each with its pixel, whether it fits
    its segment, its hits, whether it is movable (another pair at its pixel that the backend covers (act) fits its
    own segment) and the hits it keeps in every reading (a movable one: its hits less one per such other pair, of
    the pixel's count_a); with the bounds of each segment's rows ((n_seg + 1,))."""
    n = len(pid)
    for q in range(1, n):
        if pid[q] < pid[q - 1]:
            raise ValueError("pairs must be sorted by pixel")
    bounds = np.zeros(n_seg + 1, np.int64)
    for q in range(n):
        if kept[q]:
            bounds[seg[q] + 1] += 1
    for s in range(n_seg):
        bounds[s + 1] += bounds[s]
    k = bounds[n_seg]
    out_seg = np.empty(k, np.int64)
    out_pid = np.empty(k, np.int64)
    out_hits = np.empty(k, np.int64)
    out_fit = np.empty(k, np.bool_)
    out_movable = np.empty(k, np.bool_)
    out_kept = np.empty(k, np.int64)
    at = bounds[:-1].copy()
    h = 0  # the next kept pair's hits
    first = 0
    while first < n:
        end = first
        fitting = 0  # the pairs at this pixel that the backend covers and that fit their segment
        while end < n and pid[end] == pid[first]:
            if act[end] and fits[end]:
                fitting += 1
            end += 1
        for q in range(first, end):
            if not kept[q]:
                continue
            r = at[seg[q]]
            at[seg[q]] += 1
            others = fitting - (1 if fits[q] else 0)
            out_seg[r], out_pid[r], out_hits[r], out_fit[r] = seg[q], pid[q], hits[h], fits[q]
            out_movable[r] = others >= 1
            out_kept[r] = min(hits[h], max(count_a[pid[q]] - others, 0)) if others >= 1 else hits[h]
            h += 1
        first = end
    return out_seg, out_pid, out_hits, out_fit, out_movable, out_kept, bounds


@njit(cache=True)
def tile_pairs(pid, width, height, lo, hi, p0, p1, radius, segments, any_only, per_box, tile, small_pairs):
    """The (query, box) pairs of point queries (queries in order, each one's boxes by index):
    the boxes [lo, hi] (window coordinates, inclusive; segments: the box of segment p0[b] -> p1[b] grown by radius,
    lo and hi unused) binned into tile x tile tiles (one tile where at most small_pairs pairs are to test), each
    query pixel pid testing its tile's. segments: a pair is kept only where the pixel centre lies within radius of
    the segment (its distance returned, as near_points). any_only: per query whether any pair was kept (near_any),
    per_box: per box whether it holds any query pixel (proximity.boxes_holding); the rest empty then."""
    n_box = len(p0) if segments else len(lo)
    x0 = np.empty(n_box, np.int64)
    x1 = np.empty(n_box, np.int64)
    y0 = np.empty(n_box, np.int64)
    y1 = np.empty(n_box, np.int64)
    live = np.empty(n_box, np.int64)
    n_live = 0
    for b in range(n_box):
        if segments:
            lx, ly = min(p0[b, 0], p1[b, 0]) - radius, min(p0[b, 1], p1[b, 1]) - radius
            hx, hy = max(p0[b, 0], p1[b, 0]) + radius, max(p0[b, 1], p1[b, 1]) + radius
        else:
            lx, ly, hx, hy = lo[b, 0], lo[b, 1], hi[b, 0], hi[b, 1]
        # pixel x holds a centre in [lo, hi] when ceil(lo - 1/2) <= x <= floor(hi - 1/2)
        x0[b] = np.int64(max(np.ceil(lx - 0.5), 0.0))
        x1[b] = np.int64(min(np.floor(hx - 0.5), width - 1.0))
        y0[b] = np.int64(max(np.ceil(ly - 0.5), 0.0))
        y1[b] = np.int64(min(np.floor(hy - 0.5), height - 1.0))
        if x0[b] <= x1[b] and y0[b] <= y1[b]:
            live[n_live] = b
            n_live += 1
    if len(pid) * n_live <= small_pairs:  # a handful: every pair, no binning
        tile = max(width, height, 1)
    tiles_x = (width + tile - 1) // tile
    n_tiles = tiles_x * ((height + tile - 1) // tile)
    start = np.zeros(n_tiles + 1, np.int64)
    for k in range(n_live):
        b = live[k]
        for ty in range(y0[b] // tile, y1[b] // tile + 1):
            for tx in range(x0[b] // tile, x1[b] // tile + 1):
                start[ty * tiles_x + tx + 1] += 1
    for t in range(n_tiles):
        start[t + 1] += start[t]
    at = start[:-1].copy()
    boxes = np.empty(start[n_tiles], np.int64)
    for k in range(n_live):
        b = live[k]
        for ty in range(y0[b] // tile, y1[b] // tile + 1):
            for tx in range(x0[b] // tile, x1[b] // tile + 1):
                t = ty * tiles_x + tx
                boxes[at[t]] = b
                at[t] += 1
    n = len(pid)
    px = np.empty(n, np.int64)
    py = np.empty(n, np.int64)
    for q in range(n):
        px[q], py[q] = pid[q] % width, pid[q] // width
    hit = np.zeros(n_box if per_box else (n if any_only else 0), np.bool_)
    bound = 0
    if not any_only and not per_box:  # pairs whose box holds the centre: room for every kept pair
        for q in range(n):
            t = (py[q] // tile) * tiles_x + px[q] // tile
            for j in range(start[t], start[t + 1]):
                b = boxes[j]
                if x0[b] <= px[q] <= x1[b] and y0[b] <= py[q] <= y1[b]:
                    bound += 1
    rows = np.empty(bound, np.int64)
    found = np.empty(bound, np.int64)
    dist = np.empty(bound if segments else 0, np.float64)
    k = 0
    for q in range(n):
        t = (py[q] // tile) * tiles_x + px[q] // tile
        for j in range(start[t], start[t + 1]):
            b = boxes[j]
            if (per_box and hit[b]) or not (x0[b] <= px[q] <= x1[b] and y0[b] <= py[q] <= y1[b]):
                continue
            d = 0.0
            if segments:
                d = _distance(px[q] + 0.5, py[q] + 0.5, p0[b, 0], p0[b, 1], p1[b, 0], p1[b, 1])
                if not d <= radius:
                    continue
            if per_box:
                hit[b] = True
                continue
            if any_only:
                hit[q] = True
                break
            rows[k] = q
            found[k] = b
            if segments:
                dist[k] = d
            k += 1
    return rows[:k], found[:k], dist[:k], hit


@njit(cache=True)
def column_groups(seg, major, minor, use, n, far):
    """The diamond-exit fragments (segment seg, major and minor coordinate, counted `use`) grouped by (segment,
    major coordinate), in the order of those keys, each segment's groups in a dense range of slots: one per major
    coordinate from one before its fragments' lowest to one after their highest (base[s] + major - e_lo[s] + 1;
    a segment without fragments has none, and e_lo = far, e_hi = -far). Returns (e_lo, e_hi, base (n + 1,),
    slot_group (the group in each slot, -1 where none), per group: slot, segment, lowest and highest minor
    coordinate, holds a counted fragment, every fragment counted; per fragment: its group)."""
    e_lo = np.full(n, far)
    e_hi = np.full(n, -far)
    for i in range(len(seg)):
        e_lo[seg[i]] = min(e_lo[seg[i]], major[i])
        e_hi[seg[i]] = max(e_hi[seg[i]], major[i])
    base = np.zeros(n + 1, np.int64)
    for s in range(n):
        base[s + 1] = base[s] + (e_hi[s] - e_lo[s] + 3 if e_hi[s] >= e_lo[s] else 0)
    slots = base[n]
    count = np.zeros(slots, np.int64)
    lo = np.full(slots, far)
    hi = np.full(slots, -far)
    used = np.zeros(slots, np.bool_)
    every = np.ones(slots, np.bool_)
    slot_of = np.empty(len(seg), np.int64)
    for i in range(len(seg)):
        k = base[seg[i]] + major[i] - e_lo[seg[i]] + 1
        slot_of[i] = k
        count[k] += 1
        lo[k] = min(lo[k], minor[i])
        hi[k] = max(hi[k], minor[i])
        used[k] |= use[i]
        every[k] &= use[i]
    slot_group = np.full(slots, -1)
    groups = 0
    for k in range(slots):
        if count[k]:
            slot_group[k] = groups
            groups += 1
    g_slot = np.empty(groups, np.int64)
    g_seg = np.empty(groups, np.int64)
    for s in range(n):
        for k in range(base[s], base[s + 1]):
            if slot_group[k] >= 0:
                g_slot[slot_group[k]] = k
                g_seg[slot_group[k]] = s
    frag_group = np.empty(len(seg), np.int64)
    for i in range(len(seg)):
        frag_group[i] = slot_group[slot_of[i]]
    return (e_lo, e_hi, base, slot_group, g_slot, g_seg, lo[g_slot], hi[g_slot], used[g_slot], every[g_slot],
            frag_group)


@njit(cache=True)
def column_totals(seg, major, weight):
    """Per row of (segment seg, major coordinate, weight), sorted by segment: the summed weight of the rows with the
    same segment and major coordinate (np.bincount(inverse, weights=weight)[inverse] of their np.unique keys). One
    segment at a time, its columns are counted in an array over its major range."""
    _check_sorted(seg)
    out = np.empty(len(seg), np.int64)
    count = np.zeros(0, np.int64)
    i = 0
    while i < len(seg):
        end = i
        lo = hi = major[i]
        while end < len(seg) and seg[end] == seg[i]:
            lo, hi = min(lo, major[end]), max(hi, major[end])
            end += 1
        if hi - lo + 1 > len(count):
            count = np.zeros(hi - lo + 1, np.int64)
        for q in range(i, end):
            count[major[q] - lo] += weight[q]
        for q in range(i, end):
            out[q] = count[major[q] - lo]
        for q in range(i, end):
            count[major[q] - lo] = 0
        i = end
    return out


@njit(cache=True)
def pairs_among(seg, pid, key_seg, key_pid, key_kept, n_pixels):
    """For each (segment seg, pixel pid < n_pixels): whether a kept row of (key_seg, key_pid) holds the same pair;
    both sorted by segment. One segment at a time, its kept pixels are marked in a pixel array."""
    mark = np.zeros(n_pixels, np.bool_)
    out = np.zeros(len(seg), np.bool_)
    for _, i, i_end, j, j_end in segment_runs(seg, key_seg):
        for k in range(j, j_end):
            if key_kept[k]:
                mark[key_pid[k]] = True
        for q in range(i, i_end):
            out[q] = mark[pid[q]]
        for k in range(j, j_end):
            mark[key_pid[k]] = False
    return out


@njit(cache=True, inline="always")
def _slot_at(s, major, e_lo, base):
    # the slot of (segment s, major coordinate) in column_groups' slots, or -1 outside the segment's range
    offset = major - e_lo[s] + 1
    if offset < 0 or offset >= base[s + 1] - base[s]:
        return -1
    return base[s] + offset


@njit(cache=True, inline="always")
def _group_at(s, major, e_lo, base, slot_group):
    # the group of (segment s, major coordinate) in column_groups' slots, or -1
    k = _slot_at(s, major, e_lo, base)
    return -1 if k < 0 else slot_group[k]


@njit(cache=True, inline="always")
def _within_group(gi, n, g_lo, g_hi):
    # minor coordinate n within one unit of group gi's span
    return gi >= 0 and g_lo[gi] - 1 <= n <= g_hi[gi] + 1


@njit(cache=True)
def correspondence(seg, x, y, m, n, may_seg, may_m, e_lo, e_hi, base, slot_group, g_lo, g_hi, g_slot, g_seg,
                   inner, need, has_e, ends, offsets):
    """Rule 1 (line_rules._correspond) for every segment at once: for the produced fragments (segment seg, pixel
    (x, y), major m, minor n) and the diamond-exit groups of column_groups, under each major-axis offset d of
    `offsets`, which fragments lie farther than one unit from their corresponding group (none past either end
    but one, the extra fragment, within one unit of an end group; a segment without diamond-exit fragments: of a
    pixel holding an endpoint, ends (n, 2, 2)) and which inner groups (`inner`) lack `need` fragments that may
    be read as theirs (may_seg, may_m) in their shifted column. Per segment the offset with the fewest failures
    (the first in `offsets` on a tie). Returns (chosen offset index per segment, per fragment and per group
    whether it fails under that offset)."""
    n_seg = len(e_lo)
    fill = np.zeros(len(slot_group), np.int64)
    for i in range(len(may_seg)):
        k = _slot_at(may_seg[i], may_m[i], e_lo, base)
        if k >= 0:
            fill[k] += 1
    rows = len(seg)
    ends_ok = np.zeros(rows, np.bool_)
    for i in range(rows):
        s = seg[i]
        if has_e[s]:
            for at in (e_hi[s], e_lo[s]):
                if abs(m[i] - at) <= 1 and _within_group(_group_at(s, at, e_lo, base, slot_group), n[i], g_lo, g_hi):
                    ends_ok[i] = True
        else:
            for k in range(2):
                if abs(x[i] - ends[s, k, 0]) <= 1 and abs(y[i] - ends[s, k, 1]) <= 1:
                    ends_ok[i] = True
    n_off = len(offsets)
    bad_a = np.zeros((n_off, rows), np.bool_)
    bad_g = np.zeros((n_off, len(g_slot)), np.bool_)
    score = np.zeros((n_off, n_seg), np.int64)
    for o in range(n_off):
        d = offsets[o]
        for i in range(rows):
            s = seg[i]
            at = m[i] - d
            gi = _group_at(s, at, e_lo, base, slot_group)
            past = gi < 0 and (at == e_hi[s] + 1 or at == e_lo[s] - 1 or not has_e[s])
            if not (_within_group(gi, n[i], g_lo, g_hi) or (past and ends_ok[i])):
                bad_a[o, i] = True
                score[o, s] += 1
        for gi in range(len(g_slot)):
            if inner[gi] and not fill[g_slot[gi] + d] >= need[gi]:
                bad_g[o, gi] = True
                score[o, g_seg[gi]] += 1
    best = np.zeros(n_seg, np.int64)
    for s in range(n_seg):
        for o in range(1, n_off):
            if score[o, s] < score[best[s], s]:
                best[s] = o
    out_a = np.empty(rows, np.bool_)
    for i in range(rows):
        out_a[i] = bad_a[best[seg[i]], i]
    out_g = np.empty(len(g_slot), np.bool_)
    for gi in range(len(g_slot)):
        out_g[gi] = bad_g[best[g_seg[gi]], gi]
    return best, out_a, out_g


@njit(cache=True)
def pixel_differences(expected, actual, expected_words, actual_words, clear_word, compared):
    """compare.pixels.pixel_facts' arrays of two (N, 4) RGBA8 images, given also as (N,) packed words: both images
    as int16, the largest per-channel |expected - actual| of each pixel (int16), whether the expected pixel differs
    from the clear colour's word and whether the actual pixel does in the compared bits (the word `compared`: all,
    or all but alpha's, in which case the actual's alpha is replaced by the expected's)."""
    n = expected.shape[0]
    e16 = np.empty((n, 4), np.int16)
    a16 = np.empty((n, 4), np.int16)
    e_flat, a_flat = expected.reshape(-1), actual.reshape(-1)
    e16_flat, a16_flat = e16.reshape(-1), a16.reshape(-1)
    for k in range(4 * n):  # plain loops: vectorized
        e16_flat[k] = e_flat[k]
        a16_flat[k] = a_flat[k]
    if compared != np.uint32(0xFFFFFFFF):
        for i in range(n):
            a16[i, 3] = e16[i, 3]
    diff = np.zeros(n, np.int16)
    drawn_e = np.empty(n, np.bool_)
    drawn_a = np.empty(n, np.bool_)
    for i in range(n):
        drawn_e[i] = expected_words[i] != clear_word
    for i in range(n):
        drawn_a[i] = ((actual_words[i] ^ clear_word) & compared) != 0
    for i in range(n):
        if ((expected_words[i] ^ actual_words[i]) & compared) != 0:  # few pixels differ
            d = 0
            for c in range(4):
                d = max(d, abs(e16[i, c] - a16[i, c]))
            diff[i] = d
    return e16, a16, diff, drawn_e, drawn_a
