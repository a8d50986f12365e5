"""The seed's algorithms as backends: the reference's vertex pipeline feeds them window coordinates, and the
reference framebuffer resolves their fragments, so only scan conversion differs from the reference."""

from __future__ import annotations

import numpy as np

from .. import __version__
from ..backends.base import BackendError, BackendInfo, missing_features
from ..reference.framebuffer import compose, to_unorm8
from ..reference.geometry import Primitives, window_primitives
from ..scene import Scene
from .algorithms import bresenham_line, dda_line, edge_walk_triangles

_FEATURES = frozenset({"lines", "line_loops", "triangles", "flat_shading", "additive_blend"})


def _line_colors(scene: Scene, prims: Primitives, seg: np.ndarray, xy: np.ndarray) -> np.ndarray:
    if scene.shade_model == "flat":
        return prims.flat[seg, :4]
    a = prims.window[seg, 0, :2] - 0.5
    d = prims.window[seg, 1, :2] - 0.5 - a
    t = np.clip(((xy - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-30), 0, 1)[:, None]
    return (1 - t) * prims.attributes[seg, 0, :4] + t * prims.attributes[seg, 1, :4]


def _triangle_colors(scene: Scene, prims: Primitives, tri: np.ndarray, xy: np.ndarray) -> np.ndarray:
    if scene.shade_model == "flat":
        return prims.flat[tri, :4]
    v = prims.window[tri, :, :2] - 0.5
    e1, e2, p = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], xy - v[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    det = np.where(det == 0, 1e-30, det)
    b1 = (p[:, 0] * e2[:, 1] - p[:, 1] * e2[:, 0]) / det
    b2 = (e1[:, 0] * p[:, 1] - e1[:, 1] * p[:, 0]) / det
    w = np.clip(np.stack([1 - b1 - b2, b1, b2], axis=1), 0, 1)  # affine, as edge walkers interpolate
    return np.einsum("nk,nkc->nc", w, prims.attributes[tri, :, :4])


class ClassicBackend:
    """Base of the textbook backends; subclasses give the line and triangle scan converters."""

    name = "classic"
    description = ""

    def describe(self) -> BackendInfo:
        return BackendInfo(name=self.name, kind="classic", vendor="glconform", renderer=self.description,
                           version=__version__, subpixel_bits=0, features=_FEATURES)

    def line_fragments(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def triangle_fragments(self, vertices: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """(triangle index, xy) of the fragments of every triangle of vertices ((n, 3, 2), device coordinates)."""
        return edge_walk_triangles(vertices, width, height)

    def render(self, scene: Scene) -> np.ndarray:
        missing = missing_features(self.describe(), scene)
        if missing:
            raise BackendError(f"{self.name} does not support {', '.join(missing)}")
        lines, tris, _ = window_primitives(scene, 8)
        pixel, color, order = [], [], []
        for prims, colors in ((lines, _line_colors), (tris, _triangle_colors)):
            if len(prims.order) == 0:
                continue
            device = prims.window[:, :, :2] - 0.5
            if prims is tris:
                index, xy = self.triangle_fragments(device, scene.width, scene.height)
            else:
                pieces = [self.line_fragments(w[0], w[1]) for w in device]  # per segment; each one vectorized
                index = np.repeat(np.arange(len(pieces)), [len(f) for f in pieces])
                xy = np.concatenate(pieces).reshape(-1, 2)
            inside = (xy[:, 0] >= 0) & (xy[:, 0] < scene.width) & (xy[:, 1] >= 0) & (xy[:, 1] < scene.height)
            index, xy = index[inside], xy[inside]
            pixel.append(xy[:, 1] * scene.width + xy[:, 0])
            color.append(to_unorm8(colors(scene, prims, index, xy.astype(np.float64))))
            order.append(prims.order[index])
        pixel = np.concatenate(pixel) if pixel else np.zeros(0, np.int64)
        color = np.concatenate(color) if color else np.zeros((0, 4), np.int64)
        order = np.concatenate(order) if order else np.zeros(0, np.int64)
        return compose(scene.width, scene.height, scene.clear_color, pixel, np.zeros(len(pixel)), color, order,
                       scene.blend, False)

    def close(self) -> None:
        pass


class DDABackend(ClassicBackend):
    name = "dda"
    description = "DDA lines (float accumulation), edge-walking triangles"

    def line_fragments(self, start, end):
        return dda_line(*start, *end)


class BresenhamBackend(ClassicBackend):
    name = "bresenham"
    description = "integer Bresenham lines (both endpoints), edge-walking triangles"

    def line_fragments(self, start, end):
        s = np.floor(start + 0.5).astype(np.int64)
        e = np.floor(end + 0.5).astype(np.int64)
        return bresenham_line(int(s[0]), int(s[1]), int(e[0]), int(e[1]))


class EdgeWalkBackend(BresenhamBackend):
    name = "edgewalk"
    description = "edge-walking scanline triangles with float inverse slopes, Bresenham lines"
