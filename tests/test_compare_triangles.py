"""The comparator's triangle coverage: tie band, edge ownership, gaps, double hits, coverage, bad input.

The mesh used throughout: the square [1.5, 7.5]^2 split along its diagonal into A = (1.5,1.5) (7.5,1.5) (7.5,7.5)
(lower right) and B = (1.5,1.5) (7.5,7.5) (1.5,7.5) (upper left), both counter-clockwise, drawn additively in grey
0.4 (one hit reads 102, two read 204). Every edge passes through pixel centres (x + 1/2, y + 1/2), so the tie rule
decides them all. With the reference's top-left rule (left edges: going down; top edges: horizontal going left):
- left edge x = 1.5 (B, going down): owned; top y = 7.5 (B, going left): owned;
- bottom y = 1.5 (A, going right) and right x = 7.5 (A, going up): not owned;
- the diagonal: A traverses it downwards (a left edge of A), B upwards: it belongs to A.
So the reference covers x in 1..6, y in 2..7, each once (36 pixels); (1,1), (7,1), (7,7) are on unowned edges.
"""

from __future__ import annotations

import numpy as np
import pytest

from glconform.classic import EdgeWalkBackend
from glconform.compare import CATEGORY_INDEX, Tolerance, compare, default_tolerance
from glconform.compare.verdict import FAIL, PASS, PASS_ALLOWED
from glconform.reference import render
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho

GREY = (0.4, 0.4, 0.4, 1.0)
UNIT = 102


def p(x, y):
    return (float(x), float(y), 0.0, 1.0)


A = [p(1.5, 1.5), p(7.5, 1.5), p(7.5, 7.5)]
B = [p(1.5, 1.5), p(7.5, 7.5), p(1.5, 7.5)]


def mesh(watertight=True, blend="additive", colors=None) -> Scene:
    return Scene(id="triangles/test", width=16, height=16, projection=pixel_ortho(16, 16), blend=blend,
                 watertight=watertight,
                 draws=(Draw(mode="triangles", positions=tuple(A + B), colors=colors or (GREY,) * 6),))


MESH = mesh()


def covered(image):
    ys, xs = np.nonzero(image[..., 0])
    return sorted(zip(xs.tolist(), ys.tolist()))


def finding(result, category):
    found = [f for f in result.verdict.findings if f.category == category]
    return found[0] if found else None


def test_reference_mesh_is_the_hand_worked_one():
    image = render(MESH)
    assert covered(image) == sorted((x, y) for x in range(1, 7) for y in range(2, 8))
    assert set(image[..., 0].ravel().tolist()) == {0, UNIT}


def test_reference_against_itself_passes():
    image = render(MESH)
    result = compare(MESH, image, image.copy())
    assert result.verdict.verdict == PASS
    assert result.category_map.shape == (16, 16) and result.category_map.dtype == np.uint8
    assert not result.category_map.any()


def test_edge_walking_double_hits_on_the_shared_diagonal():
    # Edge walking in device coordinates (window - 1/2): A = (1,1) (7,1) (7,7), B = (1,1) (7,7) (1,7).
    # A: sorted by y a=(1,1) b=(7,1) c=(7,7); rows round(1)..round(7) = 1..7; long edge a-c has x = row, the upper
    #    short edge b-c x = 7: spans [row, 7] -> {(x, y): 1 <= y <= x <= 7}.
    # B: a=(1,1) b=(7,7) c=(1,7); long edge a-c x = 1; rows 1..6 use a-b, x = row: spans [1, row]; row 7 uses b-c
    #    (horizontal, inverse slope 0, x = 7): span [1, 7] -> {(x, y): 1 <= x <= y <= 6} and row 7, x = 1..7.
    # Both produce the diagonal (k,k), k = 1..6, and (7,7): 7 double hits. Against the reference (x 1..6, y 2..7):
    # row 1, x = 2..7 (A's bottom edge) and column 7, y = 2..6 (A's right edge) are single hits on unowned edges
    # (centres on the edge, distance 0: in the tie band): 11 pixels of edge ownership. No gap.
    image = EdgeWalkBackend().render(MESH)
    doubles = [(k, k) for k in range(1, 8)]
    assert sorted(zip(*np.nonzero(image[..., 0] == 2 * UNIT)[::-1])) == doubles
    result = compare(MESH, render(MESH), image)
    v = result.verdict
    assert v.verdict == FAIL
    assert v.counts == {"double hit": 7, "edge ownership": 11}
    assert sorted(finding(result, "double hit").pixels) == doubles
    ownership = [(x, 1) for x in range(2, 8)] + [(7, y) for y in range(2, 7)]
    assert sorted(finding(result, "edge ownership").pixels) == sorted(ownership)
    assert finding(result, "gap") is None
    for x, y in doubles:
        assert result.category_map[y, x] == CATEGORY_INDEX["double hit"]
    assert v.worst.category == "double hit" and v.worst.difference == 2 * UNIT


