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


def edge_walk_triangles(v: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Scanline fill of each triangle of v ((n, 3, 2)), split at the middle vertex into two trapezoids, float
    inverse slopes accumulated per scanline, spans [round(x_left), round(x_right)] inclusive, scanlines from
    round(y_bottom) to round(y_top) inclusive. Spans and scanlines are scissored to the viewport, as scanline
    renderers do (a sliver's huge slope can put an edge far outside it). Returns (triangle index, xy) of the
    fragments, triangle by triangle, scanlines upwards, x rightwards within a scanline: what a loop over the
    triangles gives, each triangle walked on its own (the walks run side by side, one scanline step at a time)."""
    v = np.asarray(v, np.float64).reshape(-1, 3, 2)
    v = np.take_along_axis(v, np.argsort(v[:, :, 1], axis=1, kind="stable")[:, :, None], axis=1)
    (xa, ya), (xb, yb), (xc, yc) = v[:, 0].T, v[:, 1].T, v[:, 2].T
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_ac = ((xc - xa) / (yc - ya)).astype(np.float32)
        inv_ab = np.where(yb != ya, (xb - xa) / (yb - ya), 0).astype(np.float32)
        inv_bc = np.where(yc != yb, (xc - xb) / (yc - yb), 0).astype(np.float32)
    y0, ymid, y1 = (np.floor(y + 0.5).astype(np.int64) for y in (ya, yb, yc))
    first = np.maximum(y0, 0)
    n_rows = np.where(yc == ya, 0, np.maximum(np.minimum(y1, height - 1) + 1 - first, 0))
    n_lower = np.clip(ymid - first, 0, n_rows)
    tri = np.repeat(np.arange(len(v)), n_rows)
    starts = np.cumsum(n_rows) - n_rows
    rows = np.repeat(first - starts, n_rows) + np.arange(len(tri))
    total = len(tri)  # the long edge, the lower short edge and the upper one: three walks per triangle, together
    walked = _walks(np.concatenate([xa, xa, xb]), np.concatenate([ya, ya, yb]),
                    np.concatenate([inv_ac, inv_ab, inv_bc]), np.concatenate([first, first, first + n_lower]),
                    np.concatenate([starts, total + starts, 2 * total + starts + n_lower]),
                    np.concatenate([n_rows, n_lower, n_rows - n_lower]), 3 * total)
    long_x = walked[:total]
    short_x = np.where(rows >= np.repeat(ymid, n_rows), walked[2 * total:], walked[total:2 * total])
    with np.errstate(invalid="ignore"):
        lo = np.clip(np.minimum(long_x, short_x).astype(np.float64), -1.0, width)
        hi = np.clip(np.maximum(long_x, short_x).astype(np.float64), -1.0, width)
        left = np.maximum(np.floor(lo + 0.5).astype(np.int64), 0)
        right = np.minimum(np.floor(hi + 0.5).astype(np.int64), width - 1)
    count = np.maximum(right - left + 1, 0)
    y = np.repeat(rows, count)
    x = np.repeat(left, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    return np.repeat(tri, count), np.stack([x, y], axis=1)


def _walks(x0: np.ndarray, y0: np.ndarray, inv_slope: np.ndarray, first_row: np.ndarray, offset: np.ndarray,
           length: np.ndarray, total: int) -> np.ndarray:
    """x on each triangle's edge at `length` scanlines from first_row, written at offset, ..., by adding the
    inverse slope once per scanline in single precision (one float32 addition per step, as a loop over the
    scanlines does; entries no walk covers are left 0)."""
    x = np.zeros(total, np.float32)
    walks = np.flatnonzero(length > 0)
    walks = walks[np.argsort(-length[walks], kind="stable")]  # longest first: the walks still going are a prefix
    with np.errstate(over="ignore", invalid="ignore"):
        x[offset[walks]] = (x0[walks] + (first_row[walks] - y0[walks]) * inv_slope[walks].astype(np.float64)
                            ).astype(np.float32)
    going = np.searchsorted(-length[walks], -np.arange(1, length.max(initial=0)), side="left")
    at = offset[walks]
    for step, n in enumerate(going, start=1):  # one scanline of every walk that is still going
        with np.errstate(over="ignore", invalid="ignore"):
            x[at[:n] + step] = x[at[:n] + step - 1] + inv_slope[walks[:n]]
    return x
