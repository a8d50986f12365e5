"""The compiled kernels (reference.kernels, what render() draws with) against independent computations: the rational
diamond-exit oracle on hand-picked and random coordinates (the triangles' per-pixel evaluation of the edge functions
is in test_reference_spans), hand-worked cases, and the fragment-list renderer (triangles.py, lines.py,
framebuffer.compose: a different algorithm for every step) on random scenes with every depth function, blending,
flat and two-sided colours, perspective, clipping, wide lines, both tie rules and mixed lines and triangles, image
for image."""

from __future__ import annotations

import numpy as np
import pytest
from test_reference_lines import _special_points, oracle

from glconform.compare.pixels import TriangleRaster
from glconform.reference.renderer import render, render_by_fragments
from glconform.reference.triangles import TIE_RULES, triangle_fragments
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho
from glconform.scene.model import DEPTH_FUNCS

WHITE = (1.0, 1.0, 1.0, 1.0)


def _pixels(image):
    ys, xs = np.nonzero(image[:, :, 0])
    return set(zip(xs.tolist(), ys.tolist()))


def _drawn(mode, points, size):
    scene = Scene(id="t/kernel", width=size, height=size, projection=pixel_ortho(size, size),
                  draws=(Draw(mode=mode, positions=tuple((float(x), float(y), 0.0, 1.0) for x, y in points),
                              colors=(WHITE,) * len(points)),))
    return _pixels(render(scene))


def test_kernel_shared_edges_of_a_fan_are_hit_once():
    # a fan around a pixel centre, its spokes through pixel centres: additive counting sees every centre once
    spokes = [(8 + dx, 8 + dy) for dx, dy in ((4, 0), (4, 4), (0, 4), (-4, 4), (-4, 0), (-4, -4), (0, -4), (4, -4),
                                              (4, 0))]
    points = [(8.5, 8.5)] + [(x + 0.5, y + 0.5) for x, y in spokes]
    c = (16 / 255,) * 4
    scene = Scene(id="t/fan", width=20, height=20, projection=pixel_ortho(20, 20), blend="additive",
                  clear_color=(0.0, 0.0, 0.0, 0.0),
                  draws=(Draw(mode="triangle_fan", positions=tuple((x, y, 0.0, 1.0) for x, y in points),
                              colors=(c,) * len(points)),))
    counts = render(scene)[:, :, 0] // 16
    assert counts.max() == 1
    assert counts.sum() == 64  # the 8x8 square of centres inside the fan's outline, each once


def test_kernel_lines_match_the_oracle_on_special_endpoints():
    ends = [(3 + dx, 3 + dy) for dx, dy in ((4, 1), (1, 4), (-4, 1), (-1, 4), (4, -1), (1, -4), (-4, -1), (-1, -4),
                                            (4, 0), (0, 4), (3, 3), (-3, -3))]
    for a in _special_points():
        for e in ends:
            b = (e[0] + a[0] - 3, e[1] + a[1] - 3)
            want = {(x, y) for x, y in oracle(*a, *b) if 0 <= x < 12 and 0 <= y < 12}
            assert _drawn("lines", (a, b), 12) == want, (a, b)


def test_kernel_lines_match_the_oracle_on_random_grid_segments():
    rng = np.random.default_rng(5)
    for _ in range(100):
        ax, ay, bx, by = (rng.integers(0, 16 * 12, 4) / 16).tolist()
        want = {(x, y) for x, y in oracle(ax, ay, bx, by) if 0 <= x < 12 and 0 <= y < 12}
        assert _drawn("lines", ((ax, ay), (bx, by)), 12) == want, (ax, ay, bx, by)


def test_kernel_wide_line_by_hand():
    # width 3, x-major from (2.5, 6.5) to (9.5, 6.5): the line moved to y = 5.5 covers rows 5..7 of columns 2..8
    scene = Scene(id="t/wide", width=12, height=12, projection=pixel_ortho(12, 12), line_width=3.0,
                  draws=(Draw(mode="lines", positions=((2.5, 6.5, 0.0, 1.0), (9.5, 6.5, 0.0, 1.0)),
                              colors=(WHITE,) * 2),))
    assert _pixels(render(scene)) == {(x, y) for x in range(2, 9) for y in (5, 6, 7)}


