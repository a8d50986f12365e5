"""The reference renderer: scene -> RGBA8 image, spec-exact (see the package docstring for the rules)."""

from __future__ import annotations

import numpy as np

from ..scene import Scene
from .framebuffer import cleared_rgba8, compose, to_fixed, to_unorm8
from .geometry import AttributeLayout, Primitives, window_primitives
from .lighting import DEFAULT_READING, Reading, shade
from .lines import line_width_px, segment_fragments
from .triangles import TIE_RULES, triangle_fragments

DEFAULT_SUBPIXEL_BITS = 8
# How attributes are interpolated: GL's rule (perspective-correct, 14.6.1 eq. 14.9, and t from p_a on lines, 14.5.1),
# or one of the mistakes the comparator tests as a cause (compare.causes): barycentrics in window space without the
# 1/w weighting, or a line's t measured from its other end.
INTERPOLATIONS = ("perspective", "window-linear", "lines-reversed")


def _interpolate(prims: Primitives, index: np.ndarray, weights: np.ndarray, columns: slice = slice(None),
                 perspective: bool = True) -> np.ndarray:
    """Perspective-correct interpolation (14.6.1 eq. 14.9) of the attribute columns; weights are window-space
    barycentrics (used as they are when not perspective)."""
    wv = weights * prims.inv_w[index] if perspective else weights.copy()
    wv /= wv.sum(axis=1, keepdims=True)
    out = None
    for k in range(prims.attributes.shape[1]):
        # one contiguous (primitives, columns) table per vertex: gathering from it is what dominates
        term = np.ascontiguousarray(prims.attributes[:, k, columns])[index]
        term *= wv[:, k:k + 1]
        out = term if out is None else np.add(out, term, out=out)
    return out


def _fragment_colors(scene: Scene, prims: Primitives, layout: AttributeLayout, index: np.ndarray,
                     weights: np.ndarray, reading: Reading, perspective: bool = True) -> np.ndarray:
    front = prims.front[index]
    if layout.stage == "fragment" and scene.shade_model == "smooth":
        attrs = _interpolate(prims, index, weights, perspective=perspective)
        color = np.empty((len(index), 4))
        for back in (False, True):
            sel = front == (not back) if scene.lighting.two_side else np.full(len(index), not back)
            if sel.any():
                p, s = shade(scene.lighting, attrs[sel, layout.EYE], attrs[sel, layout.NORMAL],
                             attrs[sel, layout.COLOR], back=back, stage_normalize=True,
                             reading=reading)
                color[sel] = p + s
        return color

    def colours(side: slice) -> np.ndarray:
        if scene.shade_model == "flat":
            return prims.flat[index, side]
        return _interpolate(prims, index, weights, side, perspective)
    # interpolate only the side(s) the fragments show (lines and front faces need no back colour)
    if front.all():
        return colours(layout.FRONT)
    if not front.any():
        return colours(layout.BACK)
    return np.where(front[:, None], colours(layout.FRONT), colours(layout.BACK))


COLOR_CHUNK = 1 << 18  # fragments coloured at a time: keeps the float temporaries in cache


def _fragment_rgba8(scene: Scene, prims: Primitives, layout: AttributeLayout, index: np.ndarray,
                    weights: np.ndarray, reading: Reading, perspective: bool = True) -> np.ndarray:
    """_fragment_colors as int32 RGBA8, a chunk of fragments at a time (every step is per fragment, so the values
    are those of one pass; only the working set shrinks)."""
    out = np.empty((len(index), 4), np.int32)
    for i in range(0, len(index), COLOR_CHUNK):
        part = slice(i, i + COLOR_CHUNK)
        out[part] = to_unorm8(_fragment_colors(scene, prims, layout, index[part], weights[part], reading,
                                               perspective))
    return out


def line_fragments(scene, lines: Primitives, subpixel_bits):
    """Diamond-exit (or wide-line) fragments of the lines inside the viewport: (segment, (k, 2) x y, (k, 2) weights)."""
    width = line_width_px(scene.line_width)
    seg, xy = segment_fragments(lines.vertices, lines.exact_ends, width, subpixel_bits, (scene.width, scene.height))
    return line_fragment_weights(scene, lines, subpixel_bits, seg, xy)


