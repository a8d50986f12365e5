"""The other renderings a conforming implementation may produce where the reference's exact answer is not one a
float32 evaluation can be held to: vertices within float32 rounding of a spot cone (GL 2.1 section 2.14.1; the
reference decides them exactly, an implementation may put each on either side)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..scene import Scene
from ..scene.arrays import vertex_arrays
from .geometry import transform
from .lighting import DEFAULT_READING, Reading, near_cone_vertices
from .renderer import DEFAULT_SUBPIXEL_BITS, render

MAX_FITTED_VERTICES = 64  # past this many near-cone vertices, fitting them one by one costs too many renderings


def has_spot(scene: Scene) -> bool:
    """Whether a spot cone takes part in the scene's lighting."""
    return scene.lighting is not None and any(l.enabled and l.spot_cutoff != 180.0 for l in scene.lighting.lights)


def scene_near_cone_vertices(scene: Scene, reading: Reading = DEFAULT_READING) -> dict[tuple, bool]:
    """The vertices of the scene within float32 rounding of one of its spot cones: cone_vertex_key -> inside by the
    exact decision."""
    if not has_spot(scene):
        return {}
    mv = np.asarray(scene.modelview, dtype=np.float64)
    eye = np.concatenate([transform(vertex_arrays(d)[0], mv) for d in scene.draws])
    return near_cone_vertices(scene.lighting, eye, reading)


def cone_alternatives(scene: Scene, subpixel_bits: int = DEFAULT_SUBPIXEL_BITS, tie_rule: str = "top-left",
                      reading: Reading = DEFAULT_READING, expected: np.ndarray | None = None) -> list[np.ndarray]:
    """The renderings with every near-cone vertex put inside, then outside, the cone, those that differ from the
    exact one (`expected`, rendered when not given) and from each other; empty when no vertex is near a cone."""
    if not has_spot(scene):
        return []
    if expected is None:
        expected = render(scene, subpixel_bits, tie_rule, reading)
    out: list[np.ndarray] = []
    for side in ("inside", "outside"):
        image = render(scene, subpixel_bits, tie_rule, dataclasses.replace(reading, cone_side=side))
        if not np.array_equal(image, expected) and not any(np.array_equal(image, o) for o in out):
            out.append(image)
    return out


EXHAUSTIVE_VERTICES = 12  # up to this many near-cone vertices every choice of sides is tried (2^12, chunked)


def _best_subset(base: np.ndarray, deltas: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The 0/1 choice c (k,) minimizing |base + c @ deltas - target|_1: every choice for small k, else passes of
    one-flip descent. The rendering is linear in the spot factor of each vertex (up to the final clamp and
    rounding), so this predicts the renderings without drawing 2^k of them."""
    k = len(deltas)
    if k <= EXHAUSTIVE_VERTICES:
        best, best_score = None, np.inf
        choices = ((np.arange(1 << k)[:, None] >> np.arange(k)) & 1).astype(np.float32)
        for chunk in np.array_split(choices, max(1, (1 << k) // 256)):
            score = np.abs(base + chunk @ deltas - target).sum(axis=1)
            if score.min() < best_score:
                best, best_score = chunk[int(score.argmin())], float(score.min())
        return best
    choice = np.zeros(k, np.float32)
    score = np.abs(base - target).sum()
    for _ in range(3):
        improved = False
        for i in range(k):
            trial = choice.copy()
            trial[i] = 1.0 - trial[i]
            if (d := np.abs(base + trial @ deltas - target).sum()) < score:
                choice, score, improved = trial, d, True
        if not improved:
            break
    return choice


def fitted_cone_rendering(scene: Scene, actual: np.ndarray, subpixel_bits: int = DEFAULT_SUBPIXEL_BITS,
                          tie_rule: str = "top-left", reading: Reading = DEFAULT_READING) -> np.ndarray | None:
    """The admissible rendering closest to `actual` when near-cone vertices may each fall on either side: the
    effect of moving each vertex alone to the other side is rendered (one rendering per vertex), the choice of
    sides that best explains `actual` is found on their sum, and that choice is rendered. None when fewer than two
    vertices are near a cone (cone_alternatives covers those) or more than MAX_FITTED_VERTICES."""
    near = scene_near_cone_vertices(scene, reading)
    if not 2 <= len(near) <= MAX_FITTED_VERTICES:
        return None
    keys = sorted(near)
    exact_inside = frozenset(k for k in keys if near[k])

    def rendering(inside: frozenset) -> np.ndarray:
        return render(scene, subpixel_bits, tie_rule, dataclasses.replace(reading, cone_side=inside))
    base = rendering(exact_inside).astype(np.float32)
    deltas = np.stack([rendering(exact_inside ^ {key}).astype(np.float32) - base for key in keys])
    touched = np.flatnonzero(np.abs(deltas).sum(axis=0).ravel())  # only the pixels some vertex influences
    choice = _best_subset(base.ravel()[touched], deltas.reshape(len(keys), -1)[:, touched],
                          actual.astype(np.float32).ravel()[touched])
    return rendering(exact_inside ^ frozenset(k for k, c in zip(keys, choice) if c))
