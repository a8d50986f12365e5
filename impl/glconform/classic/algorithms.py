"""The textbook scan-conversion algorithms of the seed slides, generalized to every octant.

They work in the slides' device coordinates, where pixel (i, j) has its centre at the integer point (i, j): a GL
window coordinate x becomes x - 1/2. They are faithful to the slides on purpose (both endpoints drawn, float
accumulation, inclusive spans), because they stand for real third-party behaviour the comparator must name.
"""

from __future__ import annotations

import numpy as np


def _octant_frame(xs, ys, xe, ye):
    """Map a segment to the first octant: returns (transposed, start, end) with x increasing and |slope| <= 1."""
    steep = abs(ye - ys) > abs(xe - xs)
    if steep:
        xs, ys, xe, ye = ys, xs, ye, xe
    if xs > xe:
        xs, ys, xe, ye = xe, ye, xs, ys
    return steep, xs, ys, xe, ye


def _unframe(steep: bool, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([y, x], axis=1) if steep else np.stack([x, y], axis=1)


def dda_line(xs: float, ys: float, xe: float, ye: float) -> np.ndarray:
    """The slides' DDA: y starts at round(ys) and accumulates m in single precision; x runs from round(xs) to xe."""
    steep, xs, ys, xe, ye = _octant_frame(xs, ys, xe, ye)
    x = np.arange(int(np.floor(xs + 0.5)), int(np.floor(xe)) + 1, dtype=np.int64)
    if len(x) == 0:
        return np.zeros((0, 2), np.int64)
    m = np.float32((ye - ys) / (xe - xs)) if xe != xs else np.float32(0)
    steps = np.full(len(x), m, np.float32)
    steps[0] = np.float32(np.floor(ys + 0.5))
    y = np.cumsum(steps, dtype=np.float32)  # sequential float32 sums: y = y + m, as the loop on the slides does
    return _unframe(steep, x, np.floor(y.astype(np.float64) + 0.5).astype(np.int64))


def bresenham_line(xs: int, ys: int, xe: int, ye: int) -> np.ndarray:
    """Integer Bresenham (decision variable d, incrE, incrNE), both endpoints drawn, all octants."""
    steep, xs, ys, xe, ye = _octant_frame(xs, ys, xe, ye)
    dx, dy = xe - xs, abs(ye - ys)
    step = 1 if ye >= ys else -1
    n = dx + 1
    # d_0 = 2dy - dx; after k steps d has taken k increments: NE when d > 0. The running sum is a prefix scan over
    # the decisions, evaluated in closed form: the number of NE steps after k moves is floor((2k dy + dx) / 2dx)
    # rounded as the decision variable does (ties d == 0 go E).
    k = np.arange(n, dtype=np.int64)
    if dx == 0:
        ups = np.zeros(n, np.int64)
    else:
        ups = np.floor_divide(2 * k * dy + dx - 1, 2 * dx)
    x = xs + k
    y = ys + step * ups
    return _unframe(steep, x, y)


def edge_walk_triangle(v: np.ndarray, width: int, height: int) -> np.ndarray:
    """Scanline fill split at the middle vertex into two trapezoids, float inverse slopes accumulated per scanline,
    spans [round(x_left), round(x_right)] inclusive, scanlines from round(y_bottom) to round(y_top) inclusive.
    Spans and scanlines are scissored to the viewport, as scanline renderers do (a sliver's huge slope can put an
    edge far outside it)."""
    v = v[np.argsort(v[:, 1], kind="stable")]
    (xa, ya), (xb, yb), (xc, yc) = v[0], v[1], v[2]
    if yc == ya:
        return np.zeros((0, 2), np.int64)
    inv_ac = np.float32((xc - xa) / (yc - ya))
    y0, ymid, y1 = int(np.floor(ya + 0.5)), int(np.floor(yb + 0.5)), int(np.floor(yc + 0.5))
    rows = np.arange(max(y0, 0), min(y1, height - 1) + 1, dtype=np.int64)
    if len(rows) == 0:
        return np.zeros((0, 2), np.int64)
    long_x = _walk(xa, ya, inv_ac, rows)
    lower = rows < ymid
    short_x = np.empty(len(rows), np.float32)
    if lower.any():
        inv = np.float32((xb - xa) / (yb - ya)) if yb != ya else np.float32(0)
        short_x[lower] = _walk(xa, ya, inv, rows[lower])
    if (~lower).any():
        inv = np.float32((xc - xb) / (yc - yb)) if yc != yb else np.float32(0)
        short_x[~lower] = _walk(xb, yb, inv, rows[~lower])
    lo = np.clip(np.minimum(long_x, short_x).astype(np.float64), -1.0, width)
    hi = np.clip(np.maximum(long_x, short_x).astype(np.float64), -1.0, width)
    left = np.maximum(np.floor(lo + 0.5).astype(np.int64), 0)
    right = np.minimum(np.floor(hi + 0.5).astype(np.int64), width - 1)
    count = np.maximum(right - left + 1, 0)
    y = np.repeat(rows, count)
    x = np.repeat(left, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    return np.stack([x, y], axis=1)


def _walk(x0: float, y0: float, inv_slope: np.float32, rows: np.ndarray) -> np.ndarray:
    """x on an edge at each scanline, by adding the inverse slope once per scanline in single precision."""
    steps = np.full(len(rows), inv_slope, np.float32)
    steps[0] = np.float32(x0 + (rows[0] - y0) * inv_slope)
    return np.cumsum(steps, dtype=np.float32)
