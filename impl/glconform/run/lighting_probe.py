"""The lighting probe: the lit colour of every vertex of a scene as the backend computes it, apart from how the
backend rasterizes and interpolates.

Each vertex becomes the provoking (last) vertex of a small flat-shaded triangle (GL 2.1 section 2.14.7: a flat
primitive takes the provoking vertex's colour), drawn with the scene's modelview, projection and lighting, so the
vertex keeps its object position, normal and colour and is lit exactly as in the scene. The viewport is enlarged
(the same projection over more pixels) so the triangles of neighbouring vertices stand apart; the two other corners
sit around a pixel centre 5 pixels off the vertex, with 1.9 pixels of margin, so even a backend that moves vertices
by a pixel reads that centre. Vertices whose triangles would overlap go to separate renders. Two-sided lighting
probes back colours with clockwise triangles.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..backends.base import check_image
from ..compare.lighting_terms import LightingJudgement, VertexInputs, judge_vertices, lighting_verdict, scene_vertices
from ..compare.verdict import Verdict
from ..objectmemo import ObjectMemo
from ..reference.lighting import DEFAULT_READING, Reading
from ..scene import Draw, Scene

MAX_PROBE_SIZE = 512    # pixels of the enlarged viewport's longer side
APART_PX = 20.0         # vertices closer than this go to different renders (a probe triangle spans < 10 px)
SAMPLE_OFFSET = (5.5, 0.5)  # the centre read, from the floor of the vertex's window position
MARGIN = 1.0            # pixels kept free at the viewport's border


@dataclasses.dataclass
class ProbeBatch:
    scene: Scene
    vertex: np.ndarray  # (k,) index into the VertexInputs
    sample: np.ndarray  # (k, 2) int pixel read for each


def _window(scene: Scene, size: tuple[int, int], eye: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    clip = eye @ np.asarray(scene.projection, dtype=np.float64).T
    w = clip[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = clip[:, :3] / w[:, None]
    win = np.stack([(ndc[:, 0] + 1) * size[0] / 2, (ndc[:, 1] + 1) * size[1] / 2], axis=1)
    return win, clip


def _close_pairs(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) for every pair of points with j < i closer than APART_PX, sorted by i: the points are binned into
    cells APART_PX wide, so only those of the same or a neighbouring cell are measured (the cost follows the close
    pairs, not the square of the points)."""
    cell = np.floor(points / APART_PX).astype(np.int64)
    cell -= cell.min(axis=0, initial=0)
    rows = int(cell[:, 1].max(initial=0)) + 3  # a column of cells per x, with room for the neighbours' keys
    key = (cell[:, 0] + 1) * rows + cell[:, 1] + 1
    order = np.argsort(key, kind="stable")
    ordered = key[order]
    pairs_i, pairs_j = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            want = key + dx * rows + dy
            lo, hi = np.searchsorted(ordered, want, "left"), np.searchsorted(ordered, want, "right")
            count = hi - lo
            i = np.repeat(np.arange(len(points)), count)
            j = order[np.repeat(lo, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)]
            pairs_i.append(i)
            pairs_j.append(j)
    i, j = np.concatenate(pairs_i), np.concatenate(pairs_j)
    keep = j < i
    i, j = i[keep], j[keep]
    d0 = points[i, 0] - points[j, 0]  # as points[:, None] - points[None, :] would give element (i, j)
    d1 = points[i, 1] - points[j, 1]
    close = np.sqrt(d0 * d0 + d1 * d1) < APART_PX
    i, j = i[close], j[close]
    by = np.lexsort((j, i))
    return i[by], j[by]


def _batches(points: np.ndarray) -> np.ndarray:
    """A render index per point such that points of one render are APART_PX apart (greedy colouring; the loop runs
    over vertices, a few hundred, never over pixels)."""
    earlier, neighbour = _close_pairs(points)
    start = np.searchsorted(earlier, np.arange(len(points) + 1))
    batch = np.zeros(len(points), np.int64)  # a point with no earlier close neighbour takes the first render
    for i in np.flatnonzero(start[1:] > start[:-1]).tolist():
        used = set(batch[neighbour[start[i]:start[i + 1]]].tolist())
        b = 0
        while b in used:
            b += 1
        batch[i] = b
    return batch