def line_fragment_weights(scene, lines: Primitives, subpixel_bits, seg: np.ndarray, xy: np.ndarray):
    """The fragments (segment seg, (k, 2) x y) of the lines inside the viewport with their (k, 2) weights."""
    # t = ((p_r - p_a) . (p_b - p_a)) / |p_b - p_a|^2 at the fragment centre (14.5.1 eq. 14.5), from per-segment
    # values gathered per fragment (the same float operations in the same order), a chunk of fragments at a time
    s = float(1 << subpixel_bits)
    pa = lines.vertices[:, 0] / s
    d = (lines.vertices[:, 1] - lines.vertices[:, 0]) / s
    length2 = np.maximum((d * d).sum(axis=1), 1e-30)
    parts = []
    for i in range(0, len(seg), COLOR_CHUNK):
        cs, cxy = seg[i:i + COLOR_CHUNK], xy[i:i + COLOR_CHUNK]
        x, y = cxy[:, 0], cxy[:, 1]
        inside = np.flatnonzero((x >= 0) & (x < scene.width) & (y >= 0) & (y < scene.height))
        cs, cxy = cs[inside], cxy[inside]
        t = (cxy[:, 0] + 0.5 - pa[cs, 0]) * d[cs, 0]
        t += (cxy[:, 1] + 0.5 - pa[cs, 1]) * d[cs, 1]
        t /= length2[cs]
        np.clip(t, 0.0, 1.0, out=t)
        parts.append((cs, cxy, t))
    if not parts:
        return seg[:0], xy[:0], np.zeros((0, 2))
    seg, xy, t = (np.concatenate(p) for p in zip(*parts))
    weights = np.empty((len(t), 2))
    weights[:, 0] = 1 - t
    weights[:, 1] = t
    return seg, xy, weights


BAND_PIXELS = 1 << 20  # pixels per band of a large viewport: bounds the fragment buffers (README, Reliability)


def render(scene: Scene, subpixel_bits: int = DEFAULT_SUBPIXEL_BITS, tie_rule: str = "top-left",
           reading: Reading = DEFAULT_READING, interpolation: str = "perspective") -> np.ndarray:
    """Render a scene to (height, width, 4) uint8 with row 0 the bottom row (reading: reference.lighting.Reading;
    interpolation: GL's ("perspective") or one of the other INTERPOLATIONS, for cause detection).

    Scenes with interpolated colours and lines within int64 are drawn by the compiled kernels (reference.kernels),
    fragment by fragment into the framebuffer. The others (lighting per fragment, lines clipped at the guard band)
    take the fragment lists of triangles.py and lines.py: depth test and blending act per pixel (GL 4.6 chapter
    17), so a viewport larger than BAND_PIXELS is drawn as bands of whole rows, one after the other, each with only
    its own fragments in memory; the same images."""
    return _render(scene, subpixel_bits, tie_rule, reading, interpolation, compiled=True)


def render_by_fragments(scene: Scene, subpixel_bits: int = DEFAULT_SUBPIXEL_BITS, tie_rule: str = "top-left",
                        reading: Reading = DEFAULT_READING, interpolation: str = "perspective") -> np.ndarray:
    """render() from the fragment lists alone, never by the kernels: what the tests hold the kernels to."""
    return _render(scene, subpixel_bits, tie_rule, reading, interpolation, compiled=False)


