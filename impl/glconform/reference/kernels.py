"""Compiled (numba) kernels: triangles and lines rasterized, shaded and resolved into the framebuffer in one pass.

They are the renderer's fast path for every scene whose colours are interpolated (not lit per fragment) and whose
lines lie within int64 (none clipped at the guard band). Primitives are drawn in submission order, one fragment at a
time, straight into the image and depth buffer: GL's own sequential model (17.3.4, 17.3.6), which
framebuffer.compose resolves without a sequential scan. The integer arithmetic is that of triangles.py (exact row
spans of the three edge functions, the tie rule) and lines.py (the diamond-exit rule, its perturbation, half-open
ends, wide lines), which stay the readable form, give the comparator its fragment lists and are the independent
computation the tests hold these kernels to. The float operations are renderer.py's, in the same order (numba
without fast-math neither reassociates nor fuses a multiply and an add), so the images are bit-identical.

Compiled on first use and cached on disk (numba's cache: __pycache__ beside this file, or the user's cache directory
where that is read-only), one specialization each: the renderer passes C-contiguous arrays of fixed dtypes. The
helpers take and return scalars only: numba reference-counts every array handed to a function, which per fragment
would cost more than the fragment itself.
"""

from __future__ import annotations

import numba
import numpy as np

from ..scene.model import DEPTH_FUNCS

# error_model="numpy": no divisor here is zero (S, a triangle's area, a segment's den > 0 where used), and no
# ZeroDivisionError checks are compiled in
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
_jit_parallel = numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
_inline = numba.njit(inline="always", error_model="numpy")
DEPTH_TOP = float((1 << 32) - 1)  # framebuffer.DEPTH_BITS fixed point
DEPTH_CODES = {name: code for code, name in enumerate(DEPTH_FUNCS)}
NEVER, LESS, EQUAL, LEQUAL, GREATER, NOTEQUAL, GEQUAL, ALWAYS = range(8)
assert DEPTH_FUNCS == ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")


def threads() -> int:
    """How many bands of rows draw_lines draws at once: numba's threads (NUMBA_NUM_THREADS, the cores by default)."""
    return numba.get_num_threads()


@_inline
def _clip(v, lo, hi):
    """np.clip of a float: min(max(v, lo), hi), NaN kept."""
    if v != v:
        return v
    v = v if v > lo else lo
    return v if v < hi else hi


@_inline
def _unorm8(c):
    """framebuffer.to_unorm8 of one channel."""
    return np.int64(np.floor(_clip(c, 0.0, 1.0) * 255.0 + 0.5))


@_inline
def _to_fixed(depth):
    """framebuffer.to_fixed of one depth."""
    return np.int64(_clip(np.floor(depth * DEPTH_TOP + 0.5), 0.0, DEPTH_TOP))


@_inline
def _passes(func, fixed, stored):
    """The depth test (17.3.4) of a fragment's fixed-point depth against the stored one."""
    if func == LESS:
        return fixed < stored
    if func == LEQUAL:
        return fixed <= stored
    if func == GREATER:
        return fixed > stored
    if func == GEQUAL:
        return fixed >= stored
    if func == EQUAL:
        return fixed == stored
    if func == NOTEQUAL:
        return fixed != stored
    return func == ALWAYS


@_inline
def _blend(stored, value, additive):
    """GL_ONE, GL_ONE clamped (the channels are never negative, so clamping each sum equals clamping the total), or
    the fragment's value."""
    return min(np.int64(stored) + value, 255) if additive else value


