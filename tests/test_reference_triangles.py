"""Reference triangle rasterization: point sampling, watertight shared edges, translation invariance (14.6.1)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from glconform.reference import render
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho

UNIT = 16  # additive counting: every triangle adds 16, so a pixel value of 16 k means k hits


def counting_scene(triangles, width, height):
    flat = [p for tri in triangles for p in tri]
    c = (UNIT / 255,) * 4
    return Scene(id="t/mesh", width=width, height=height, projection=pixel_ortho(width, height),
                 clear_color=(0, 0, 0, 0), blend="additive",
                 draws=(Draw(mode="triangles", positions=tuple((x, y, 0, 1) for x, y in flat),
                             colors=(c,) * len(flat)),))


def jittered_grid(rng_values, cells, cell_size, origin, diag):
    """A grid of (cells+1)^2 vertices on the 1/256 grid, interior vertices jittered by at most a quarter cell so every quad stays convex; cells split by a diagonal."""
    n = cells + 1
    pts = np.zeros((n, n, 2))
    k = 0
    for i in range(n):
        for j in range(n):
            x, y = origin[0] + i * cell_size, origin[1] + j * cell_size
            if 0 < i < cells and 0 < j < cells:
                x += rng_values[k % len(rng_values)][0]
                y += rng_values[k % len(rng_values)][1]
                k += 1
            pts[i, j] = (round(x * 256) / 256, round(y * 256) / 256)
    tris = []
    for i in range(cells):
        for j in range(cells):
            a, b, c, d = pts[i, j], pts[i + 1, j], pts[i + 1, j + 1], pts[i, j + 1]
            if diag[(i * cells + j) % len(diag)]:
                tris += [(a, b, c), (a, c, d)]
            else:
                tris += [(a, b, d), (b, c, d)]
    return [tuple(tuple(p) for p in t) for t in tris]


def mesh_interior_counts(tris, width, height):
    """For each pixel centre: whether it is strictly inside the mesh's outer square and farther than 1e-6 from
    every triangle edge (so no tie), and then how many triangles contain it (float barycentrics suffice there)."""
    cx, cy = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    inside_count = np.zeros(cx.shape, int)
    near_edge = np.zeros(cx.shape, bool)
    for tri in tris:
        (x0, y0), (x1, y1), (x2, y2) = tri
        signs = []
        for (ax, ay), (bx, by) in (((x0, y0), (x1, y1)), ((x1, y1), (x2, y2)), ((x2, y2), (x0, y0))):
            f = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            length = np.hypot(bx - ax, by - ay)
            near_edge |= (np.abs(f) / length < 1e-6) & (cx >= min(ax, bx) - 1e-6) & (cx <= max(ax, bx) + 1e-6) \
                & (cy >= min(ay, by) - 1e-6) & (cy <= max(ay, by) + 1e-6)
            signs.append(f)
        s = np.stack(signs)
        inside_count += (np.all(s > 0, axis=0) | np.all(s < 0, axis=0)).astype(int)
    return inside_count, near_edge


@settings(max_examples=25, deadline=None)
@given(jitter=st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), min_size=1, max_size=30),
       diag=st.lists(st.booleans(), min_size=1, max_size=16), cells=st.integers(2, 5))
def test_shared_edge_mesh_every_centre_exactly_once(jitter, diag, cells):
    size = 5.0
    tris = jittered_grid(jitter, cells, size, (2.0, 2.0), diag)
    width = height = int(2 + cells * size + 3)
    counts = render(counting_scene(tris, width, height))[:, :, 0].astype(int) // UNIT
    expected, tie = mesh_interior_counts(tris, width, height)
    clear = ~tie
    # away from edges the count is the geometric one: 1 inside the mesh, 0 outside
    assert np.array_equal(counts[clear], expected[clear])
    # every centre is hit at most once, including those exactly on shared edges and vertices
    assert counts.max() <= 1
    # centres exactly on interior shared edges (strictly inside the outer square) are produced exactly once
    lo, hi = 2.0, 2.0 + cells * size
    cx, cy = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    interior = (cx > lo) & (cx < hi) & (cy > lo) & (cy < hi)
    assert np.all(counts[interior] == 1)


def test_centres_exactly_on_a_shared_diagonal_and_vertex():
    # square [2, 10]^2 split by the diagonal y = x, which passes through the centres (k + 0.5, k + 0.5)
    tris = [((2, 2), (10, 2), (10, 10)), ((2, 2), (10, 10), (2, 10))]
    counts = render(counting_scene(tris, 12, 12))[:, :, 0] // UNIT
    assert counts[2:10, 2:10].tolist() == [[1] * 8] * 8
    assert counts.sum() == 64
    # a fan of 8 triangles around (6.5, 6.5), a pixel centre, which lies on all 8 triangles
    c = (6.5, 6.5)
    ring = [(2.5, 2.5), (6.5, 2.5), (10.5, 2.5), (10.5, 6.5), (10.5, 10.5), (6.5, 10.5), (2.5, 10.5), (2.5, 6.5)]
    fan = [(c, ring[i], ring[(i + 1) % 8]) for i in range(8)]
    counts = render(counting_scene(fan, 14, 14))[:, :, 0] // UNIT
    assert counts[6, 6] == 1
    assert counts.max() == 1


@pytest.mark.parametrize("dx,dy", [(1, 0), (0, 1), (3, 2), (-2, 5)])
def test_integer_translation_invariance(dx, dy):
    rng = np.random.default_rng(11)
    pts = np.round(rng.uniform(8, 20, (12, 3, 2)) * 256) / 256
    tris = [tuple(map(tuple, t)) for t in pts]
    moved = [tuple((x + dx, y + dy) for x, y in t) for t in tris]
    a = render(counting_scene(tris, 40, 40))
    b = render(counting_scene(moved, 40, 40))
    assert np.array_equal(np.roll(a, (dy, dx), axis=(0, 1)), b)


def test_point_sampling_small_triangle_and_degenerate():
    # triangle (1, 1), (4, 1), (1, 4): centres (x+.5, y+.5) with x, y >= 1 and x + y + 1 < 5 (strictly inside the
    # hypotenuse x + y = 5): (1,1) (1,2) (2,1) (1,3)? 1.5+3.5 = 5 is on the hypotenuse -> tie; count the rest.
    counts = render(counting_scene([((1, 1), (4, 1), (1, 4))], 6, 6))[:, :, 0] // UNIT
    strictly = {(1, 1), (1, 2), (2, 1)}
    on_hyp = {(1, 3), (2, 2), (3, 1)}
    got = {(int(x), int(y)) for y, x in zip(*np.nonzero(counts))}
    assert strictly <= got <= strictly | on_hyp
    # the hypotenuse goes up-left (dy > 0), a right edge: top-left owns it not, so the tie centres are not produced
    assert got == strictly
    # zero area: nothing
    assert render(counting_scene([((1, 1), (3, 3), (5, 5))], 6, 6)).max() == 0


def _depth_scene(name):
    from glconform.scene.families import scenes_for
    return next(s for s in scenes_for("triangles") if s.id == f"triangles/depth/{name}")


def _colour_counts(image):
    values, counts = np.unique(image.reshape(-1, 4)[:, :3], axis=0, return_counts=True)
    return {tuple(int(c) for c in v): int(n) for v, n in zip(values, counts)}


def test_depth_less_hides_the_far_square_in_either_order():
    # near square [4, 20]^2 (z 0.5, red 255,32,32) and far square [12, 28]^2 (z -0.5, green 32,255,32):
    # 16 x 16 = 256 centres each, overlapping in [12, 20]^2 = 64 centres, which stay red in both orders
    for name in ("overlap/near-first", "overlap/far-first"):
        counts = _colour_counts(render(_depth_scene(name)))
        assert counts[(255, 32, 32)] == 256 and counts[(32, 255, 32)] == 256 - 64


def test_depth_less_rejects_equal_depth():
    # the same 20 x 20 square twice at one depth: every later fragment has an equal depth and fails GL_LESS
    counts = _colour_counts(render(_depth_scene("equal-depth")))
    assert counts == {(0, 0, 0): 32 * 32 - 400, (32, 32, 255): 400}


def test_depth_in_perspective_is_order_independent():
    assert np.array_equal(render(_depth_scene("perspective/near-last")),
                          render(_depth_scene("perspective/near-first")))