def _render(scene: Scene, subpixel_bits: int, tie_rule: str, reading: Reading, interpolation: str,
            compiled: bool) -> np.ndarray:
    if tie_rule not in TIE_RULES:
        raise ValueError(f"tie_rule {tie_rule!r}; allowed values: {', '.join(TIE_RULES)}")
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation {interpolation!r}; allowed values: {', '.join(INTERPOLATIONS)}")
    lines, tris, layout = window_primitives(scene, subpixel_bits, reading)
    if compiled and not (layout.stage == "fragment" and scene.shade_model == "smooth") and not lines.exact_ends:
        return _render_compiled(scene, lines, tris, subpixel_bits, tie_rule, interpolation)
    fragments = line_fragments(scene, lines, subpixel_bits)
    band = max(1, BAND_PIXELS // scene.width)
    return np.concatenate([_render_rows(scene, lines, tris, layout, fragments, subpixel_bits, tie_rule, reading,
                                        interpolation, (y, min(y + band, scene.height)))
                           for y in range(0, scene.height, band)], axis=0)


def _render_compiled(scene: Scene, lines: Primitives, tris: Primitives, subpixel_bits: int, tie_rule: str,
                     interpolation: str) -> np.ndarray:
    """render() by the compiled kernels: the primitives in submission order (lines and triangles in runs of one
    kind; the triangles of one clipped polygon share its order and keep their fan order)."""
    from . import kernels  # imported on first use: importing numba takes ~0.7 s
    image = cleared_rgba8(scene.width, scene.height, scene.clear_color)
    zbuf = np.full((scene.height, scene.width) if scene.depth_test else (1, 1),
                   int(to_fixed(np.float64(scene.clear_depth))), np.int64)
    state = (bool(scene.depth_test), kernels.DEPTH_CODES[scene.depth_func], scene.blend == "additive", image, zbuf)
    perspective, smooth = interpolation != "window-linear", scene.shade_model == "smooth"
    width = line_width_px(scene.line_width)
    kind = np.concatenate([np.zeros(len(lines.order), np.int8), np.ones(len(tris.order), np.int8)])
    by_order = np.argsort(np.concatenate([lines.order, tris.order]), kind="stable")
    index = np.concatenate([np.arange(len(lines.order)), np.arange(len(tris.order))])[by_order]
    kind = kind[by_order]
    cuts = np.flatnonzero(np.diff(kind)) + 1
    arrays = (_kernel_arrays(lines), _kernel_arrays(tris) + (np.ascontiguousarray(tris.front, bool),))
    for run_kind, run in zip(kind[np.concatenate([[0], cuts])] if len(kind) else [], np.split(index, cuts)):
        run = np.ascontiguousarray(run, np.int64)
        if run_kind:
            kernels.draw_triangles(*arrays[1], run, subpixel_bits, tie_rule == "top-left", perspective, smooth,
                                   *state)
        else:
            kernels.draw_lines(*arrays[0], run, subpixel_bits, width, interpolation == "lines-reversed",
                               perspective, smooth, *state, kernels.threads())
    return image


def _kernel_arrays(prims: Primitives) -> tuple[np.ndarray, ...]:
    """What the kernels read of a Primitives, C-contiguous in fixed dtypes (one compiled specialization each)."""
    return (np.ascontiguousarray(prims.vertices, np.int64), np.ascontiguousarray(prims.window[..., 2], np.float64),
            np.ascontiguousarray(prims.inv_w, np.float64), np.ascontiguousarray(prims.attributes, np.float64),
            np.ascontiguousarray(prims.flat, np.float64))


def _render_rows(scene: Scene, lines: Primitives, tris: Primitives, layout: AttributeLayout, fragments,
                 subpixel_bits: int, tie_rule: str, reading: Reading, interpolation: str,
                 rows: tuple[int, int]) -> np.ndarray:
    """Window rows [rows[0], rows[1]) of the image."""
    seg, xy, weights = fragments
    in_band = (xy[:, 1] >= rows[0]) & (xy[:, 1] < rows[1])
    height = rows[1] - rows[0]
    pixel, depth, color, order = [], [], [], []
    for prims, (index, xy, weights) in (
            (lines, (seg[in_band], xy[in_band], weights[in_band])),
            (tris, triangle_fragments(tris.vertices, subpixel_bits, scene.width, scene.height, tie_rule, rows))):
        if len(index) == 0:
            continue
        if interpolation == "lines-reversed" and prims is lines:
            weights = weights[:, ::-1]
        pixel.append((xy[:, 1] - rows[0]) * scene.width + xy[:, 0])
        if scene.depth_test:  # (compose reads depths only for the depth test)
            depth.append(np.einsum("nk,nk->n", weights, prims.window[index, :, 2]))  # linear in window space
        color.append(_fragment_rgba8(scene, prims, layout, index, weights, reading, interpolation != "window-linear"))
        order.append(prims.order[index])
    if not pixel:
        return compose(scene.width, height, scene.clear_color, np.zeros(0, np.int64), np.zeros(0),
                       np.zeros((0, 4), np.int64), np.zeros(0, np.int64), scene.blend, scene.depth_test,
                       scene.depth_func, scene.clear_depth)
    depths = np.concatenate(depth) if depth else np.zeros(0)
    return compose(scene.width, height, scene.clear_color, np.concatenate(pixel), depths, np.concatenate(color),
                   np.concatenate(order), scene.blend, scene.depth_test, scene.depth_func, scene.clear_depth)