def test_another_tie_rule_is_edge_ownership():
    # bottom-left owns left and bottom edges: row 1 (A's bottom) gains x = 1..6, row 7 (B's top) loses x = 1..6;
    # the diagonal stays A's (a left edge). 12 centres exactly on outer edges differ, the mesh stays watertight.
    expected, actual = render(MESH, 8, "top-left"), render(MESH, 8, "bottom-left")
    assert covered(actual) == sorted((x, y) for x in range(1, 7) for y in range(1, 7))
    result = compare(MESH, expected, actual)
    v = result.verdict
    assert v.verdict == PASS_ALLOWED
    assert v.counts == {"edge ownership": 12}
    assert "edge ownership 12 px" in v.message


def test_gap_and_double_hit_inside_the_mesh_fail_even_in_the_tie_band():
    # (4,4) and (5,5) have their centres on the shared diagonal (distance 0, inside the band), 3 px from the outer
    # boundary: reading 0 there is a gap, 204 a double hit, whatever the band says
    def broken(image):
        image[4, 4] = (0, 0, 0, 255)
        image[5, 5] = (2 * UNIT, 2 * UNIT, 2 * UNIT, 255)

    expected = render(MESH)
    actual = expected.copy()
    broken(actual)
    result = compare(MESH, expected, actual, Tolerance(tie_band_px=0.5))
    v = result.verdict
    assert v.verdict == FAIL
    assert v.counts == {"gap": 1, "double hit": 1}
    assert finding(result, "gap").pixels == ((4, 4),)
    assert finding(result, "double hit").pixels == ((5, 5),)
    assert result.category_map[4, 4] == CATEGORY_INDEX["gap"]


def test_missing_centre_without_watertightness_is_coverage_or_ownership():
    # a scene not declared watertight: (4,4) is on the diagonal (in the band: ownership); (3,5), inside B, is
    # sqrt(2) px from the diagonal and 2 px from the outer edges (coverage)
    expected = render(mesh(watertight=False))
    actual = expected.copy()
    actual[4, 4] = actual[5, 3] = (0, 0, 0, 255)
    result = compare(mesh(watertight=False), expected, actual)
    assert result.verdict.verdict == FAIL
    assert result.verdict.counts == {"edge ownership": 1, "coverage": 1}
    assert result.category_map[5, 3] == CATEGORY_INDEX["coverage"]
    assert result.category_map[4, 4] == CATEGORY_INDEX["edge ownership"]
    assert compare(mesh(watertight=False), expected, actual,
                   Tolerance(coverage_count=1)).verdict.verdict == PASS_ALLOWED
    # additive with one colour, so hits are counted even without the watertight promise: two hits on (3,5) is a
    # coverage difference, not shading
    actual = expected.copy()
    actual[5, 3] = (2 * UNIT, 2 * UNIT, 2 * UNIT, 255)
    assert compare(mesh(watertight=False), expected, actual).verdict.counts == {"coverage": 1}


def test_gap_is_found_without_additive_blending():
    # without blending a covered pixel is one hit: gaps are visible, double hits are not (and the verdict says so)
    scene = mesh(blend="none")
    expected = render(scene)
    actual = expected.copy()
    actual[4, 4] = (0, 0, 0, 255)
    result = compare(scene, expected, actual)
    assert result.verdict.counts == {"gap": 1}
    assert "double hits are invisible" in result.verdict.message


def test_flat_colours_swapped_on_the_shared_edge_are_edge_ownership():
    # A red, B blue (flat: the provoking vertex is each triangle's last). The diagonal (k,k), k = 2..6, is A's;
    # an implementation with another rule for that edge paints those centres blue: covered in both, a different
    # colour, on an edge between triangles of different colours -> edge ownership, not shading
    red, blue = (1.0, 0.0, 0.0, 1.0), (0.0, 0.0, 1.0, 1.0)
    scene = mesh(watertight=False, blend="none", colors=(red,) * 3 + (blue,) * 3).replace(shade_model="flat")
    expected = render(scene)
    assert tuple(expected[4, 4]) == (255, 0, 0, 255)
    actual = expected.copy()
    for k in range(2, 7):
        actual[k, k] = (0, 0, 255, 255)
    result = compare(scene, expected, actual)
    assert result.verdict.verdict == PASS_ALLOWED
    assert result.verdict.counts == {"edge ownership": 5}
    # B's blue on (4,3), inside A and 1/sqrt(2) px from the diagonal: B's fragment outside the tie band, coverage
    actual[3, 4] = (0, 0, 255, 255)
    result = compare(scene, expected, actual)
    assert result.verdict.counts == {"edge ownership": 5, "coverage": 1}
    assert result.category_map[3, 4] == CATEGORY_INDEX["coverage"]
    # a colour neither triangle gives there is shading
    actual[3, 4] = (200, 0, 0, 255)
    result = compare(scene, expected, actual)
    assert result.verdict.counts == {"edge ownership": 5, "shading": 1}
    assert result.category_map[3, 4] == CATEGORY_INDEX["shading"]


