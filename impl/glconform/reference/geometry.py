"""The reference vertex pipeline: transform, lighting, primitive assembly, clipping, viewport and snapping.

Produces primitives in window coordinates with snapped integer x, y (units of 1/2^subpixel_bits pixel) and the
attributes to interpolate. The comparator uses the same geometry (edge positions, line endpoints) to classify
differences, so it lives apart from the rasterizers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..objectmemo import ObjectMemo
from ..scene import Draw, Scene
from ..scene.arrays import vertex_arrays
from .lighting import DEFAULT_READING, Reading, eye_normals, shade

# Guard band: x and y are clipped at GUARD * w (4x the viewport), z at the near and far planes (GL 4.6 section 13.7).
# Clipping x and y at the viewport instead would move endpoints onto the window edge and change which fragments the
# half-open diamond-exit rule drops there; fragments outside the viewport are discarded after rasterization, as
# implementations with a guard band do. The band keeps window coordinates small enough for exact int64 arithmetic.
GUARD = 4.0
W_EPSILON = 1e-12


@dataclass
class Primitives:
    """Primitives of one kind in window space. `vertices` is (n, k, 2) int64 snapped x, y (k = 2 lines, 3 triangles)."""

    vertices: np.ndarray      # (n, k, 2) int64, units of 1/2^bits pixel
    window: np.ndarray        # (n, k, 3) float64 window x, y, z before snapping
    inv_w: np.ndarray         # (n, k) 1/w_clip, for perspective-correct interpolation
    attributes: np.ndarray    # (n, k, m) float64 attributes to interpolate
    flat: np.ndarray          # (n, m) attributes of the provoking vertex
    order: np.ndarray         # (n,) int64 submission order (for blending and "last wins")
    front: np.ndarray         # (n,) bool, facing by window-space signed area (lines: True)
    draw_index: np.ndarray    # (n,) int64 which draw call
    primitive_index: np.ndarray  # (n,) int64 index of the unclipped primitive within its draw call
    # lines clipped at the guard band: row -> the whole snapped segment (ax, ay, bx, by) as Python ints, which the
    # rasterizer uses in the viewport; `vertices` holds its clipped ends rounded to the grid
    exact_ends: dict[int, tuple[int, int, int, int]] = field(default_factory=dict)

    def take(self, index: np.ndarray) -> "Primitives":
        """The primitives at `index`, in that order (exact_ends follow their rows)."""
        index = np.asarray(index, np.int64)
        row = {int(old): new for new, old in enumerate(index.tolist())}
        return Primitives(self.vertices[index], self.window[index], self.inv_w[index], self.attributes[index],
                          self.flat[index], self.order[index], self.front[index], self.draw_index[index],
                          self.primitive_index[index],
                          {row[r]: ends for r, ends in self.exact_ends.items() if r in row})

    @classmethod
    def empty(cls, k: int, m: int) -> "Primitives":
        z = np.zeros
        return cls(z((0, k, 2), np.int64), z((0, k, 3)), z((0, k)), z((0, k, m)), z((0, m)), z(0, np.int64),
                   z(0, bool), z(0, np.int64), z(0, np.int64))


@dataclass
class AttributeLayout:
    """Which slice of the attribute vector holds what (vertex-stage lighting needs front and back colours; fragment
    stage lighting needs the eye-space position, normal and vertex colour)."""

    stage: str  # "colour" or "fragment"
    size: int

    FRONT = slice(0, 4)
    BACK = slice(4, 8)
    EYE = slice(0, 4)
    NORMAL = slice(4, 7)
    COLOR = slice(7, 11)


def attribute_layout(scene: Scene) -> AttributeLayout:
    if scene.lighting is not None and scene.lighting.stage == "fragment" and scene.shade_model == "smooth":
        return AttributeLayout("fragment", 11)
    return AttributeLayout("colour", 8)


# Rows per product in transform: OpenBLAS runs a product of at most 16384 x 4 x 4 on one thread (its threshold,
# 65536 * GEMM_MULTITHREAD_THRESHOLD 4, in M * N * K); threading a larger one costs more than the product itself,
# up to ~100x on a loaded machine
TRANSFORM_ROWS = 1 << 14


def transform(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """(n, 4) points times a 4x4 matrix (points @ matrix.T), in row blocks of equal size, at most TRANSFORM_ROWS.
    Each block is itself a matrix product of at least TRANSFORM_ROWS / 2 rows (never numpy's vector path), and
    OpenBLAS computes each row of a product alone, so the blocks give every row the bits of the single product."""
    n = len(points)
    if n <= TRANSFORM_ROWS:
        return points @ matrix.T
    blocks = -(-n // TRANSFORM_ROWS)
    bounds = np.arange(blocks + 1) * n // blocks
    return np.concatenate([points[a:b] @ matrix.T for a, b in zip(bounds[:-1], bounds[1:])])


def _vertex_attributes(scene: Scene, draws: tuple[Draw, ...], eyes: list[np.ndarray], layout: AttributeLayout,
                       reading: Reading = DEFAULT_READING) -> list[np.ndarray]:
    """Each draw's per-vertex attributes (eyes: its vertices in eye coordinates). Lighting (GL 2.1 2.14.1) acts on
    each vertex alone, under the scene's one lighting state: it is evaluated once over every draw's vertices."""
    if not draws:
        return []
    arrays = [vertex_arrays(draw) for draw in draws]
    counts = [len(eye) for eye in eyes]
    colors = np.concatenate([c if c is not None else np.ones((n, 4)) for (_, c, _), n in zip(arrays, counts)])
    if scene.lighting is None:
        c = np.clip(colors, 0.0, 1.0)  # GL 2.1 section 2.14.8: colours are clamped when lighting is off
        attrs = np.concatenate([c, c], axis=1)
    else:
        mv = np.asarray(scene.modelview, dtype=np.float64)
        # the normals' products stay one per draw (a one-row product takes numpy's vector path: see transform)
        normals = [nor if nor is not None else np.tile([0.0, 0.0, 1.0], (n, 1))
                   for (_, _, nor), n in zip(arrays, counts)]
        n_eye = np.concatenate([eye_normals(scene.lighting, mv, nor) for nor in normals])
        eye = np.concatenate(eyes)
        if layout.stage == "fragment":
            attrs = np.concatenate([eye, n_eye, colors], axis=1)
        else:
            front = sum(shade(scene.lighting, eye, n_eye, colors, back=False, reading=reading))
            back = (sum(shade(scene.lighting, eye, n_eye, colors, back=True, reading=reading))
                    if scene.lighting.two_side else front)
            attrs = np.concatenate([front, back], axis=1)
    return np.split(attrs, np.cumsum(counts)[:-1])


def _assemble(mode: str, n: int) -> np.ndarray:
    """Vertex indices of each primitive, provoking (last) vertex last (GL 4.6 section 10.1, Table 15.x)."""
    i = np.arange(n)
    if mode == "lines":
        return np.stack([i[0:n - 1:2], i[1:n:2]], axis=1)
    if mode == "line_strip":
        return np.stack([i[:-1], i[1:]], axis=1)
    if mode == "line_loop":
        return np.stack([i, np.roll(i, -1)], axis=1)
    if mode == "triangles":
        m = n // 3 * 3
        return i[:m].reshape(-1, 3)
    if mode == "triangle_strip":
        k = np.arange(max(n - 2, 0))
        odd = k % 2 == 1
        # odd triangles swap their first two vertices so every triangle of a strip keeps the strip's orientation
        return np.stack([np.where(odd, k + 1, k), np.where(odd, k, k + 1), k + 2], axis=1)
    if mode == "triangle_fan":
        k = np.arange(max(n - 2, 0))
        return np.stack([np.zeros_like(k), k + 1, k + 2], axis=1)
    raise ValueError(mode)


# Rows p, offsets o: a clip-space point v is inside when p . v - o >= 0.
PLANES = np.array([[0, 0, 1, 1], [0, 0, -1, 1], [1, 0, 0, GUARD], [-1, 0, 0, GUARD], [0, 1, 0, GUARD],
                   [0, -1, 0, GUARD], [0, 0, 0, 1]], dtype=np.float64)
OFFSETS = np.array([0, 0, 0, 0, 0, 0, W_EPSILON])
# Lines are clipped in clip space at the near, far and w planes only; x and y beyond the guard band are clipped
# exactly in window space (_band_clip_lines).
LINE_PLANES = [0, 1, 6]


def _plane_distances(points: np.ndarray) -> np.ndarray:
    """(..., 4) clip-space points -> (..., planes) signed distances."""
    return points @ PLANES.T - OFFSETS


def _clip_polygon(clip: np.ndarray, attrs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland-Hodgman against all planes; attributes are interpolated linearly in clip space (13.7)."""
    pts, att = list(clip), list(attrs)
    for plane, offset in zip(PLANES, OFFSETS):
        if not pts:
            break
        d = [float(plane @ p - offset) for p in pts]
        out_p, out_a = [], []
        for j in range(len(pts)):
            k = (j + 1) % len(pts)
            if d[j] >= 0:
                out_p.append(pts[j])
                out_a.append(att[j])
            if (d[j] >= 0) != (d[k] >= 0):
                # interpolate from the inside end: from the outside one, a far vertex (1e308) cancels to garbage
                i, o = (j, k) if d[j] >= 0 else (k, j)
                t = d[i] / (d[i] - d[o])
                out_p.append(pts[i] + t * (pts[o] - pts[i]))
                out_a.append(att[i] + t * (att[o] - att[i]))
        pts, att = out_p, out_a
    return np.array(pts).reshape(-1, 4), np.array(att).reshape(len(pts), attrs.shape[1])


def _clip_segments(clip: np.ndarray, attrs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Liang-Barsky on (n, 2, 4) segments against the near, far and w planes, vectorized. Returns clipped points,
    attributes and the kept mask."""
    d = _plane_distances(clip)[..., LINE_PLANES]  # (n, 2, planes)
    d0, d1 = d[:, 0], d[:, 1]
    keep = ~np.any((d0 < 0) & (d1 < 0), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = d0 / (d0 - d1)
    t0 = np.max(np.where((d0 < 0) & (d1 >= 0), t, 0.0), axis=1)
    t1 = np.min(np.where((d1 < 0) & (d0 >= 0), t, 1.0), axis=1)
    keep &= t0 <= t1
    ts = np.stack([t0, t1], axis=1)[:, :, None]
    p = clip[:, :1] + ts * (clip[:, 1:] - clip[:, :1])
    a = attrs[:, :1] + ts * (attrs[:, 1:] - attrs[:, :1])
    return p, a, keep


def _to_window(scene: Scene, clip: np.ndarray, subpixel_bits: int, checked: bool = True
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Perspective divide and viewport transform (13.8), then snapping of x, y to the subpixel grid (14.6).
    checked=False leaves coordinates beyond int64 as garbage (the caller redoes them)."""
    inv_w = 1.0 / clip[..., 3]
    ndc = clip[..., :3] * inv_w[..., None]
    window = np.stack([(ndc[..., 0] + 1) * scene.width / 2, (ndc[..., 1] + 1) * scene.height / 2,
                       (ndc[..., 2] + 1) / 2], axis=-1)
    grid = window[..., :2] * (1 << subpixel_bits)
    if not checked:
        grid = np.where(np.abs(grid) < 2.0 ** 62, grid, 0.0)
    snapped = np.rint(grid).astype(np.int64)
    return snapped, window, inv_w


def _snap_exact(scene: Scene, point: np.ndarray, subpixel_bits: int) -> tuple[int, int]:
    """Window x, y of a clip-space point (w > 0) snapped to the grid in rational arithmetic: exact for any float64
    input (1e308 included), where the float path overflows."""
    w = Fraction(float(point[3]))
    return tuple(round((Fraction(float(point[i])) / w + 1) * Fraction(size, 2) * (1 << subpixel_bits))
                 for i, size in ((0, scene.width), (1, scene.height)))


def _box_params(a: tuple[int, int], b: tuple[int, int], box: tuple[int, int, int, int]
                ) -> tuple[Fraction, Fraction] | None:
    """Liang-Barsky in exact rationals: the parameters [t0, t1] of a -> b inside box (x0, y0, x1, y1), or None."""
    t0, t1 = Fraction(0), Fraction(1)
    for axis in (0, 1):
        d = b[axis] - a[axis]
        for edge, sign in ((box[axis], 1), (box[axis + 2], -1)):
            dist, rate = sign * (a[axis] - edge), sign * d  # inside where dist + t * rate >= 0
            if rate == 0:
                if dist < 0:
                    return None
            elif rate > 0:
                t0 = max(t0, Fraction(-dist, rate))
            else:
                t1 = min(t1, Fraction(-dist, rate))
    return (t0, t1) if t0 <= t1 else None


def _band_clip_lines(scene: Scene, clip: np.ndarray, attrs: np.ndarray, snapped: np.ndarray, subpixel_bits: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Clip the segments reaching beyond the guard band (GUARD viewports) exactly, in window space: the endpoints
    are snapped first (in-band ones as the float path snaps them, so strip joints agree), the snapped segment is
    clipped to the band in rationals, and the ends come out as grid points on it, rounded (GL 4.6 section 13.7: a
    clipped endpoint lies on the original segment and the clip boundary). Updates clip, attrs and snapped of the
    far segments in place; returns the kept mask and the exact whole segments (row -> ax, ay, bx, by)."""
    s = 1 << subpixel_bits
    far = (np.abs(clip[..., :2]) > GUARD * clip[..., 3:4]).any(axis=-1)  # (n, 2) endpoint beyond the band
    keep = np.ones(len(clip), bool)
    exact = {}
    box = tuple(int(round((1 + sign * GUARD) * size / 2 * s)) for sign in (-1, 1)
                for size in (scene.width, scene.height))
    for row in np.flatnonzero(far.any(axis=1)):
        if not np.isfinite(clip[row]).all():  # an overflow to infinity already in clip space: no segment is left
            keep[row] = False
            continue
        ends = [_snap_exact(scene, clip[row, k], subpixel_bits) if far[row, k] else
                (int(snapped[row, k, 0]), int(snapped[row, k, 1])) for k in (0, 1)]
        span = _box_params(ends[0], ends[1], box)
        if span is None:
            keep[row] = False
            continue
        exact[row] = (*ends[0], *ends[1])
        w0, w1 = float(clip[row, 0, 3]), float(clip[row, 1, 3])
        points, values = [], []
        for t in span:
            snapped[row, len(points)] = [round(ends[0][i] + t * (ends[1][i] - ends[0][i])) for i in (0, 1)]
            # the window-space parameter t in clip space (w is linear there): u = t w0 / ((1 - t) w1 + t w0)
            u = float(t) * w0 / ((1 - float(t)) * w1 + float(t) * w0)
            points.append(clip[row, 0] + u * (clip[row, 1] - clip[row, 0]))
            values.append(attrs[row, 0] + u * (attrs[row, 1] - attrs[row, 0]))
        clip[row], attrs[row] = points, values
    return keep, exact


def _line_primitives(scene: Scene, parts: list, subpixel_bits: int) -> Primitives:
    """The lines of all draws in window space, clipped at the guard band exactly."""
    clip = np.concatenate([p[0] for p in parts])
    attrs = np.concatenate([p[1] for p in parts])
    with np.errstate(over="ignore", invalid="ignore"):  # far ends overflow here; _band_clip_lines redoes them
        snapped, _, _ = _to_window(scene, clip, subpixel_bits, checked=False)
    keep, exact = _band_clip_lines(scene, clip, attrs, snapped, subpixel_bits)
    with np.errstate(over="ignore", invalid="ignore"):  # segments dropped by the band clip may still overflow
        _, window, inv_w = _to_window(scene, clip, subpixel_bits, checked=False)
    for row in exact:  # window x, y of a band-clipped end: the grid point on the snapped segment
        window[row, :, :2] = snapped[row] / float(1 << subpixel_bits)
    rows = np.flatnonzero(keep)
    renumber = np.cumsum(keep) - 1  # a kept row's index among the kept
    return Primitives(
        vertices=snapped[rows], window=window[rows], inv_w=inv_w[rows], attributes=attrs[rows],
        flat=np.concatenate([p[2] for p in parts])[rows],
        order=np.concatenate([p[3] for p in parts]).astype(np.int64)[rows],
        front=np.ones(len(rows), bool),
        draw_index=np.concatenate([np.full(len(p[0]), p[4], np.int64) for p in parts])[rows],
        primitive_index=np.concatenate([p[5] for p in parts]).astype(np.int64)[rows],
        exact_ends={int(renumber[r]): e for r, e in exact.items()})


def _triangle_primitives(scene: Scene, parts: list, subpixel_bits: int) -> Primitives:
    """The (clipped) triangles of all draws in window space, with their facing."""
    clip = _joined([p[0] for p in parts])
    snapped, window, inv_w = _to_window(scene, clip, subpixel_bits)
    e = snapped.astype(np.float64)
    area = ((e[:, 1, 0] - e[:, 0, 0]) * (e[:, 2, 1] - e[:, 0, 1])
            - (e[:, 2, 0] - e[:, 0, 0]) * (e[:, 1, 1] - e[:, 0, 1]))
    return Primitives(
        vertices=snapped, window=window, inv_w=inv_w,
        attributes=_joined([p[1] for p in parts]),
        flat=_joined([p[2] for p in parts]),
        order=_joined([p[3] for p in parts]).astype(np.int64, copy=False),
        front=area > 0,  # counter-clockwise is front (glFrontFace default), 14.6.1
        draw_index=np.concatenate([np.full(len(p[0]), p[4], np.int64) for p in parts]),
        primitive_index=_joined([p[5] for p in parts]).astype(np.int64, copy=False))


def _gathered(values: np.ndarray, idx: np.ndarray, mode: str) -> np.ndarray:
    """values[idx]; for GL_TRIANGLES, whose indices are 0, 1, 2, 3, ..., a view of values instead of a copy."""
    if mode == "triangles":
        return values[:idx.size].reshape(idx.shape + values.shape[1:])
    return values[idx]


def _joined(arrays: list[np.ndarray]) -> np.ndarray:
    """np.concatenate(arrays), without copying a lone array (a draw's triangles, a scene's one draw)."""
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


# window_primitives' results kept per process while their scene lives, up to this many bytes of arrays: a run
# checks each scene on several backends in one process (run.runner gives them one Scene object per scene), and the
# textbook backends, the comparator and the error model each ask for its primitives.
PRIMITIVES_MEMO_BYTES = 256 << 20
_primitives = ObjectMemo(PRIMITIVES_MEMO_BYTES)


def window_primitives(scene: Scene, subpixel_bits: int = 8, reading: Reading = DEFAULT_READING
                      ) -> tuple[Primitives, Primitives, AttributeLayout]:
    """All lines and all triangles of the scene in window space, in submission order (reading: how lighting takes
    the readings GL 2.1 leaves open). The arrays are shared between callers and read-only."""
    found = _primitives.get(scene, (subpixel_bits, reading))
    if found is not None:
        return found
    found = _window_primitives(scene, subpixel_bits, reading)
    size = 0
    for prims in found[:2]:
        for a in vars(prims).values():
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
                size += a.nbytes
    _primitives.put(scene, (subpixel_bits, reading), found, size)
    return found


def _window_primitives(scene: Scene, subpixel_bits: int, reading: Reading
                       ) -> tuple[Primitives, Primitives, AttributeLayout]:
    layout = attribute_layout(scene)
    proj = np.asarray(scene.projection, dtype=np.float64)
    mv = np.asarray(scene.modelview, dtype=np.float64)
    parts = {2: [], 3: []}
    order = 0
    eyes = [transform(vertex_arrays(draw)[0], mv) for draw in scene.draws]
    for di, (draw, eye, attrs) in enumerate(zip(scene.draws, eyes,
                                                _vertex_attributes(scene, scene.draws, eyes, layout, reading))):
        clip = transform(eye, proj)
        idx = _assemble(draw.mode, len(eye))
        if len(idx) == 0:
            continue
        orders = order + np.arange(len(idx))
        order += len(idx)
        prim_index = np.arange(len(idx))
        flat = attrs[idx[:, -1]]
        if draw.is_line:
            p, a, keep = _clip_segments(clip[idx], attrs[idx])
            parts[2].append((p[keep], a[keep], flat[keep], orders[keep], di, prim_index[keep]))
        else:
            corners, corner_attrs = _gathered(clip, idx, draw.mode), _gathered(attrs, idx, draw.mode)
            inside = np.all(_plane_distances(corners) >= 0, axis=(1, 2))
            kept = slice(None) if inside.all() else inside  # all inside: views, not copies
            tri_c, tri_a, tri_f = [corners[kept]], [corner_attrs[kept]], [flat[kept]]
            tri_o, tri_i = [orders[kept]], [prim_index[kept]]
            for t in np.flatnonzero(~inside):  # only primitives crossing a plane take this path
                poly, pa = _clip_polygon(clip[idx[t]], attrs[idx[t]])
                for j in range(1, len(poly) - 1):  # a fan keeps the polygon's orientation
                    tri_c.append(poly[[0, j, j + 1]][None])
                    tri_a.append(pa[[0, j, j + 1]][None])
                    tri_f.append(flat[t][None])
                    tri_o.append(orders[t:t + 1])
                    tri_i.append(prim_index[t:t + 1])
            parts[3].append((_joined(tri_c), _joined(tri_a), _joined(tri_f), _joined(tri_o), di, _joined(tri_i)))
    lines = _line_primitives(scene, parts[2], subpixel_bits) if parts[2] else Primitives.empty(2, layout.size)
    tris = _triangle_primitives(scene, parts[3], subpixel_bits) if parts[3] else Primitives.empty(3, layout.size)
    return lines, tris, layout
