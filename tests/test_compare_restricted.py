"""The comparator looks only where pixels differ: point queries binned into tiles (compare.proximity, TILE pixels a
side), the shading bound at the pixels that ask for it, the triangles rasterized once and read by subset, the image
statistics over the differing pixels. Each restriction against an independent whole-image computation, and broken
images whose only differing pixels sit on tile borders against hand-worked categories."""

from __future__ import annotations

import numpy as np
import pytest

from glconform.compare import compare
from glconform.compare.error_model import pixel_bounds
from glconform.compare.pixels import TriangleRaster
from glconform.compare.proximity import (TILE, boxes_holding, near_any, near_points, segment_neighbourhood,
                                        segments_near_segments)
from glconform.compare.verdict import FAIL, PASS, PASS_ALLOWED
from glconform.reference import render
from glconform.reference.geometry import window_primitives
from glconform.reference.triangles import TIE_RULES, triangle_fragments
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho

S = 3 * TILE  # three tiles a side: every query below sits on or beside a tile border
RED = (1.0, 0.0, 0.0, 1.0)
CLEAR = (0, 0, 0, 255)  # the scenes' clear colour (0, 0, 0, 1) in RGBA8


def p(x, y):
    return (float(x), float(y), 0.0, 1.0)


def brute_distances(p0, p1):
    """(S*S, n) distance of every pixel centre to every segment: the clamped projection, written out here."""
    y, x = np.divmod(np.arange(S * S), S)
    c = np.stack([x + 0.5, y + 0.5], axis=1)[:, None, :]
    d = (p1 - p0)[None]
    t = np.clip(((c - p0[None]) * d).sum(axis=2) / np.maximum((d * d).sum(axis=2), 1e-300), 0.0, 1.0)
    return np.hypot(*(c - p0[None] - t[..., None] * d).transpose(2, 0, 1))


def test_tile_binned_queries_find_what_every_pixel_against_every_segment_finds():
    t = float(TILE)
    # segments on tile borders, through tile corners, ending on borders, a point, and random ones
    p0 = np.array([[t, 0.0], [0.0, t], [t, t], [2 * t, 3.0], [t - 0.5, t + 0.5], [5.25, 7.75], [t, 2 * t]])
    p1 = np.array([[t, S], [S, t], [2 * t, 2 * t], [2 * t, t], [t - 0.5, t + 0.5], [40.5, 9.0], [2 * t, 2 * t]])
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-4, S + 4, (40, 2))
    p0, p1 = np.concatenate([p0, q0]), np.concatenate([p1, q0 + rng.normal(0, 12, (40, 2))])
    dist = brute_distances(p0, p1)
    pids = np.arange(S * S)
    for radius in (0.0, 2.0 ** -7, 0.5, 1.0, 1.5, 3.0):  # 0.5 reaches the centres beside a border exactly
        row, seg, d = near_points(pids, p0, p1, radius, S, S)
        want = np.argwhere(dist <= radius)
        assert sorted(zip(row.tolist(), seg.tolist())) == sorted(map(tuple, want.tolist())), radius
        assert np.allclose(d, dist[row, seg])
        assert np.array_equal(near_any(pids, p0, p1, radius, S, S), (dist <= radius).any(axis=1))
        few = pids[::97]  # few enough pairs to be tested without binning
        assert np.array_equal(near_any(few, p0, p1, radius, S, S), (dist[few] <= radius).any(axis=1))
    # a segment on the border x = TILE is 0.5 from the centres of columns TILE - 1 and TILE, inclusive
    border = np.array([[t, 0.0]]), np.array([[t, S]])
    at = np.array([5 * S + TILE - 1, 5 * S + TILE, 5 * S + TILE + 1])
    assert near_any(at, *border, 0.5, S, S).tolist() == [True, True, False]


def test_triangle_raster_subsets_are_the_subsets_rasterized_alone():
    rng = np.random.default_rng(7)
    vertices = np.rint(rng.uniform(-8, S + 8, (60, 3, 2)) * 256).astype(np.int64)
    raster = TriangleRaster(vertices, 8, S, S)
    for rule in TIE_RULES:
        for subset in (np.array([3, 17, 40]), np.arange(0, 60, 2), np.arange(60), np.arange(5, 60)):
            got = raster.fragments(subset, rule)
            want = triangle_fragments(vertices[subset], 8, S, S, rule)
            for g, w in zip(got, want):
                assert np.array_equal(g, w)


def quad(shade="flat", colors=None):
    """Two triangles covering [4, 44]^2, their shared diagonal through the centre of pixel (16, 16)."""
    a, b, c, d = p(4, 4), p(44, 4), p(44, 44), p(4, 44)
    return Scene(id="triangles/tiles", width=S, height=S, projection=pixel_ortho(S, S), shade_model=shade,
                 draws=(Draw(mode="triangles", positions=(a, b, c, a, c, d), colors=colors or (RED,) * 6),))


