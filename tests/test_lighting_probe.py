"""The lighting equation judged per vertex, apart from rasterization (run.lighting_probe, compare.lighting_terms).

Two broken backends built from the reference's own parts:
- "truncating": the lighting equation exactly as the reference (GL 2.1 section 2.14.1), but every vertex's window
  position floored to a whole pixel before the reference rasterizes it. Its lighting is right and its geometry wrong.
- "flipped halfway": the reference's lighting with the halfway vector's sign flipped (h -> -h, so n (.) -h = 0 on
  every lit, visible point: the highlight is gone). Its lighting is wrong in the specular term.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from glconform.backends.base import BackendInfo
from glconform.backends.reference_backend import FEATURES, ReferenceBackend
from glconform.compare import compare
from glconform.compare.lighting_terms import judge_vertices, scene_vertices
from glconform.compare.verdict import FAIL, PASS
from glconform.reference import render
from glconform.reference.lighting import eye_normals, light_positions, shade
from glconform.run import OpenedBackend, evaluate
from glconform.run.lighting_probe import judge_lighting, probe_batches, probe_colours
from glconform.scene import Draw, Scene
from glconform.scene.families import scenes_for
from glconform.scene.model import IDENTITY

SCENES = {s.id: s for s in scenes_for("lighting")}
SPECULAR = SCENES["lighting/specular/shininess20/infinite"]  # directional light (1, 1, 2), infinite viewer


def flipped_halfway_colours(scene: Scene, draw: Draw) -> np.ndarray:
    """The lit colour with h -> -h: one directional light, infinite viewer (what SPECULAR uses)."""
    lit = scene.lighting
    mv = np.asarray(scene.modelview, dtype=np.float64)
    eye = np.asarray(draw.positions, dtype=np.float64) @ mv.T
    n = eye_normals(lit, mv, np.asarray(draw.normals, dtype=np.float64))
    colours = np.ones((len(eye), 4))
    no_specular = dataclasses.replace(lit, front_material=dataclasses.replace(lit.front_material,
                                                                              specular=(0.0, 0.0, 0.0, 1.0)))
    base = sum(shade(no_specular, eye, n, colours, back=False))
    [light] = light_positions(lit)
    vp = light.position[:3] / np.linalg.norm(light.position[:3])
    h = vp + np.array([0.0, 0.0, 1.0])
    h = -h / np.linalg.norm(h)
    n_vp = n @ vp
    highlight = np.where(n_vp > 0, np.maximum(n @ h, 0.0) ** lit.front_material.shininess, 0.0)
    base[:, :3] += highlight[:, None] * np.asarray(lit.front_material.specular[:3]) * light.specular[:3]
    return np.clip(base, 0.0, 1.0)


def truncated(scene: Scene, draw: Draw) -> tuple[Draw, np.ndarray]:
    """The draw's vertices in clip space with window x, y floored to whole pixels (w kept: still perspective
    correct), and the reference's exact lit colours."""
    mv = np.asarray(scene.modelview, dtype=np.float64)
    eye = np.asarray(draw.positions, dtype=np.float64) @ mv.T
    clip = eye @ np.asarray(scene.projection, dtype=np.float64).T
    w = clip[:, 3:4]
    window = (clip[:, :2] / w + 1) * np.array([scene.width, scene.height]) / 2
    floored = np.floor(window)
    clip[:, :2] = (2 * floored / np.array([scene.width, scene.height]) - 1) * w
    normals = np.asarray(draw.normals if draw.normals is not None else [(0.0, 0.0, 1.0)] * len(eye))
    n = eye_normals(scene.lighting, mv, normals)
    colours = np.asarray(draw.colors if draw.colors is not None else [(1.0,) * 4] * len(eye), dtype=np.float64)
    lit = np.clip(sum(shade(scene.lighting, eye, n, colours, back=False)), 0.0, 1.0)
    return Draw(mode=draw.mode, positions=tuple(map(tuple, clip))), lit


class BrokenBackend:
    """Renders through the reference from precomputed vertex colours (lighting off), as a fixed-function
    rasterizer that lights vertices its own way would."""

    def __init__(self, kind: str):
        self.kind = kind
        self.name = f"broken-{kind}"

    def describe(self) -> BackendInfo:
        return BackendInfo(name=self.name, kind="plugin", subpixel_bits=8, features=frozenset(FEATURES))

    def render(self, scene: Scene) -> np.ndarray:
        if scene.lighting is None:
            return render(scene)
        assert not scene.lighting.two_side
        draws = []
        for draw in scene.draws:
            if self.kind == "truncating":
                moved, colours = truncated(scene, draw)
                draws.append(dataclasses.replace(moved, colors=tuple(map(tuple, colours))))
            else:
                colours = flipped_halfway_colours(scene, draw)
                draws.append(Draw(mode=draw.mode, positions=draw.positions, colors=tuple(map(tuple, colours))))
        changes = {"projection": IDENTITY, "modelview": IDENTITY} if self.kind == "truncating" else {}
        return render(scene.replace(draws=tuple(draws), lighting=None, **changes))

    def close(self) -> None:
        pass


