"""The line rules' per-pair loops, compiled (numba): each kernel gives exactly what the numpy expression it replaces
gives (the same float operations in the same order, the same order of rows), without its sorts and temporaries.

- neighbourhood: the (segment, pixel) pairs within a radius, per segment, column, row (proximity.segment_neighbourhood);
- candidate_order: the pairs grouped by pixel, those whose segment expects the pixel first (compare.lines);
- fits_near: whether a pixel is within one unit of one of its segment's diamond-exit fragments (line_rules).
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


@njit(cache=True)
def neighbourhood(live, p0, p1, x_major, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, radius, width, height,
                  where, use_where):
    """(segment, x, y, distance) of every pixel centre within radius of a live segment: segments in order, then
    columns (rows for y-major) upwards, then the rows of a column upwards. Two passes: count, then fill."""
    out_n = 0
    for fill in range(2):
        if fill == 1:
            seg = np.empty(out_n, np.int64)
            xs = np.empty(out_n, np.int64)
            ys = np.empty(out_n, np.int64)
            ds = np.empty(out_n, np.float64)
        k = 0
        for s in live:
            for c in range(ncol[s]):
                col = c_lo[s] + c
                uc = min(max(col + 0.5, lo_u[s]), hi_u[s])
                vc = v0[s] + (uc - u0[s]) * slope[s]
                row0 = np.int64(math.floor(vc)) - reach[s]
                for r in range(2 * reach[s] + 1):
                    row = row0 + r
                    x, y = (col, row) if x_major[s] else (row, col)
                    if x < 0 or x >= width or y < 0 or y >= height:
                        continue
                    if use_where and not where[y * width + x]:
                        continue
                    d = _distance(x + 0.5, y + 0.5, p0[s, 0], p0[s, 1], p1[s, 0], p1[s, 1])
                    if d <= radius:
                        if fill == 1:
                            seg[k], xs[k], ys[k], ds[k] = s, x, y, d
                        k += 1
        out_n = k
    return seg, xs, ys, ds


COUNTING_SLACK = 8  # a key range up to this many times the rows (plus COUNTING_FLOOR) is counted, else sorted
COUNTING_FLOOR = 1024


@njit(cache=True)
def _runs(keys):
    """keys grouped: (rows in increasing key order, ties in row order, as np.argsort(keys, kind="stable"); the
    lowest key; the start of each key's run, indexed by key - lowest, or an empty array). A key range that is small
    beside the rows is counted (its runs found by index), a wider one merge-sorted (found by binary search), so
    the cost follows the rows, never the image."""
    n = len(keys)
    if n == 0:
        return np.zeros(0, np.int64), np.int64(0), np.zeros(0, np.int64)
    lo, hi = keys.min(), keys.max()
    if hi - lo + 1 > COUNTING_SLACK * n + COUNTING_FLOOR:
        return np.argsort(keys, kind="mergesort"), lo, np.zeros(0, np.int64)
    start = np.zeros(hi - lo + 2, np.int64)
    for k in keys:
        start[k - lo + 1] += 1
    for i in range(hi - lo + 1):
        start[i + 1] += start[i]
    at = start[:-1].copy()
    rows = np.empty(n, np.int64)
    for i in range(n):
        rows[at[keys[i] - lo]] = i
        at[keys[i] - lo] += 1
    return rows, lo, start


@njit(cache=True, inline="always")
def _run(key, sorted_keys, lo, start):
    """[a, b): the positions of `key` in the grouped order of _runs (sorted_keys: the keys in that order)."""
    if len(start):
        k = key - lo
        if k < 0 or k >= len(start) - 1:
            return 0, 0
        return start[k], start[k + 1]
    return np.searchsorted(sorted_keys, key, side="left"), np.searchsorted(sorted_keys, key, side="right")


@njit(cache=True)
def candidate_order(cs, cp, cd, exp_pid, exp_seg, exp_inner):
    """For pairs (segment cs, pixel cp, distance cd): whether the segment expects the pixel (a diamond-exit fragment
    (exp_pid, exp_seg)), whether as an inner one (exp_inner of the first such fragment), and the pairs' order:
    by pixel, then expecting and inner before expecting before the rest, then by distance, ties in input order
    (np.lexsort((cd, cp * 4 + ~expecting * 2 + ~inner))); with, in that order, each pair's position among its
    pixel's pairs."""
    n = len(cs)
    e_rows, e_lo, e_start = _runs(exp_pid)
    e_sorted = exp_pid[e_rows]
    expecting = np.zeros(n, np.bool_)
    inner = np.zeros(n, np.bool_)
    tier = np.empty(n, np.int64)
    for i in range(n):
        a, b = _run(cp[i], e_sorted, e_lo, e_start)
        for j in range(a, b):
            e = e_rows[j]
            if exp_seg[e] == cs[i]:
                expecting[i] = True
                inner[i] = exp_inner[e]
                break
        tier[i] = (0 if expecting[i] else 2) + (0 if inner[i] else 1)
    order, _, _ = _runs(cp)
    position = np.empty(n, np.int64)  # of each pair in its pixel's run, in the new order
    first = 0
    for a in range(n + 1):
        if a < n and cp[order[a]] == cp[order[first]]:
            continue
        for c in range(first + 1, a):  # insertion sort of the pixel's few pairs by (tier, distance): stable
            row = order[c]
            b = c - 1
            while b >= first and (tier[order[b]] > tier[row]
                                  or (tier[order[b]] == tier[row] and cd[order[b]] > cd[row])):
                order[b + 1] = order[b]
                b -= 1
            order[b + 1] = row
        for c in range(first, a):
            position[c] = c - first
        first = a
    return order, expecting, inner, position


@njit(cache=True)
def fits_near(seg, x, y, frag_seg, frag_x, frag_y, has_frag, ends, width, height):
    """For each (seg, x, y) with (x, y) in the viewport: a fragment of the same segment among frag_* lies within one
    unit in x and y (the fragments may lie one pixel outside the viewport; those further out are never near), or,
    for a segment without fragments (has_frag), one of the two pixels ends[seg] ((n, 2, 2)) does."""
    W2 = width + 2
    keep = np.zeros(len(frag_seg), np.bool_)
    for i in range(len(frag_seg)):
        keep[i] = -1 <= frag_x[i] <= width and -1 <= frag_y[i] <= height
    kept = np.flatnonzero(keep)
    cell = (frag_y[kept] + 1) * W2 + frag_x[kept] + 1
    rows, lo, start = _runs(cell)
    sorted_cells = cell[rows]
    out = np.zeros(len(seg), np.bool_)
    for i in range(len(seg)):
        s = seg[i]
        if not has_frag[s]:
            for k in range(2):
                if abs(x[i] - ends[s, k, 0]) <= 1 and abs(y[i] - ends[s, k, 1]) <= 1:
                    out[i] = True
            continue
        for dy in range(-1, 2):
            c0 = (y[i] + 1 + dy) * W2 + x[i] + 1
            for dx in range(-1, 2):
                a, b = _run(c0 + dx, sorted_cells, lo, start)
                for j in range(a, b):
                    if frag_seg[kept[rows[j]]] == s:
                        out[i] = True
                        break
                if out[i]:
                    break
            if out[i]:
                break
    return out


@njit(cache=True)
def tile_pairs(px, py, x0, x1, y0, y1, live, tile, tiles_x, tiles_y, p0, p1, radius, segments, any_only):
    """The (query, box) pairs of proximity.box_pairs, in its order (queries in order, each one's boxes by index):
    the live boxes [x0, x1] x [y0, y1] (pixel coordinates, inclusive) binned into tile x tile tiles, each query
    pixel (px, py) testing its tile's. segments: box b is segment p0[b] -> p1[b] grown by radius, and a pair is
    kept only where the pixel centre lies within radius of it (its distance returned, as near_points). any_only:
    per query whether any pair was kept (near_any), the rest empty."""
    n_tiles = tiles_x * tiles_y
    start = np.zeros(n_tiles + 1, np.int64)
    for b in live:
        for ty in range(y0[b] // tile, y1[b] // tile + 1):
            for tx in range(x0[b] // tile, x1[b] // tile + 1):
                start[ty * tiles_x + tx + 1] += 1
    for t in range(n_tiles):
        start[t + 1] += start[t]
    at = start[:-1].copy()
    boxes = np.empty(start[n_tiles], np.int64)
    for b in live:
        for ty in range(y0[b] // tile, y1[b] // tile + 1):
            for tx in range(x0[b] // tile, x1[b] // tile + 1):
                t = ty * tiles_x + tx
                boxes[at[t]] = b
                at[t] += 1
    n = len(px)
    hit = np.zeros(n if any_only else 0, np.bool_)
    bound = 0
    if not any_only:  # pairs whose box holds the centre: room for every kept pair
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
            if not (x0[b] <= px[q] <= x1[b] and y0[b] <= py[q] <= y1[b]):
                continue
            d = 0.0
            if segments:
                d = _distance(px[q] + 0.5, py[q] + 0.5, p0[b, 0], p0[b, 1], p1[b, 0], p1[b, 1])
                if not d <= radius:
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