def test_shading_bound_at_some_pixels_is_the_whole_image_bound_there():
    colours = ((1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 1.0), (0.0, 0.0, 1.0, 1.0)) * 2
    scene = quad("smooth", colours)
    whole = pixel_bounds(scene, 8, 8)
    # tile borders, the diagonal, the quad's edges (the edge union reads 4-neighbours), outside it, corners
    xy = [(15, 15), (16, 16), (15, 16), (31, 32), (32, 31), (4, 20), (3, 20), (43, 43), (44, 44), (0, 0), (47, 47)]
    ids = np.array(sorted(y * S + x for x, y in xy))
    part = pixel_bounds(scene, 8, 8, ids=ids)
    assert np.array_equal(part.lo, whole.lo[ids]) and np.array_equal(part.hi, whole.hi[ids])
    assert np.array_equal(part.covered, whole.covered[ids])
    assert part.terms_at(16 * S + 16, 0) == whole.terms_at(16 * S + 16, 0)


def test_broken_pixels_on_tile_borders_keep_their_hand_worked_categories():
    scene = quad()
    expected = render(scene)
    assert expected[16, 16].tolist() == [255, 0, 0, 255] and expected[31, 16].tolist() == [255, 0, 0, 255]
    actual = expected.copy()
    actual[16, 16] = CLEAR  # centre (16.5, 16.5) on the shared diagonal, produced by neither triangle: a gap
    actual[31, 16] = CLEAR  # centre (16.5, 31.5), 15/sqrt(2) px from the diagonal, 12.5 from the edges: coverage
    actual[15, 32] = (200, 0, 0, 255)  # covered in both, flat red read as 200: outside its bound, shading
    result = compare(scene, expected, actual, flip=False)
    assert result.verdict.verdict == FAIL
    assert result.verdict.counts == {"gap": 1, "coverage": 1, "shading": 1}
    cmap = result.category_map
    assert (cmap[16, 16], cmap[31, 16], cmap[15, 32]) == (3, 6, 7)  # gap, coverage, shading
    assert int(np.count_nonzero(cmap)) == 3


def test_a_line_missing_an_inner_fragment_on_a_tile_border_breaks_rule_1():
    # x-major, 0.1 below the centres of row 16: one fragment per column, each inner one required (14.5.1 rule 1)
    scene = Scene(id="lines/tiles", width=S, height=S, projection=pixel_ortho(S, S),
                  draws=(Draw(mode="lines", positions=(p(2.2, 16.4), p(40.2, 16.4)), colors=(RED, RED)),))
    expected = render(scene)
    assert [x for x in range(S) if expected[16, x, 0]] == list(range(2, 40))
    for x in (TILE - 1, TILE, 2 * TILE - 1, 2 * TILE):
        actual = expected.copy()
        actual[16, x] = CLEAR
        result = compare(scene, expected, actual, flip=False)
        assert result.verdict.verdict == FAIL, x
        assert result.verdict.counts == {"diamond-exit: violation": 1}, x
        assert result.category_map[16, x] == 2
        rule1 = [f for f in result.verdict.findings if f.rule == "rule 1"]
        assert rule1 and rule1[0].reference_pixels == ((x, 16),)


@pytest.mark.parametrize("alpha_bits", [8, 0])
def test_statistics_count_every_channel_of_the_pixels_that_differ(alpha_bits):
    scene = quad()
    expected = render(scene)
    actual = expected.copy()
    actual[20, 30, 3] = 245  # inside the quad, alpha only: 10 LSB (flat alpha 1 allows 254..255)
    actual[45, 46, 1] = 6    # green on the clear colour, 2 px beyond the quad's corner (44, 44)
    result = compare(scene, expected, actual, flip=False, alpha_bits=alpha_bits)
    stats = result.verdict.stats
    n = S * S * 4  # every channel of both images, whatever the backend compares
    assert stats["mean_error"] == pytest.approx(16 / n) and stats["max_error"] == 10.0
    assert stats["mse"] == pytest.approx((100 + 36) / n)
    # without destination alpha the alpha difference is not compared: one differing pixel
    assert stats["differing_pixels"] == (2.0 if alpha_bits else 1.0)
    assert result.verdict.verdict == FAIL
    assert result.verdict.counts == ({"coverage": 1, "shading": 1} if alpha_bits else {"coverage": 1})