def test_probe_reads_the_reference_exactly():
    # the reference as a backend: every vertex it lights is read back as its own float64 colour, rounded
    backend = ReferenceBackend()
    for sid in ("lighting/specular/shininess20/infinite", "lighting/spot/cutoff30/exponent10/at"):
        scene = SCENES[sid]
        v, colours = probe_colours(backend, scene)
        assert len(colours) == len(scene_vertices(scene).eye) == 17 * 17  # every vertex of the 16x16 grid, once
        j = judge_vertices(scene.lighting, v, colours)
        assert j.ok and j.wrong == 0


def test_probe_batches_keep_triangles_apart():
    scene = SPECULAR
    batches = probe_batches(scene, scene_vertices(scene))
    assert sum(len(b.vertex) for b in batches) == 17 * 17
    for b in batches:
        d = np.sqrt(((b.sample[:, None] - b.sample[None]) ** 2).sum(axis=2)) + np.eye(len(b.sample)) * 1e9
        assert d.min() >= 10  # no probe triangle reaches another's sample
        assert b.scene.shade_model == "flat" and b.scene.lighting == scene.lighting


def test_truncated_positions_pass_the_lighting_equation_and_name_the_geometry():
    backend = BrokenBackend("truncating")
    scene = SPECULAR
    expected, actual = render(scene), backend.render(scene)
    image = compare(scene, expected, actual).verdict
    assert image.verdict == FAIL  # a whole pixel off: beyond the 8-bit subpixel bound
    v = judge_lighting(scene, backend, image)
    assert v.verdict == FAIL
    assert v.message.startswith("fail: lighting equation: ok (289 vertices within the float32 bound); "
                                "interpolation / coverage: ")
    assert any(f.rule == "interpolation / coverage" for f in v.findings)
    assert not any(f.rule.startswith("lighting equation") for f in v.findings)


def test_wrong_halfway_vector_fails_with_specular_named():
    backend = BrokenBackend("flipped")
    scene = SPECULAR
    expected, actual = render(scene), backend.render(scene)
    v = judge_lighting(scene, backend, compare(scene, expected, actual).verdict)
    assert v.verdict == FAIL
    assert v.message.startswith("fail: lighting equation: wrong (specular")
    [f] = [f for f in v.findings if f.rule.startswith("lighting equation")]
    assert f.rule == "lighting equation: specular" and "specular term left out" in f.message


def test_lighting_is_not_probed_on_unlit_scenes():
    scene = next(iter(scenes_for("triangles")))
    image = render(scene)
    v = compare(scene, image, image).verdict
    assert judge_lighting(scene, ReferenceBackend(), v) is v


def test_the_run_judges_lighting_per_vertex():
    backend = BrokenBackend("flipped")
    opened = OpenedBackend(backend.name, backend, backend.describe())
    result = evaluate(SPECULAR, opened, None, None)
    assert result.verdict == FAIL and "lighting equation: wrong (specular" in result.message
    good = ReferenceBackend()
    result = evaluate(SPECULAR, OpenedBackend("reference", good, good.describe()), None, None)
    assert result.verdict == PASS and result.message.startswith("pass: lighting equation: ok")


def test_close_pairs_are_every_pair_the_full_distance_matrix_finds():
    """The probe's batching measures only points of neighbouring cells: the same pairs, in the same order, as
    the dense matrix of every distance, ties at exactly APART_PX and points on cell borders included."""
    from glconform.run.lighting_probe import APART_PX, _close_pairs
    rng = np.random.default_rng(3)
    for trial in range(60):
        points = rng.uniform(-30, rng.choice([5.0, 60.0, 600.0]), (int(rng.integers(0, 300)), 2))
        if trial % 2:
            points = np.round(points / 4) * 4  # multiples of 4: exact distances of 20 and points on cell borders
        dx = points[:, None, 0] - points[None, :, 0]
        dy = points[:, None, 1] - points[None, :, 1]
        want = np.nonzero(np.tril(np.sqrt(dx * dx + dy * dy) < APART_PX, -1))
        got = _close_pairs(points)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
