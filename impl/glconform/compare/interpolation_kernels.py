"""The error model's per-fragment interpolation, compiled (numba): each kernel gives exactly what the numpy
expressions of compare.error_model it replaces give (the same float operations in the same order), without
gathering a (fragments, vertices, columns) copy of the vertex table first.

- interpolate: perspective-correct interpolation (14.6.1 eq. 14.9) of some columns of a per-vertex table;
- shifted_difference: |c(centre + step) - c(centre)| of the nominal colour, one pixel over in x or y (the
  interpolation term's gradient);
- widened_rgba8: the fragments' intervals widened by the error terms, in RGBA8 (error_model._widen), with
  interval_terms, the two terms that vary per fragment, one channel at a time (also for the report's terms).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _perspective(weights, inv_w, p, wv):
    # wv = weights * inv_w[p] / their sum (error_model._interpolate's order: the products, their sum, each divided)
    total = 0.0
    for v in range(len(wv)):
        wv[v] = weights[v] * inv_w[p, v]
        total += wv[v]
    for v in range(len(wv)):
        wv[v] = wv[v] / total


@njit(cache=True)
def interpolate(inv_w, table, index, weights, columns):
    """(n, len(columns)): table[index[i]] ((k, m) per primitive) weighted by weights[i] * inv_w[index[i]],
    normalized, at the given columns (error_model._interpolate: w / sum(w), then the sum over the k vertices in
    order)."""
    n, k = weights.shape
    out = np.empty((n, len(columns)))
    wv = np.empty(k)
    for i in range(n):
        p = index[i]
        _perspective(weights[i], inv_w, p, wv)
        for j in range(len(columns)):
            c = columns[j]
            acc = wv[0] * table[p, 0, c]
            for v in range(1, k):
                acc += wv[v] * table[p, v, c]
            out[i, j] = acc
    return out


@njit(cache=True)
def _barycentric(ax, ay, bx, by, cx, cy, px, py, out):
    # error_model._barycentric for one point: l0, l1 from the cross products over the area, l2 = 1 - l0 - l1
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    l0 = ((bx - px) * (cy - py) - (by - py) * (cx - px)) / area
    l1 = ((cx - px) * (ay - py) - (cy - py) * (ax - px)) / area
    out[0] = l0
    out[1] = l1
    out[2] = 1.0 - l0 - l1


@njit(cache=True)
def shifted_difference(vertices, scale, inv_w, table, index, x, y, back, nominal, step_x, step_y, total):
    """total += |nan_to_num(c(centre + step) - nominal)| per fragment: c interpolated (as `interpolate`, at every
    column of table: front then back nominal colours, 4 each) at the window barycentrics of the pixel centre
    (x + 1/2, y + 1/2) moved by (step_x, step_y) in triangle vertices[index[i]] / scale; back[i]: the fragment
    shows the back colours."""
    n = len(index)
    w = np.empty(3)
    wv = np.empty(3)
    big = np.finfo(np.float64).max
    for i in range(n):
        p = index[i]
        px, py = x[i] + 0.5 + step_x, y[i] + 0.5 + step_y
        _barycentric(vertices[p, 0, 0] / scale, vertices[p, 0, 1] / scale, vertices[p, 1, 0] / scale,
                     vertices[p, 1, 1] / scale, vertices[p, 2, 0] / scale, vertices[p, 2, 1] / scale, px, py, w)
        _perspective(w, inv_w, p, wv)
        first = 4 if back[i] else 0
        for j in range(4):
            c = first + j
            value = (wv[0] * table[p, 0, c] + wv[1] * table[p, 1, c]) + wv[2] * table[p, 2, c]
            d = value - nominal[i, j]
            if math.isnan(d):
                d = 0.0
            elif math.isinf(d):
                d = big
            total[i, j] += abs(d)


@njit(cache=True)
def interval_terms(gradient, nominal, position_px, size, barycentric_error):
    """(interpolation, barycentric) error of one fragment channel, added on each side of its interval: the position
    uncertainty times the gradient, and the relative barycentric error of the colour and its change across the
    viewport (size pixels)."""
    return position_px * gradient, barycentric_error * (abs(nominal) + gradient * size)


INT64_MIN = np.iinfo(np.int64).min


@njit(cache=True, inline="always")
def _unit_rgba8(value, half):
    # np.floor(np.clip(value, 0, 1) * 255 + half).astype(np.int64), NaN to int64's minimum as numpy's cast gives
    if math.isnan(value):
        return INT64_MIN
    return np.int64(math.floor(min(max(value, 0.0), 1.0) * 255.0 + half))


@njit(cache=True)
def widened_rgba8(lo, hi, nominal, gradient, position_px, size, barycentric_error, fixed):
    """(lo8, hi8): [lo - terms, hi + terms] per fragment and channel ((k, 4) colour units), the terms being
    interval_terms and `fixed`, clipped to [0, 1] and in RGBA8, lo truncated (an implementation may truncate) and
    hi rounded (or round to nearest)."""
    k, channels = lo.shape
    lo8 = np.empty((k, channels), np.int64)
    hi8 = np.empty((k, channels), np.int64)
    for i in range(k):
        for j in range(channels):
            interp, bary = interval_terms(gradient[i, j], nominal[i, j], position_px, size, barycentric_error)
            lo8[i, j] = _unit_rgba8(lo[i, j] - interp - bary - fixed, 0.0)
            hi8[i, j] = _unit_rgba8(hi[i, j] + interp + bary + fixed, 0.5)
    return lo8, hi8