def test_an_alpha_only_difference_is_identical_for_a_backend_without_alpha():
    scene = quad()
    expected = render(scene)
    actual = expected.copy()
    actual[20, 30, 3] = 245
    result = compare(scene, expected, actual, flip=False, alpha_bits=0)
    assert result.verdict.verdict == PASS and result.verdict.counts == {}
    assert result.verdict.stats["differing_pixels"] == 0.0
    assert result.verdict.stats["max_error"] == 10.0
    assert window_primitives(scene, 8)[1].vertices.shape == (2, 3, 2)


def test_a_missing_fragment_among_many_segments_is_judged_on_its_own_segment():
    # eleven x-major segments 4 px apart (rows 2, 6, ..., 42) and a y-major one crossing them all at x = 32: the
    # comparator reads only the segments near the differing pixel; the one missing an inner fragment breaks rule 1
    ends = [(p(2.2, 4 * k + 2.4), p(44.2, 4 * k + 2.4)) for k in range(11)] + [(p(32.4, 1.2), p(32.4, 46.2))]
    scene = Scene(id="lines/many", width=S, height=S, projection=pixel_ortho(S, S),
                  draws=(Draw(mode="lines", positions=tuple(v for e in ends for v in e), colors=(RED,) * 24),))
    expected = render(scene)
    for x, k in ((TILE, 3), (TILE - 1, 3), (TILE, 10), (TILE - 1, 0)):
        row = 4 * k + 2
        assert expected[row, x, 0] == 255
        actual = expected.copy()
        actual[row, x] = CLEAR
        result = compare(scene, expected, actual, flip=False)
        assert result.verdict.counts == {"diamond-exit: violation": 1}, (x, k)
        assert result.category_map[row, x] == 2 and int(np.count_nonzero(result.category_map)) == 1
        rule1 = [f for f in result.verdict.findings if f.rule == "rule 1"]
        assert [f.primitives for f in rule1] == [((0, k),)] and rule1[0].reference_pixels == ((x, row),)


def test_segments_near_segments_is_the_pairwise_distance():
    """Against the distance from points sampled densely along each chosen segment to every segment (the clamped
    projection, written out here): at most 0.03 px over the true distance; crossings at 0."""
    rng = np.random.default_rng(5)
    p0, p1 = rng.uniform(0, 60, (80, 2)), rng.uniform(0, 60, (80, 2))
    p1[:5] = p0[:5]  # points
    chosen = np.array([3, 17, 40])
    t = np.linspace(0, 1, 2001)
    c = (p0[chosen, None, :] + t[None, :, None] * (p1 - p0)[chosen, None, :]).reshape(-1, 1, 2)  # (6003, 1, 2)
    d = (p1 - p0)[None]
    u = np.clip(((c - p0[None]) * d).sum(axis=2) / np.maximum((d * d).sum(axis=2), 1e-300), 0.0, 1.0)
    dense = np.hypot(*(c - p0[None] - u[..., None] * d).transpose(2, 0, 1)).min(axis=0)  # (80,)
    for radius in (0.5, 3.0, 7.0):
        got = segments_near_segments(p0, p1, chosen, radius)
        assert np.all(got[dense <= radius]) and not np.any(got[dense > radius + 0.05]), radius
        assert np.all(got[chosen])


def _random_lines(rng, size, count, mode, width):
    pts = (rng.uniform(0, size, (count, 1, 2)) + rng.uniform(-size / 6, size / 6, (count, 2, 2))).reshape(-1, 2)
    if mode == "line_strip":
        pts = np.cumsum(rng.uniform(-size / 8, size / 8, (count, 2)), axis=0) + size / 2
    far = rng.random(len(pts)) < 0.03  # some clipped, some beyond the guard band
    pts[far] = (pts[far] - size / 2) * rng.choice([3.0, 1e7], far.sum())[:, None] + size / 2
    colours = rng.uniform(0.1, 1, (len(pts), 4))
    colours[:, 3] = 1
    return Scene(id="lines/random", width=size, height=size, projection=pixel_ortho(size, size), line_width=width,
                 draws=(Draw(mode, tuple(p(x, y) for x, y in pts), tuple(map(tuple, colours.tolist()))),))