def probe_batches(scene: Scene, v: VertexInputs) -> list[ProbeBatch]:
    """The probe renders for the vertices v of a lit scene (vertices off screen are left out)."""
    scale = max(1, MAX_PROBE_SIZE // max(scene.width, scene.height))
    size = (scene.width * scale, scene.height * scale)
    win, clip = _window(scene, size, v.eye)
    sample = np.floor(win) + np.asarray(SAMPLE_OFFSET)
    d = sample - win
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    middle = sample + 3.0 * d
    perp = np.stack([-d[:, 1], d[:, 0]], axis=1) * 4.0
    a, b = middle + perp, middle - perp
    corners = np.stack([a, b, win], axis=1)
    ok = (clip[:, 3] > 0) & np.all(np.isfinite(corners), axis=(1, 2))
    ok &= np.all((corners >= MARGIN) & (corners <= np.asarray(size) - MARGIN), axis=(1, 2))
    # (a, b, v) is counter-clockwise when (b - a) x (v - a) > 0: front faces CCW, back faces CW (14.6.1)
    area = (b[:, 0] - a[:, 0]) * (win[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (win[:, 0] - a[:, 0])
    swap = (area > 0) == v.back
    a, b = np.where(swap[:, None], b, a), np.where(swap[:, None], a, b)
    inverse = np.linalg.inv(np.asarray(scene.projection, dtype=np.float64) @ np.asarray(scene.modelview,
                                                                                         dtype=np.float64))

    def to_object(p: np.ndarray) -> np.ndarray:
        ndc = np.stack([2 * p[:, 0] / size[0] - 1, 2 * p[:, 1] / size[1] - 1], axis=1)
        c = np.concatenate([ndc * clip[:, 3:4], clip[:, 2:4]], axis=1)  # the vertex's own depth and w
        return c @ inverse.T

    oa, ob = to_object(a), to_object(b)
    keep = np.flatnonzero(ok)
    batch = _batches(win[keep])
    out = []
    for k in range(int(batch.max()) + 1 if len(keep) else 0):
        idx = keep[batch == k]
        positions = np.stack([oa[idx], ob[idx], v.object_position[idx]], axis=1).reshape(-1, 4)
        normals = np.repeat(v.object_normal[idx], 3, axis=0)
        colours = np.repeat(v.colour[idx], 3, axis=0)
        draw = Draw(mode="triangles", positions=tuple(map(tuple, positions.tolist())),
                    normals=tuple(map(tuple, normals.tolist())), colors=tuple(map(tuple, colours.tolist())))
        probe = scene.replace(id=f"probe/lighting/{scene.id}/{k}", width=size[0], height=size[1], draws=(draw,),
                              shade_model="flat", depth_test=False, blend="none", clear_color=(0.0, 0.0, 0.0, 1.0),
                              watertight=False, line_width=1.0)
        out.append(ProbeBatch(probe, idx, sample[idx].astype(np.int64)))
    return out


_PROBES: dict[tuple[str, str], tuple[VertexInputs, list[ProbeBatch]]] = {}
_PROBED = ObjectMemo()  # a scene's VertexInputs -> those its probe batches read, in their order
MAX_KEPT = 1024  # scenes whose probes a process keeps (a default run has about a hundred lit ones)


def scene_probes(scene: Scene, content_hash: str | None = None) -> tuple[VertexInputs, list[ProbeBatch]]:
    """A lit scene's vertices and probe renders. They depend on the scene alone, so with its content hash
    (scene_hash) they are worked out once per process and reused for every backend checked there."""
    key = (scene.id, content_hash) if content_hash else None
    if key is not None and key in _PROBES:
        return _PROBES[key]
    v = scene_vertices(scene)
    found = (v, probe_batches(scene, v))
    if key is not None:
        if len(_PROBES) >= MAX_KEPT:
            del _PROBES[next(iter(_PROBES))]  # the oldest
        _PROBES[key] = found
    return found


def probe_colours(backend, scene: Scene, name: str = "backend",
                  content_hash: str | None = None) -> tuple[VertexInputs, np.ndarray]:
    """Render the probe on the backend: the vertices read and their lit RGBA8 colour as the backend computes it."""
    v, batches = scene_probes(scene, content_hash)
    read, colours = [], []
    for batch in batches:
        image = check_image(backend.render(batch.scene), batch.scene, name)
        read.append(batch.vertex)
        colours.append(image[batch.sample[:, 1], batch.sample[:, 0]].astype(np.int64))
    if not read:
        return v.take(np.zeros(0, np.int64)), np.zeros((0, 4), np.int64)
    probed = _PROBED.get(v)  # the same vertices in the same order for every backend: one object (its bounds are
    if probed is None:       # memoized with it, compare.lighting_terms.reference_rgba8)
        probed = v.take(np.concatenate(read))
        for f in dataclasses.fields(probed):
            getattr(probed, f.name).flags.writeable = False
        _PROBED.put(v, (), probed)
    return probed, np.concatenate(colours)


def probes_lighting(scene: Scene) -> bool:
    """Per-vertex lighting (the fixed-function stage) is what the probe reads."""
    return scene.lighting is not None and scene.lighting.stage == "vertex"


def judge_lighting(scene: Scene, backend, verdict: Verdict, name: str = "backend",
                   reading: Reading = DEFAULT_READING, alpha_bits: int = 8, content_hash: str | None = None) -> Verdict:
    """The verdict with the lighting equation judged per vertex on the backend (unchanged for unlit scenes);
    reading: the backend's reading of the lighting equation where GL 2.1 admits two (its value is admissible);
    alpha_bits: the backend's destination alpha (0: alpha is not judged); content_hash: see scene_probes."""
    if not probes_lighting(scene) or backend is None:
        return verdict
    try:
        v, colours = probe_colours(backend, scene, name, content_hash)
    except Exception as e:  # a backend that cannot draw the probe: the image's verdict stands, and says so
        return lighting_verdict(verdict, LightingJudgement(0, 0, error=f"{type(e).__name__}: {e}"))
    if not len(colours):
        return lighting_verdict(verdict, LightingJudgement(0, 0, error="no vertex on screen"))
    return lighting_verdict(verdict, judge_vertices(scene.lighting, v, colours, reading, alpha_bits > 0))