def test_empty_image_fails():
    expected = render(MESH)
    empty = np.zeros_like(expected)
    empty[..., 3] = 255  # the clear colour (0, 0, 0, 1)
    result = compare(MESH, expected, empty)
    assert result.verdict.verdict == FAIL
    assert "empty" in result.verdict.message
    assert result.verdict.counts == {"coverage": 36}


@pytest.mark.parametrize("shape,dtype", [((16, 15, 4), np.uint8), ((15, 16, 4), np.uint8), ((16, 16, 3), np.uint8),
                                         ((16, 16, 4), np.float32)])
def test_size_or_format_mismatch_fails(shape, dtype):
    expected = render(MESH)
    result = compare(MESH, expected, np.zeros(shape, dtype))
    assert result.verdict.verdict == FAIL
    assert "mismatch" in result.verdict.message
    assert result.category_map.shape == (16, 16)
    assert result.category_map.max() == CATEGORY_INDEX["coverage"]


def test_tie_band_default_and_override_are_recorded():
    image = render(MESH)
    # the band is the snapping uncertainty of both sides: 2^-4 + 2^-8 for a 4-bit backend against an 8-bit reference
    v = compare(MESH, image, image, None, 4, 8).verdict
    assert v.tolerance.tie_band_px == pytest.approx(2.0 ** -4 + 2.0 ** -8)
    assert compare(MESH, image, image, Tolerance(tie_band_px=0.25)).verdict.tolerance.tie_band_px == 0.25


def test_tie_rule_change_on_a_larger_fan_is_allowed():
    # a 256x256 fan of 24 triangles (vertices off the pixel grid): another tie rule never makes gaps or double hits
    n = 24
    ang = np.linspace(0, 2 * np.pi, n + 1)
    ring = [p(128 + 100 * np.cos(t), 128 + 100 * np.sin(t)) for t in ang]
    scene = Scene(id="triangles/fan", width=256, height=256, projection=pixel_ortho(256, 256), blend="additive",
                  watertight=True, draws=(Draw(mode="triangle_fan", positions=tuple([p(128, 128)] + ring),
                                               colors=(GREY,) * (n + 2)),))
    result = compare(scene, render(scene, 8, "top-left"), render(scene, 8, "bottom-left"))
    assert result.verdict.verdict in (PASS, PASS_ALLOWED)
    assert not {"gap", "double hit", "coverage"} & set(result.verdict.counts)


def test_another_valid_tie_rule_never_fails_any_triangle_scene():
    # GL 4.6 14.6.1 mandates no tie rule: an implementation drawing bottom-left where the reference draws top-left
    # is conforming, so every difference must be edge ownership (including where a moved edge of an overlapping,
    # depth-tested triangle shows the triangle underneath), never a failure
    from glconform.run import suite_scenes
    failed = []
    for scene in suite_scenes(["triangles"]):
        expected, actual = render(scene, 8, "top-left"), render(scene, 8, "bottom-left")
        v = compare(scene, expected, actual, default_tolerance(scene), 8).verdict
        if v.verdict not in ("pass", "pass (allowed deviation)") or set(v.counts) - {"edge ownership"}:
            failed.append(f"{scene.id}: {v.message}")
    assert not failed, failed[:5]


def test_moved_edge_over_a_depth_tested_triangle_is_edge_ownership():
    # triangles/depth/interpenetrating: the tilted triangle (magenta, 255,32,255) has the edge (4,4)-(28,28) through
    # the centres (k+.5, k+.5); for k = 16..20 it is nearer than the flat triangle (cyan, 32,255,255) behind it.
    # The reference owns that edge; an implementation that does not shows the flat triangle there instead, whose
    # own edges are more than 1.5 px away: still an ownership question, not shading.
    from glconform.run import suite_scenes
    scene = next(s for s in suite_scenes(["triangles"]) if s.id == "triangles/depth/interpenetrating")
    expected = render(scene, 8)
    actual = expected.copy()
    for k in range(16, 21):
        assert tuple(expected[k, k, :3]) == (255, 32, 255)
        actual[k, k, :3] = (32, 255, 255)
    v = compare(scene, expected, actual, default_tolerance(scene), 8).verdict
    assert v.verdict == PASS_ALLOWED, v.message
    assert v.counts == {"edge ownership": 5}