def test_a_local_difference_is_judged_on_the_segments_near_it_as_on_all_of_them(monkeypatch):
    """The line rules over the segments near the differing pixels only (compare.lines._restricted) give what they
    give over every segment: verdict, counts, findings (segments named by their index in the scene) and the
    category map, for damaged boxes and moved fragments in scenes of a few hundred segments."""
    import glconform.compare.lines as lines
    from glconform.classic import BresenhamBackend
    rng = np.random.default_rng(11)
    used = []
    real = lines._restricted

    def restricted(ctx, asked, checked):
        """Also checks what the restriction rests on: every segment with a candidate at an asked pixel (within
        capture reach of it) or a diamond-exit fragment there is kept."""
        out = real(ctx, asked, checked)
        used.append(out is not ctx)
        if out is not ctx:
            reach = lines.CAPTURE_PX + (ctx.width - 1) / 2
            v0, v1 = ctx.lines.vertices[:, 0] / ctx.s, ctx.lines.vertices[:, 1] / ctx.s
            near = segment_neighbourhood(v0, v1, reach, ctx.W, ctx.H, asked)[0]
            wanted = np.union1d(near, ctx.seg_e[ctx.use_e & asked[ctx.pid_e]])
            assert np.all(np.isin(wanted, out.segment_ids))
        return out
    monkeypatch.setattr(lines, "_restricted", restricted)
    for trial in range(12):
        size, mode, width = (128, 256)[trial % 2], ("lines", "line_strip")[trial // 2 % 2], (1.0, 1.0, 2.0)[trial % 3]
        scene = _random_lines(rng, size, int(rng.integers(60, 300)), mode, width)
        expected = render(scene)
        x, y = rng.integers(0, size - 24, 2)
        actual = expected.copy()
        if trial % 3 == 1:  # Bresenham's pixels in a 24 px box: rule 1 and 2 deviations among many segments
            actual[y:y + 24, x:x + 24] = BresenhamBackend().render(scene)[y:y + 24, x:x + 24]
        else:
            actual[y:y + 12, x:x + 12, trial % 3] ^= 0x5a
        judged = []
        for share in (-1.0, lines.RESTRICT_BELOW):  # never restricted, then as compare() runs
            monkeypatch.setattr(lines, "RESTRICT_BELOW", share)
            c = compare(scene, expected, actual, flip="never")
            judged.append((c.verdict.verdict, c.verdict.message, c.verdict.counts,
                           [(f.category, f.rule, f.message, f.pixels, f.primitives) for f in c.verdict.findings],
                           c.category_map.tobytes()))
        assert judged[0] == judged[1], trial
    assert sum(used) >= 6  # most of them were judged on part of their segments


def _forty_segments() -> Scene:
    """Forty x-major segments 6 px apart (rows 6k + 3) in 256^2: a difference on one is judged among its neighbours
    only (compare.lines._restricted)."""
    ends = [(p(2.2, 6 * k + 3.4), p(120.2, 6 * k + 3.4)) for k in range(40)]
    return Scene(id="lines/forty", width=256, height=256, projection=pixel_ortho(256, 256),
                 draws=(Draw(mode="lines", positions=tuple(v for e in ends for v in e), colors=(RED,) * 80),))


def test_a_finding_of_a_restricted_context_names_the_segment_by_its_index_in_the_scene():
    # forty x-major segments 6 px apart; a missing inner fragment of segment 30 is judged among its neighbours only
    scene = _forty_segments()
    expected = render(scene)
    actual = expected.copy()
    actual[6 * 30 + 3, 60] = CLEAR
    result = compare(scene, expected, actual, flip="never")
    assert result.verdict.counts == {"diamond-exit: violation": 1}
    rule1 = [f for f in result.verdict.findings if f.rule == "rule 1"]
    assert len(rule1) == 1 and rule1[0].message.startswith("rule 1: segment 30 (draw 0, primitive 30: ")
    assert rule1[0].reference_pixels == ((60, 183),)


def test_an_end_fragment_omitted_among_many_segments_is_an_allowed_deviation():
    # the forty segments again: segment 30 without its last fragment is rule 2's one-fragment allowance at an end
    # (14.5.1), judged among its neighbours only: a pass, the pixel an allowed deviation
    scene = _forty_segments()
    expected = render(scene)
    row = 6 * 30 + 3
    last = int(np.flatnonzero(expected[row, :, 0])[-1])
    actual = expected.copy()
    actual[row, last] = CLEAR
    result = compare(scene, expected, actual, flip="never")
    assert result.verdict.verdict == PASS_ALLOWED and result.verdict.counts == {"diamond-exit: allowed": 1}
    assert result.category_map[row, last] == 1 and int(np.count_nonzero(result.category_map)) == 1


def test_boxes_holding_are_the_boxes_that_hold_a_pixel_centre():
    rng = np.random.default_rng(11)
    lo = rng.uniform(-3, S, (80, 2))
    hi = lo + rng.uniform(0, 12, (80, 2))
    hi[0] = lo[0]  # a box of one point
    for pids in (rng.integers(0, S * S, 40), rng.integers(0, S * S, 3000), np.zeros(0, np.int64)):
        c = np.stack([pids % S + 0.5, pids // S + 0.5], axis=1)[:, None, :]
        inside = np.all((lo[None] <= c) & (c <= hi[None]), axis=2)  # every pixel against every box
        got = boxes_holding(pids, lo, hi, S, S)
        assert got.tolist() == np.flatnonzero(inside.any(axis=0)).tolist()