def _random_scene(rng, k):
    """Small scenes on a coarse grid (so ties and equal depths occur), in perspective, some reaching past the near
    plane, lines and triangles interleaved."""
    size = 24
    draws = []
    for d in range(int(rng.integers(1, 4))):
        mode = ("triangles", "triangle_strip", "triangle_fan", "lines", "line_strip", "line_loop")[
            int(rng.integers(0, 6))]
        n = int(rng.integers(3, 10))
        w = rng.choice([1.0, 1.0, 0.5, 2.0], n)
        xy = rng.integers(-4, 8 * size + 4, (n, 2)) / 8.0 / size * 2 - 1  # NDC on a 1/8 pixel grid
        z = rng.choice([-0.5, 0.0, 0.25, 0.5, -1.5], n)  # -1.5: beyond the near plane
        pos = np.column_stack([xy * w[:, None], z * w, w])
        colors = rng.choice([0.0, 0.25, 1 / 3, 0.5, 0.9, 1.0], (n, 4))
        draws.append(Draw(mode=mode, positions=tuple(map(tuple, pos.tolist())),
                          colors=tuple(map(tuple, colors.tolist()))))
    return Scene(id=f"t/random{k}", width=size, height=size, draws=tuple(draws),
                 clear_color=(0.1, 0.2, 0.3, 1.0), shade_model=("smooth", "flat")[k % 2],
                 blend=("none", "additive")[(k // 2) % 2], depth_test=bool((k // 4) % 2),
                 depth_func=DEPTH_FUNCS[k % len(DEPTH_FUNCS)], clear_depth=(1.0, 0.5)[(k // 3) % 2],
                 line_width=(1.0, 2.0, 3.0)[k % 3])


@pytest.mark.parametrize("interpolation", ["perspective", "window-linear", "lines-reversed"])
def test_kernels_draw_what_the_fragment_lists_resolve(interpolation):
    rng = np.random.default_rng(3)
    differing, drawn = [], 0
    for k in range(48):
        scene = _random_scene(rng, k)
        bits, rule = (8, 4, 2)[k % 3], ("top-left", "bottom-left")[(k // 5) % 2]
        compiled = render(scene, bits, rule, interpolation=interpolation)
        if not np.array_equal(compiled, render_by_fragments(scene, bits, rule, interpolation=interpolation)):
            differing.append(k)
        drawn += bool((compiled != compiled[0, 0]).any())
    assert not differing, f"scenes {differing} differ"
    assert drawn >= 36  # the scenes draw something (a few are clipped away or fail every depth test)


def test_kernels_with_two_sided_vertex_lighting_match_the_fragment_lists():
    from glconform.run import suite_scenes
    lit = [s for s in suite_scenes(["lighting"]) if s.lighting is not None and s.lighting.two_side
           and s.lighting.stage == "vertex"]
    assert len(lit) >= 8
    for scene in lit:
        assert np.array_equal(render(scene), render_by_fragments(scene)), scene.id


@pytest.mark.parametrize("bands", [1, 3, 7])
def test_lines_drawn_in_any_number_of_bands_are_the_same(bands, monkeypatch):
    # draw_lines splits the rows among threads; wide and steep lines cross the band boundaries
    from glconform.reference import kernels
    monkeypatch.setattr(kernels, "threads", lambda: bands)
    rng = np.random.default_rng(bands)
    for k in range(12):
        points = rng.integers(-8, 8 * 40, (8, 2)) / 8.0
        scene = Scene(id="t/bands", width=40, height=40, projection=pixel_ortho(40, 40), line_width=(1.0, 4.0)[k % 2],
                      draws=(Draw(mode="line_strip", positions=tuple((x, y, 0.0, 1.0) for x, y in points.tolist()),
                                  colors=tuple(map(tuple, rng.uniform(0, 1, (8, 4)).tolist()))),))
        assert np.array_equal(render(scene), render_by_fragments(scene)), k


def test_transform_in_blocks_gives_the_bits_of_one_product():
    # geometry.transform splits large draws into blocks of rows (OpenBLAS would thread one product); every row
    # keeps the bits the single product gives it, also with blocks not a multiple of the kernel's row tile
    from glconform.reference.geometry import TRANSFORM_ROWS, transform
    rng = np.random.default_rng(2)
    for n in (TRANSFORM_ROWS + 1, 3 * TRANSFORM_ROWS - 5, 100003):
        points = rng.normal(0, 1, (n, 4)) * rng.choice([1e-3, 1.0, 1e3], (n, 4))
        matrix = rng.normal(0, 1, (4, 4))
        matrix[0, 1] = matrix[2, 3] = 0.0
        assert np.array_equal((points @ matrix.T).view(np.int64), transform(points, matrix).view(np.int64))


@pytest.mark.parametrize("tie_rule", TIE_RULES)
def test_the_comparators_triangle_walk_lists_what_triangle_fragments_lists(tie_rule):
    # compare.pixels.TriangleRaster walks the kernels' row spans; triangles.triangle_fragments is the numpy form:
    # the same fragments, order and float64 weights for any subset and any set of wanted pixels, on a grid where
    # vertices land on pixel centres and edges (ties), triangles of both windings, slivers, zero-area triangles and
    # triangles past the viewport
    rng = np.random.default_rng(11)
    bits, W, H = 4, 37, 29
    s = 1 << bits
    for trial in range(40):
        n = int(rng.integers(1, 60))
        v = rng.integers(-8 * s, 45 * s, (n, 3, 2))
        on_grid = rng.random((n, 3)) < 0.5  # pixel centres: ties on shared edges and at vertices
        v[on_grid] = (v[on_grid] // s) * s + s // 2
        v[: n // 8, 2] = v[: n // 8, 1]  # zero area
        raster = TriangleRaster(v, bits, W, H)
        subset = np.sort(rng.choice(n, int(rng.integers(0, n + 1)), replace=False))
        wanted = rng.random(W * H) < rng.choice([0.02, 0.3, 1.0])
        t, xy, w = triangle_fragments(v[subset], bits, W, H, tie_rule)
        got = raster.fragments(subset, tie_rule)
        for a, b in zip(got, (t, xy, w)):
            assert np.array_equal(a, b), trial
        keep = wanted[xy[:, 1] * W + xy[:, 0]]
        got = raster.fragments(subset, tie_rule, np.flatnonzero(wanted))
        for a, b in zip(got, (t[keep], xy[keep], w[keep])):
            assert np.array_equal(a, b), trial
        mask = np.zeros(W * H, bool)
        mask[xy[:, 1] * W + xy[:, 0]] = True
        assert np.array_equal(raster.footprint(subset, tie_rule), mask), trial
    for wanted in ([5, 3], [4, 4], [-1, 3], [3, W * H]):  # the per-row bisection needs them in order, in view
        with pytest.raises(ValueError, match="sorted, distinct and in the viewport"):
            raster.fragments(np.arange(len(v)), tie_rule, np.array(wanted))


@pytest.mark.parametrize("bits", [2, 4, 8])
def test_line_fragment_list_is_the_wide_line_fragments_of_lines_py(bits):
    # the comparator's fragment lists (kernels.line_fragment_list) against lines.py, fragment for fragment and in
    # order: random segments, negative and far coordinates, axis-aligned and diagonal ones, points on diamond
    # corners and centres, zero-length segments, widths 1 to 5
    from glconform.reference import kernels
    from glconform.reference.lines import wide_line_fragments
    s = 1 << bits
    rng = np.random.default_rng(bits)
    corners = np.array([[0, 0], [s // 2, 0], [0, s // 2], [s // 2, s // 2], [s, s // 2], [s // 4, 3 * s // 4]])
    a = np.concatenate([rng.integers(-40 * s, 200 * s, (300, 2)), corners[rng.integers(0, 6, 200)] +
                        s * rng.integers(-3, 30, (200, 2))])
    d = np.concatenate([rng.integers(-60 * s, 60 * s, (300, 2)), s * rng.integers(-4, 5, (200, 2)) +
                        corners[rng.integers(0, 6, 200)] * rng.integers(0, 2, (200, 1))])
    d[::17] = 0                      # points
    d[1::13, 1] = 0                  # horizontal
    d[2::11] = d[2::11, :1]          # diagonals
    vertices = np.stack([a, a + d], axis=1).astype(np.int64)
    vertices.flags.writeable = False  # as lines.segment_fragments passes them (scene.arrays.read_only_view)
    for width in (1, 2, 3, 5):
        seg, xy = kernels.line_fragment_list(vertices, bits, width)
        want_seg, want_xy = wide_line_fragments(vertices[:, 0], vertices[:, 1], width, bits)
        assert np.array_equal(seg, want_seg) and np.array_equal(xy, want_xy), width
    assert len(seg) > 10 * len(vertices)
    none = np.zeros((0, 2, 2), np.int64)
    none.flags.writeable = False
    empty = kernels.line_fragment_list(none, bits, 1)
    assert empty[0].shape == (0,) and empty[1].shape == (0, 2)


@pytest.mark.parametrize("clear", [(0.2, 0.4, 0.6, 0.8), (1.0, 0.0, 0.5, 0.0), (0.0, 0.0, 0.0, 1.0)])
def test_the_clear_colour_fills_every_pixel_the_primitives_leave(clear):
    """glClear (GL 4.6 section 17.4.3) writes the clear colour, converted to unsigned normalized 8 bits by
    round(c x 255) (section 2.3.5.2), into every pixel: channel by channel, on both paths; a triangle in one corner
    covers only its own pixels."""
    scene = Scene(id="test/clear", width=7, height=5, clear_color=clear, projection=pixel_ortho(7, 5),
                  draws=(Draw("triangles", ((0, 0), (3, 0), (0, 3)), ((0.0, 1.0, 0.0, 1.0),) * 3),))
    want = [int(c * 255 + 0.5) for c in clear]
    for image in (render(scene), render_by_fragments(scene)):
        drawn = np.zeros((5, 7), bool)
        drawn[0, 0] = drawn[0, 1] = drawn[1, 0] = True  # centres with x + y < 3 (those on x + y = 3: a right edge)
        assert (image[~drawn] == want).all() and (image[drawn] == (0, 255, 0, 255)).all()