@_inline
def _ceil_div(a, b):
    return -((-a) // b)


@_inline
def _normalized(w0, w1, w2, i0, i1, i2, perspective):
    """renderer._interpolate's vertex weights: barycentrics times 1/w (perspective) or as they are, over their sum
    (left to right, as numpy sums a row); w2 = i2 = 0 for lines (adding 0.0 changes no sum of weights >= 0)."""
    if perspective:
        w0, w1, w2 = w0 * i0, w1 * i1, w2 * i2
    total = (w0 + w1) + w2
    return w0 / total, w1 / total, w2 / total


@_inline
def _triangle_setup(vertices, p, s, width, height, top_left, edges):
    """triangles.triangle_fragments' integers of triangle p: its edge functions into edges ((3, 4): per edge,
    opposite vertex e, of the counter-clockwise triangle, f at the bounding box's first centre, x step, y step,
    need) and (x0, y0, rows, nx, area, cw): the clamped box's first pixel, its rows and columns (either may be <= 0),
    twice the area (0: no fragments), whether the triangle was clockwise."""
    h = s // 2
    ax, ay = vertices[p, 0, 0], vertices[p, 0, 1]
    bx, by = vertices[p, 1, 0], vertices[p, 1, 1]
    cx, cy = vertices[p, 2, 0], vertices[p, 2, 1]
    area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
    cw = area < 0
    if cw:  # orient counter-clockwise
        bx, by, cx, cy = cx, cy, bx, by
    area = abs(area)
    x0 = max(_ceil_div(min(ax, bx, cx) - h, s), 0)
    x1 = min((max(ax, bx, cx) - h) // s, width - 1)
    y0 = max(_ceil_div(min(ay, by, cy) - h, s), 0)
    y1 = min((max(ay, by, cy) - h) // s, height - 1)
    for e in range(3):
        if e == 0:
            px, py, qx, qy = bx, by, cx, cy
        elif e == 1:
            px, py, qx, qy = cx, cy, ax, ay
        else:
            px, py, qx, qy = ax, ay, bx, by
        dx, dy = qx - px, qy - py
        edges[e, 0] = dx * ((y0 * s + h) - py) - dy * ((x0 * s + h) - px)
        edges[e, 1] = -dy * s
        edges[e, 2] = dx * s
        owned = dy < 0 or (dy == 0 and (dx < 0 if top_left else dx > 0))  # triangles._owned
        edges[e, 3] = 0 if owned else 1
    return x0, y0, y1 - y0 + 1, x1 - x0 + 1, area, cw


@_inline
def _row_span(edges, frow, j, nx):
    """triangles._inside_fragments: the accepted i of row j, [lo, hi], solved from f0 + j*sy + i*sx >= need; frow
    ((3,)) receives each edge's f at the row's first pixel."""
    lo, hi = np.int64(0), nx - 1
    for e in range(3):
        frow[e] = edges[e, 0] + j * edges[e, 2]
        c = edges[e, 3] - frow[e]  # i * step >= c
        st = edges[e, 1]
        if st > 0:
            lo = max(lo, _ceil_div(c, st))
        elif st < 0:
            hi = min(hi, c // st)
        elif c > 0:
            hi = -1
    return lo, hi


@_jit
def draw_triangles(vertices, z, inv_w, attrs, flat, front, sequence, bits, top_left, perspective, smooth,
                   depth_test, depth_func, additive, image, zbuf):
    """Triangles sequence[0], sequence[1], ... of (n, 3, 2) snapped vertices into image ((H, W, 4) uint8) and zbuf
    ((H, W) int64 fixed-point depths): triangles.triangle_fragments' exact row spans, renderer._render_rows'
    colours and depths, framebuffer.compose's depth test and blending."""
    s = np.int64(1) << bits
    height, width = image.shape[0], image.shape[1]
    edges = np.empty((3, 4), np.int64)
    frow = np.empty(3, np.int64)
    colour = np.empty((3, 4))
    for q in range(len(sequence)):
        p = sequence[q]
        x0, y0, rows, nx, area, cw = _triangle_setup(vertices, p, s, width, height, top_left, edges)
        if area == 0:
            continue
        side = 0 if front[p] else 4  # AttributeLayout.FRONT or BACK
        for k in range(3):
            for c in range(4):
                colour[k, c] = attrs[p, k, side + c] if smooth else _unorm8(flat[p, side + c])
        for j in range(rows):
            lo, hi = _row_span(edges, frow, j, nx)
            y = y0 + j
            for i in range(lo, hi + 1):
                x = x0 + i
                w0 = (frow[0] + i * edges[0, 1]) / area
                w1 = (frow[1] + i * edges[1, 1]) / area
                w2 = (frow[2] + i * edges[2, 1]) / area
                if cw:  # weights follow the caller's vertex order
                    w1, w2 = w2, w1
                if depth_test:  # linear in window space, summed in numpy's einsum order for three terms
                    fixed = _to_fixed((w0 * z[p, 0] + w2 * z[p, 2]) + w1 * z[p, 1])
                    if not _passes(depth_func, fixed, zbuf[y, x]):
                        continue
                    zbuf[y, x] = fixed
                q0, q1, q2 = _normalized(w0, w1, w2, inv_w[p, 0], inv_w[p, 1], inv_w[p, 2], perspective)
                for c in range(4):
                    value = _unorm8((colour[0, c] * q0 + colour[1, c] * q1) + colour[2, c] * q2) if smooth \
                        else np.int64(colour[0, c])
                    image[y, x, c] = _blend(image[y, x, c], value, additive)


COUNT, LIST, MARK = range(3)  # what _walk_fragments does with each fragment


@_jit
def triangle_footprint(vertices, subset, bits, width, height, top_left, mask):
    """Set mask ((H * W,) bool) at every fragment of triangles subset[0], subset[1], ... (triangle_fragments'
    pixels, without listing them)."""
    none = np.empty((0, 2), np.int64)
    nowhere = np.zeros(height + 1, np.int64)
    _walk_fragments(vertices, subset, bits, width, height, top_left, nowhere, none[:, 0], True, MARK, none[:, 0],
                    none, none, mask)


@_jit
def triangle_fragment_edges(vertices, subset, bits, width, height, top_left, wanted, every):
    """The fragments of triangles subset[0], subset[1], ... in triangle_fragments' order (triangle by triangle, rows
    up, x increasing), only those at the pixels wanted (sorted flat pixel ids) unless `every`: (position in subset,
    x, y, (k, 3) edge functions of the counter-clockwise triangle). Two walks: count, then fill; each row span
    visits only its wanted pixels (the wanted x of each row, found by bisection), so the cost follows the rows and
    the pixels asked, not the triangles' area."""
    row_start = np.zeros(height + 1, np.int64)  # wanted[row_start[y]:row_start[y + 1]] lie in row y
    wanted_x = np.empty(0 if every else len(wanted), np.int64)
    if not every:
        for k in range(len(wanted)):
            if (k and wanted[k] <= wanted[k - 1]) or not 0 <= wanted[k] < width * height:
                raise ValueError("wanted pixel ids must be sorted, distinct and in the viewport")
            row_start[wanted[k] // width + 1] += 1
            wanted_x[k] = wanted[k] % width
        for y in range(height):
            row_start[y + 1] += row_start[y]
    none = np.empty((0, 2), np.int64)
    count = _walk_fragments(vertices, subset, bits, width, height, top_left, row_start, wanted_x, every, COUNT,
                            none[:, 0], none, none, np.zeros(0, np.bool_))
    index = np.empty(count, np.int64)
    xy = np.empty((count, 2), np.int64)
    values = np.empty((count, 3), np.int64)
    _walk_fragments(vertices, subset, bits, width, height, top_left, row_start, wanted_x, every, LIST, index, xy,
                    values, np.zeros(0, np.bool_))
    return index, xy, values


@numba.njit(error_model="numpy", nogil=True)
def _walk_fragments(vertices, subset, bits, width, height, top_left, row_start, wanted_x, every, mode, index, xy,
                    values, mask):
    """The walk of triangle_fragment_edges and triangle_footprint: the number of fragments (COUNT), written into
    index, xy, values (LIST) or set in mask (MARK); unless `every`, only at the wanted x of each row
    (wanted_x[row_start[y]:row_start[y + 1]], increasing)."""
    s = np.int64(1) << bits
    edges = np.empty((3, 4), np.int64)
    frow = np.empty(3, np.int64)
    k = 0
    for q in range(len(subset)):
        x0, y0, rows, nx, area, _ = _triangle_setup(vertices, subset[q], s, width, height, top_left, edges)
        if area == 0:
            continue
        for j in range(rows):
            lo, hi = _row_span(edges, frow, j, nx)
            if lo > hi:
                continue
            if every and mode == COUNT:
                k += hi - lo + 1
                continue
            y = y0 + j
            row = wanted_x[row_start[y]:row_start[y + 1]]
            if every:
                first, last = x0 + lo, x0 + hi + 1  # every x of the span
            else:
                first = np.searchsorted(row, x0 + lo)
                last = np.searchsorted(row, x0 + hi, side="right")
            for a in range(first, last):
                x = a if every else row[a]
                if mode == MARK:
                    mask[y * width + x] = True
                elif mode == LIST:
                    index[k] = q
                    xy[k, 0], xy[k, 1] = x, y
                    for e in range(3):
                        values[k, e] = frow[e] + (x - x0) * edges[e, 1]
                k += 1
    return k


@_inline
def _endpoint_diamond(px, py, s):
    """lines._endpoint_diamond of one point: (x, y, whether its perturbed point lies in that open diamond)."""
    h = s // 2
    cx, cy = _ceil_div(px, s) - 1, _ceil_div(py, s) - 1
    u, v = px - (cx * s + h), py - (cy * s + h)
    l1 = abs(u) + abs(v)
    return cx, cy, l1 < h or (l1 == h and u > 0)


@_inline
def _segment_setup(ax, ay, bx, by, s):
    """lines.diamond_exit_fragments' per-segment integers: (count, x_major, col0, cdir, n0, nstep, den, up)."""
    h = s // 2
    x_major = abs(bx - ax) >= abs(by - ay)
    am, an, dm, dn = (ax, ay, bx - ax, by - ay) if x_major else (ay, ax, by - ay, bx - ax)
    lo, hi = min(am, am + dm), max(am, am + dm)
    c_lo = _ceil_div(lo - h, s)
    c_hi = _ceil_div(hi - h, s) - 1
    col0, cdir = (c_lo, 1) if dm > 0 else (c_hi, -1)
    sign = -1 if dm < 0 else 1
    return (max(c_hi - c_lo + 1, 0), x_major, col0, cdir, (an * dm + dn * (col0 * s + h - am)) * sign,
            dn * cdir * s * sign, dm * sign * s, x_major and dn * dm > 0)


@_inline
def _column_fragment(col0, cdir, n0, nstep, den, up, step, x_major):
    """Column fragment `step` of a segment: the diamond the line crosses at that column's centre, where the minor
    coordinate is num / den; on an exact corner the perturbation moves the line up for a positive x-major slope,
    down otherwise."""
    col = col0 + cdir * step
    num = n0 + nstep * step
    q = num // den
    row = q - 1 if (num - q * den == 0 and not up) else q
    return (col, row) if x_major else (row, col)


@_jit
def line_fragment_list(vertices, bits, line_width):
    """lines.wide_line_fragments of (n, 2, 2) snapped vertices (all within int64): (segment, (k, 2) x y) of every
    fragment, in the viewport or not, each segment's in order from a to b (those of one step: w along the minor
    axis). Two walks of _line_steps: count, then fill."""
    count = _line_steps(vertices, bits, line_width, np.empty(0, np.int64), np.empty((0, 2), np.int64))
    seg = np.empty(count, np.int64)
    xy = np.empty((count, 2), np.int64)
    _line_steps(vertices, bits, line_width, seg, xy)
    return seg, xy


@numba.njit(error_model="numpy", nogil=True)
def _line_steps(vertices, bits, line_width, seg, xy):
    """The fragments of line_fragment_list: their number, written into seg and xy where those have room."""
    s = np.int64(1) << bits
    fill = len(seg) > 0
    k = 0
    for p in range(len(vertices)):
        ax, ay, bx, by = vertices[p, 0, 0], vertices[p, 0, 1], vertices[p, 1, 0], vertices[p, 1, 1]
        x_major, col0, cdir, n0, nstep, den, up, sx, sy, extra, last = _line_walk(ax, ay, bx, by, s,
                                                                                          line_width)
        if not fill:
            k += (last + extra) * line_width
            continue
        for m in range(last + extra):
            fx, fy = (sx, sy) if m < extra else _column_fragment(col0, cdir, n0, nstep, den, up, m - extra, x_major)
            for w in range(line_width):
                seg[k] = p
                xy[k, 0], xy[k, 1] = (fx, fy + w) if x_major else (fx + w, fy)
                k += 1
    return k


@_inline
def _line_walk(ax, ay, bx, by, s, line_width):
    """One segment's steps (lines.diamond_exit_fragments of the segment moved by -(w - 1)/2 along its minor axis,
    lines.wide_line_fragments): (x_major, col0, cdir, n0, nstep, den, up, start x, start y, 1 where the diamond
    holding p_a comes first, column fragments taken), the column fragments those of _column_fragment."""
    shift = (line_width - 1) * s // 2
    if abs(bx - ax) >= abs(by - ay):
        ay, by = ay - shift, by - shift
    else:
        ax, bx = ax - shift, bx - shift
    count, x_major, col0, cdir, n0, nstep, den, up = _segment_setup(ax, ay, bx, by, s)
    sx, sy, start_in = _endpoint_diamond(ax, ay, s)
    ex, ey, end_in = _endpoint_diamond(bx, by, s)
    same_start = drop_last = False
    if count > 0:
        fx, fy = _column_fragment(col0, cdir, n0, nstep, den, up, 0, x_major)
        same_start = fx == sx and fy == sy
        fx, fy = _column_fragment(col0, cdir, n0, nstep, den, up, count - 1, x_major)
        drop_last = end_in and fx == ex and fy == ey
    # the diamond holding p_a comes first unless it is a column fragment or p_b's (half-open)
    extra = 1 if start_in and not same_start and not (end_in and sx == ex and sy == ey) else 0
    return x_major, col0, cdir, n0, nstep, den, up, sx, sy, extra, count - (1 if drop_last else 0)


@_jit_parallel
def draw_lines(vertices, z, inv_w, attrs, flat, sequence, bits, line_width, reverse, perspective, smooth,
               depth_test, depth_func, additive, image, zbuf, bands):
    """Lines sequence[0], ... of (n, 2, 2) snapped vertices (all within int64: none clipped at the guard band) by
    the diamond-exit rule, line_width fragments wide, into image and zbuf: `bands` bands of rows at once, each
    drawing every line's fragments within its rows in submission order (the pixels of a band are its own)."""
    height = image.shape[0]
    for band in numba.prange(bands):
        _draw_lines_band(vertices, z, inv_w, attrs, flat, sequence, bits, line_width, reverse, perspective, smooth,
                         depth_test, depth_func, additive, image, zbuf, height * band // bands,
                         height * (band + 1) // bands)


@numba.njit(error_model="numpy", nogil=True)
def _draw_lines_band(vertices, z, inv_w, attrs, flat, sequence, bits, line_width, reverse, perspective, smooth,
                     depth_test, depth_func, additive, image, zbuf, y_lo, y_hi):
    """draw_lines within rows [y_lo, y_hi): each segment's fragments in lines.py's order (the diamond holding p_a,
    unless it is a column fragment or p_b's, then the column fragments, less the last one when it holds p_b:
    half-open), colours and depths from t at each fragment centre (renderer.line_fragments)."""
    s = np.int64(1) << bits
    sf = float(s)
    width = image.shape[1]
    colour = np.empty((2, 4))
    for q in range(len(sequence)):
        p = sequence[q]
        ax, ay, bx, by = vertices[p, 0, 0], vertices[p, 0, 1], vertices[p, 1, 0], vertices[p, 1, 1]
        # a segment's fragments lie within a pixel of its ends' rows (wide ones up to line_width more): skip it
        # where that misses the band
        if (max(ay, by) // s + 2 < y_lo - line_width) or (min(ay, by) // s - 2 >= y_hi + line_width):
            continue
        pa0, pa1 = ax / sf, ay / sf
        d0, d1 = (bx - ax) / sf, (by - ay) / sf
        length2 = max(d0 * d0 + d1 * d1, 1e-30)
        x_major, col0, cdir, n0, nstep, den, up, sx, sy, extra, last = _line_walk(ax, ay, bx, by, s,
                                                                                          line_width)
        for k in range(2):
            for c in range(4):
                colour[k, c] = attrs[p, k, c] if smooth else _unorm8(flat[p, c])
        for m in range(last + extra):
            fx, fy = (sx, sy) if m < extra else _column_fragment(col0, cdir, n0, nstep, den, up, m - extra, x_major)
            for k in range(line_width):  # lines.wide_line_fragments: w fragments along the minor axis
                x, y = (fx, fy + k) if x_major else (fx + k, fy)
                if x < 0 or x >= width or y < y_lo or y >= y_hi:
                    continue
                t = (x + 0.5 - pa0) * d0
                t = _clip((t + (y + 0.5 - pa1) * d1) / length2, 0.0, 1.0)
                w0, w1 = (t, 1 - t) if reverse else (1 - t, t)
                if depth_test:
                    fixed = _to_fixed(w0 * z[p, 0] + w1 * z[p, 1])
                    if not _passes(depth_func, fixed, zbuf[y, x]):
                        continue
                    zbuf[y, x] = fixed
                q0, q1, _ = _normalized(w0, w1, 0.0, inv_w[p, 0], inv_w[p, 1], 0.0, perspective)
                for c in range(4):
                    value = _unorm8(colour[0, c] * q0 + colour[1, c] * q1) if smooth else np.int64(colour[0, c])
                    image[y, x, c] = _blend(image[y, x, c], value, additive)
