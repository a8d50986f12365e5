"""What the scene panel draws over the pixels: the scene's window-space geometry as the reference rasterizes it.

Triangle edges and line segments at the reference's snapped vertices (GL 4.6 section 14.6: rasterization sees
only the snapped positions), the fragments the diamond-exit rule produces for the lines (14.5.1), and the tie
band around triangle edges, where coverage may differ (the "don't care" pixels of edge ownership). Computed from
the scene with the reference's own vertex pipeline, so the overlay is the geometry the verdict used."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..compare.coverage import triangle_edges
from ..compare.keys import unique_rows
from ..compare.proximity import near_mask
from ..reference.geometry import window_primitives
from ..reference.lines import line_width_px, segment_fragments
from ..scene import Scene
from .images import pack_plane

MAX_EDGES = 20000  # beyond this an SVG overlay slows the panel more than it helps; the page says it is cut


def _unique_edges(snapped: np.ndarray) -> np.ndarray:
    """(n, 4) int64 edges x0, y0, x1, y1 of (t, 3, 2) snapped triangles, each shared edge once."""
    p0 = snapped[:, [0, 1, 2]].reshape(-1, 2)
    p1 = snapped[:, [1, 2, 0]].reshape(-1, 2)
    swap = (p0[:, 0] > p1[:, 0]) | ((p0[:, 0] == p1[:, 0]) & (p0[:, 1] > p1[:, 1]))
    a = np.where(swap[:, None], p1, p0)
    b = np.where(swap[:, None], p0, p1)
    return unique_rows(np.concatenate([a, b], axis=1))[0] if len(a) else np.zeros((0, 4), np.int64)


def _flat(values: np.ndarray, bits: int) -> list[float]:
    """Snapped coordinates in pixels, flattened (exact binary fractions, so JSON keeps them exact)."""
    return (values[:MAX_EDGES].astype(np.float64) / (1 << bits)).ravel().tolist()


def _mask(mask: np.ndarray, width: int, height: int) -> dict | None:
    if not mask.any():
        return None
    plane = mask.reshape(height, width).astype(np.uint8)
    return {"width": width, "height": height, "data": pack_plane(plane), "count": int(mask.sum())}


def scene_geometry(scene: Scene, bits: int, band: float | None) -> dict:
    """The overlay data of one scene at the reference's subpixel bits: edges and segments (flat x0, y0, x1, y1 lists
    in window pixels, origin lower left), the diamond-exit fragment mask and the tie-band mask (packed planes,
    bottom-up rows)."""
    # lighting gives vertices colours, never positions: clipping and snapping see the same vertices without it
    # (GL 4.6 sections 12.2, 13.7), and the overlay draws positions only; lit scenes' lighting is half the cost
    unlit = scene if scene.lighting is None else dataclasses.replace(scene, lighting=None)  # replace validates
    lines, tris, _ = window_primitives(unlit, bits)
    W, H = scene.width, scene.height
    edges = _unique_edges(tris.vertices)
    segments = lines.vertices.reshape(-1, 4)
    out = {"bits": bits, "band": band, "edges": _flat(edges, bits), "segments": _flat(segments, bits),
           "cut": int(max(len(edges), len(segments)) > MAX_EDGES), "fragments": None, "band_mask": None}
    if len(lines.order):
        width = line_width_px(scene.line_width)
        # the reference's fragments, by its compiled walk (the report's processes load the kernels for near_mask)
        _, xy = segment_fragments(lines.vertices, lines.exact_ends, width, bits, (W, H), compiled=True)
        inside = (xy[:, 0] >= 0) & (xy[:, 0] < W) & (xy[:, 1] >= 0) & (xy[:, 1] < H)
        mask = np.zeros(W * H, bool)
        mask[xy[inside, 1] * W + xy[inside, 0]] = True
        out["fragments"] = _mask(mask, W, H)
    if len(tris.order) and band:
        p0, p1, _ = triangle_edges(tris)
        out["band_mask"] = _mask(near_mask(p0, p1, band, W, H), W, H)
    return out
