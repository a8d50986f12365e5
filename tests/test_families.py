"""The parameterized scene families: count, stable unique ids, JSON round trips, the required sub-groups, and
geometric properties of the scenes checked independently of the generators (watertight tilings, line separation,
exact special coordinates worked out by hand)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

from glconform.scene import Draw, Scene, dumps_scene, scene_from_dict, scene_hash, scene_to_dict
from glconform.scene.families import all_scenes, family_names, scenes_for
from glconform.scene.features import scene_features
from glconform.scene.matrices import pixel_ortho

ID = re.compile(r"^[a-z]+(/[a-z0-9][a-z0-9._-]*)+$")


@pytest.fixture(scope="module")
def scenes():
    return all_scenes()


@pytest.fixture(scope="module")
def by_id(scenes):
    return {s.id: s for s in scenes}


def _digest(scenes) -> str:
    return hashlib.sha256("\n".join(f"{s.id} {scene_hash(s)}" for s in scenes).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------------- the list


def test_at_least_600_scenes_with_unique_ids(scenes):
    assert len(scenes) >= 600
    ids = [s.id for s in scenes]
    assert len(set(ids)) == len(ids)


def test_ids_and_contents_are_stable_across_calls_and_processes(scenes):
    # the generators themselves, called again (scenes_for keeps what they built the first time)
    from glconform.scene.families import lighting, lines, triangles
    assert _digest([s for family in (lines, triangles, lighting) for s in family.scenes()]) == _digest(scenes)
    # a fresh interpreter with another hash seed: no dependence on set or dict-of-object ordering
    code = ("import hashlib; from glconform.scene import scene_hash; from glconform.scene.families import "
            "all_scenes; print(hashlib.sha256('\\n'.join(f'{s.id} {scene_hash(s)}' for s in all_scenes())"
            ".encode()).hexdigest())")
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == _digest(scenes)


def test_families_and_lookup(scenes):
    assert family_names() == ["lines", "triangles", "lighting"]
    assert {s.family for s in scenes} == set(family_names())
    for family in family_names():
        got = scenes_for(family)
        assert got and all(s.family == family for s in got)
    assert sum(len(scenes_for(f)) for f in family_names()) == len(scenes)
    with pytest.raises(ValueError, match="allowed values: lines, triangles, lighting"):
        scenes_for("points")


def test_ids_descriptions_and_parameters(scenes):
    for s in scenes:
        assert ID.match(s.id), s.id
        assert s.description and "\n" not in s.description, s.id
        assert s.parameters, s.id
        names = [k for k, _ in s.parameters]
        assert len(names) == len(set(names)), s.id


REQUIRED_GROUPS = [
    *(f"lines/octant{k}/" for k in range(1, 9)),
    "lines/diamond-corner/", "lines/diamond-edge/", "lines/pixel-centre/", "lines/pixel-corner/",
    "lines/horizontal/", "lines/vertical/", "lines/diagonal/", "lines/zero-length/", "lines/subpixel-length/",
    "lines/clip/", "lines/strip/", "lines/strip-turn/", "lines/loop/", "lines/wide/width2/", "lines/wide/width3/",
    "lines/wide/width5/", "lines/flat/", "lines/smooth/",
    "triangles/fan/", "triangles/mesh-grid/", "triangles/mesh-jitter/", "triangles/strip/", "triangles/sliver/",
    "triangles/centre-on-edge/", "triangles/centre-on-vertex/", "triangles/tiny/", "triangles/large/",
    "triangles/degenerate/", "triangles/clip-near/", "triangles/clip-side/", "triangles/perspective-colour/",
    "triangles/flat/triangles/", "triangles/flat/strip/", "triangles/flat/fan/",
    "lighting/ambient/", "lighting/diffuse/", "lighting/specular/", "lighting/directional/", "lighting/positional/",
    "lighting/attenuation/", "lighting/spot/", "lighting/multi/", "lighting/colour/red-on-green/",
    "lighting/emission/", "lighting/local-viewer/", "lighting/two-sided/", "lighting/separate-specular/",
    "lighting/shade/flat/", "lighting/shade/smooth/", "lighting/frame/", "lighting/edge/", "lighting/normals/",
    "lighting/defaults/", "lighting/colour-material/", "lighting/shader/",
]


@pytest.mark.parametrize("prefix", REQUIRED_GROUPS)
def test_required_sub_group_exists(by_id, prefix):
    assert any(i.startswith(prefix) for i in by_id), prefix


def test_every_scene_round_trips_through_json(scenes):
    for s in scenes:
        assert scene_from_dict(scene_to_dict(s)) == s, s.id
        again = scene_from_dict(json.loads(dumps_scene(s, indent=None)))
        assert again == s, s.id
        assert scene_hash(again) == scene_hash(s), s.id  # no int/float drift between generated and loaded


def test_scenes_are_small(scenes):
    big = [s for s in scenes if s.width * s.height > 64 * 64]
    assert all(s.width <= 256 and s.height <= 256 for s in scenes)
    assert len(big) <= len(scenes) // 50, [s.id for s in big]


# ---------------------------------------------------------------------------------------------------- geometry


def window_xyw(s, draw) -> np.ndarray:
    """Window x, y and clip w of every vertex of a draw (GL 2.1 section 2.11: modelview, projection, divide,
    viewport), computed here from the matrices."""
    p = np.asarray(draw.positions, dtype=np.float64)
    clip = (np.asarray(s.projection) @ np.asarray(s.modelview) @ p.T).T
    w = clip[:, 3]
    x = (clip[:, 0] / w + 1) / 2 * s.width
    y = (clip[:, 1] / w + 1) / 2 * s.height
    return np.stack([x, y, w], axis=1)


def triangles_of(draw) -> list[tuple[int, int, int]]:
    """Vertex indices of each triangle, in GL's orientation-preserving order (GL 4.6 section 10.1)."""
    n = len(draw.positions)
    if draw.mode == "triangles":
        return [(i, i + 1, i + 2) for i in range(0, n - 2, 3)]
    if draw.mode == "triangle_strip":
        return [(i, i + 1, i + 2) if i % 2 == 0 else (i + 1, i, i + 2) for i in range(n - 2)]
    return [(0, i + 1, i + 2) for i in range(n - 2)]


def segments_of(draw) -> list[tuple[int, int]]:
    n = len(draw.positions)
    if draw.mode == "lines":
        return [(i, i + 1) for i in range(0, n - 1, 2)]
    segs = [(i, i + 1) for i in range(n - 1)]
    return segs + [(n - 1, 0)] if draw.mode == "line_loop" else segs


def is_2d(s) -> bool:
    return s.projection == pixel_ortho(s.width, s.height) and s.modelview == tuple(
        tuple(float(i == j) for j in range(4)) for i in range(4))


def test_2d_scenes_use_the_subpixel_grid(scenes):
    """Object = window coordinates, every x and y a multiple of 1/16 (snapped unchanged at 4 or 8 bits)."""
    count = 0
    for s in scenes:
        if s.family == "lighting" or not is_2d(s):
            continue
        count += 1
        for d in s.draws:
            xy = np.asarray(d.positions)[:, :2] * 16
            assert np.array_equal(xy, np.round(xy)), s.id
            assert all(p[3] == 1.0 for p in d.positions), s.id
    assert count >= 500


def _mesh(s):
    tris = []
    for d in s.draws:
        xyw = window_xyw(s, d)
        assert (xyw[:, 2] > 0).all(), s.id
        tris += [xyw[list(t), :2] for t in triangles_of(d)]
    return np.asarray(tris)


def _area2(t):
    return (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])


def _cover_count(tris, pts):
    """How many (counter-clockwise) triangles contain each point strictly."""
    a, b, c = tris[:, 0][:, None, :], tris[:, 1][:, None, :], tris[:, 2][:, None, :]
    p = pts[None, :, :]

    def edge(u, v):
        return (v[..., 0] - u[..., 0]) * (p[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (p[..., 0] - u[..., 0])

    inside = (edge(a, b) > 0) & (edge(b, c) > 0) & (edge(c, a) > 0)
    return inside.sum(axis=0)


def _winding(edges, pts):
    """Winding number of closed directed boundary edges around each point (crossing rule)."""
    a, b = edges[:, 0][:, None, :], edges[:, 1][:, None, :]
    p = pts[None, :, :]
    side = (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])
    up = (a[..., 1] <= p[..., 1]) & (b[..., 1] > p[..., 1]) & (side > 0)
    down = (a[..., 1] > p[..., 1]) & (b[..., 1] <= p[..., 1]) & (side < 0)
    return up.sum(axis=0) - down.sum(axis=0)


def tiling_problem(s) -> str | None:
    """What keeps a scene from being a counted tiling strictly inside the viewport, or None. Every sample point
    inside the region's boundary must be covered exactly once and every point outside never; the boundary must be
    one closed loop (no hole, no T-junction crack)."""
    if s.blend != "additive" or s.lighting is not None:
        return "not additive, or lit"
    for d in s.draws:
        if d.colors is None or set(d.colors) != {(16 / 255,) * 4}:
            return "colours are not all 16/255"
    tris = _mesh(s)
    if not ((tris[..., 0] > 0).all() and (tris[..., 0] < s.width).all() and (tris[..., 1] > 0).all()
            and (tris[..., 1] < s.height).all()):
        return "a vertex is not strictly inside the viewport"
    real = tris[np.abs(_area2(tris)) > 1e-9]
    if not (_area2(real) > 0).all():
        return "a triangle is clockwise (folded)"
    # directed edges: each used once; an interior edge twice, in opposite directions
    keys = [tuple(np.round(np.concatenate([t[i], t[(i + 1) % 3]]) * 4096).astype(np.int64))
            for t in real for i in range(3)]
    if len(set(keys)) != len(keys):
        return "an edge is used twice in the same direction"
    keyset = set(keys)
    boundary = [k for k in keys if (k[2], k[3], k[0], k[1]) not in keyset]
    following = {(k[0], k[1]): (k[2], k[3]) for k in boundary}
    if len(following) != len(boundary):
        return "the boundary touches itself"
    start = next(iter(following))
    v, steps = following[start], 1
    while v != start and v in following and steps <= len(boundary):
        v, steps = following[v], steps + 1
    if steps != len(boundary):
        return "the boundary is not one closed loop (a hole or a crack)"
    edges = np.asarray([np.asarray(k, dtype=np.float64).reshape(2, 2) / 4096 for k in boundary])
    xs, ys = np.meshgrid(np.arange(s.width) + 0.5 + 1 / 37, np.arange(s.height) + 0.5 + 1 / 53)
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    winding = _winding(edges, pts)
    if not np.array_equal(_cover_count(real, pts), winding) or winding.max() != 1:
        return "triangles overlap"
    return None


def test_watertight_scenes_are_counted_tilings_inside_the_viewport(scenes):
    tight = [s for s in scenes if s.watertight]
    assert len(tight) >= 100
    for s in tight:
        assert s.family == "triangles", s.id
        assert tiling_problem(s) is None, f"{s.id}: {tiling_problem(s)}"


def _counted(triangles):
    c = (16 / 255,) * 4
    pts = [(float(x), float(y), 0.0, 1.0) for t in triangles for x, y in t]
    return Scene(id="t/x", width=16, height=16, projection=pixel_ortho(16, 16), blend="additive", watertight=True,
                 draws=(Draw(mode="triangles", positions=tuple(pts), colors=(c,) * len(pts)),))


def test_the_tiling_check_catches_broken_meshes():
    a, b, c, d, e = (2, 2), (10, 2), (10, 10), (2, 10), (6, 6)
    assert tiling_problem(_counted([(a, b, c), (a, c, d)])) is None
    assert "clockwise" in tiling_problem(_counted([(a, b, c), (a, d, c)]))
    # two counter-clockwise triangles covering the same quad twice
    assert tiling_problem(_counted([(a, b, c), (a, c, d), (a, b, d)])) is not None
    # a 3x3 grid is fine; without its centre cell it has a hole (two boundary loops)
    hole = [((x, y), (x + 4, y), (x + 4, y + 4)) for x in (2, 6, 10) for y in (2, 6, 10)]
    hole += [((x, y), (x + 4, y + 4), (x, y + 4)) for x in (2, 6, 10) for y in (2, 6, 10)]
    assert tiling_problem(_counted(hole)) is None
    assert "closed loop" in tiling_problem(_counted([t for t in hole if t[0] != (6, 6)]))
    # a T-junction: e splits edge a-c on one side only, leaving a crack of zero width along it
    assert tiling_problem(_counted([(a, b, c), (a, c, d)][:1] + [(a, e, d), (e, c, d)])) is not None
    assert "viewport" in tiling_problem(_counted([((0, 0), b, c)]))


def _segment_distance(p, q, r, t) -> float:
    """Distance between segments pq and rt in the plane (0 if they cross)."""
    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def point_seg(x, a, b):
        ab = b - a
        L = float(ab @ ab)
        u = 0.0 if L == 0 else min(max(float((x - a) @ ab) / L, 0.0), 1.0)
        return float(np.hypot(*(a + u * ab - x)))

    d1, d2, d3, d4 = cross(p, q, r), cross(p, q, t), cross(r, t, p), cross(r, t, q)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0
    return min(point_seg(p, r, t), point_seg(q, r, t), point_seg(r, p, q), point_seg(t, p, q))


def test_lines_of_a_scene_are_apart_and_coloured_off_the_background(scenes):
    """Lines must be recoverable from the image: distinct lines (and non-adjacent segments of one strip or
    loop) at least 2 px apart; every RGB channel of every line colour off the black clear colour."""
    multi = 0
    for s in scenes:
        if s.family != "lines":
            continue
        assert s.clear_color == (0.0, 0.0, 0.0, 1.0), s.id
        lines = []  # (owner, adjacent-allowed key, p, q)
        for k, d in enumerate(s.draws):
            assert d.colors is not None, s.id
            for c in d.colors:
                assert c[3] == 1.0 and min(c[:3]) >= 32 / 255, s.id
            xy = window_xyw(s, d)[:, :2]
            for j, (a, b) in enumerate(segments_of(d)):
                owner = (k, j) if d.mode == "lines" else (k, None)
                lines.append((owner, j, len(segments_of(d)), d.mode, xy[a], xy[b]))
        if len(lines) > 1 and any(l[0][1] is not None for l in lines):
            multi += 1
        if s.blend == "additive":  # counted, not told apart: two hits of every colour stay below 255
            assert all(2 * round(c * 255) <= 255 for d in s.draws for col in d.colors for c in col[:3]), s.id
            continue
        for i in range(len(lines)):
            for j in range(i + 1, len(lines)):
                o1, j1, n1, mode, p, q = lines[i]
                o2, j2, _, _, r, t = lines[j]
                if o1 == o2:  # same strip or loop: neighbours share a vertex
                    gap = abs(j1 - j2)
                    if gap == 1 or (mode == "line_loop" and gap == n1 - 1):
                        continue
                assert _segment_distance(p, q, r, t) >= 2.0, f"{s.id}: segments {i} and {j} are too close"
    assert multi >= 30  # the zero- and sub-pixel-length lines carry a companion


def test_rule4_strips_go_one_way_along_one_major_axis(by_id):
    strips = [s for i, s in by_id.items() if i.startswith("lines/strip/")]
    assert len(strips) >= 16
    for s in strips:
        xy = np.asarray(s.draws[0].positions)[:, :2]
        d = np.diff(xy, axis=0)
        axis = 0 if s.id.split("/")[2].startswith("x-") else 1
        assert (np.abs(d[:, axis]) > np.abs(d[:, 1 - axis])).all(), s.id
        signs = np.sign(d[:, axis])
        assert (signs == signs[0]).all(), s.id
        # counted: a fragment drawn by both segments at a joint must read as two hits, not saturate
        assert s.blend == "additive", s.id
        assert all(2 * max(c[:3]) * 255 <= 255 for c in s.draws[0].colors), s.id


def test_octant_lines_point_into_their_octant(by_id):
    for k in range(1, 9):
        group = [s for i, s in by_id.items() if i.startswith(f"lines/octant{k}/")]
        assert len(group) >= 12
        for s in group:
            (x0, y0, *_), (x1, y1, *_) = s.draws[0].positions
            angle = math.degrees(math.atan2(y1 - y0, x1 - x0)) % 360
            assert 45 * (k - 1) < angle < 45 * k, s.id  # strictly: slopes 0 and 1 have their own groups
    slopes = {dict(s.parameters)["slope"] for i, s in by_id.items() if i.startswith("lines/octant")}
    assert len(slopes) >= 6


# ------------------------------------------------------------------------------------ hand-checked named scenes


def test_named_line_coordinates(by_id):
    # octant 3, slope 0.37 of a 20-px major axis: minor = 7.4 -> 7.375 on the 1/16 grid; dx = -7.375, dy = +20.
    # Centred on 16: x0 = floor(16 + 3.6875) + 0.25 = 19.25, y0 = floor(16 - 10) + 0.5 = 6.5.
    s = by_id["lines/octant3/slope0.37/offset0.25-0.50"]
    assert s.draws[0].positions == ((19.25, 6.5, 0.0, 1.0), (11.875, 26.5, 0.0, 1.0))
    # diamond corners: (x + 1/2, y) is the bottom corner of pixel (x, y)'s diamond, |dx| + |dy| = 1/2 from its
    # centre (x + 1/2, y + 1/2). Direction (20, 7) from floor(16 - 10), floor(16 - 3.5) = (6, 12).
    s = by_id["lines/diamond-corner/bottom/octant1"]
    assert s.draws[0].positions == ((6.5, 12.0, 0.0, 1.0), (26.5, 19.0, 0.0, 1.0))
    s = by_id["lines/diamond-corner/left/up"]
    (x0, y0, *_), (x1, y1, *_) = s.draws[0].positions
    assert (x0 % 1, y0 % 1, x1 % 1, y1 % 1) == (0.0, 0.5, 0.0, 0.5) and x0 == x1 and y1 - y0 == 20
    # diamond edges: |fx - 1/2| + |fy - 1/2| = 1/2 exactly, and not a corner
    for i, s in by_id.items():
        if i.startswith("lines/diamond-edge/"):
            for x, y, *_ in s.draws[0].positions:
                fx, fy = Fraction(x) % 1, Fraction(y) % 1
                assert abs(fx - Fraction(1, 2)) + abs(fy - Fraction(1, 2)) == Fraction(1, 2), i
                assert fx not in (0, Fraction(1, 2)) and fy not in (0, Fraction(1, 2)), i
    # a horizontal line exactly on a pixel boundary: only the (eps, eps^2) perturbation decides its row
    s = by_id["lines/horizontal/y0.00/x0.00/right"]
    (x0, y0, *_), (x1, y1, *_) = s.draws[0].positions
    assert y0 == y1 == math.floor(y0) and x1 - x0 == 20
    s = by_id["lines/zero-length/centre"]
    assert s.draws[0].positions[0] == s.draws[0].positions[1] == (16.5, 20.5, 0.0, 1.0)
    s = by_id["lines/clip/depth-near"]
    assert s.draws[0].positions[1][2] == 3.0  # z_ndc = -3: the segment leaves the near plane at t = 1/3


def _on_segment(p, a, b) -> bool:
    p, a, b = ([Fraction(c) for c in v] for v in (p, a, b))
    cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    return cross == 0 and min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def test_named_triangle_cases(by_id):
    tri = [p[:2] for p in by_id["triangles/tiny/single-centre-on-edge"].draws[0].positions]
    assert _on_segment((16.5, 22.5), tri[0], tri[1])
    tri = [p[:2] for p in by_id["triangles/tiny/single-centre-on-vertex"].draws[0].positions]
    assert (16.5, 22.5) in tri
    # a centre-on-edge grid: every vertex is a pixel centre
    s = by_id["triangles/centre-on-edge/cell2x2/uniform"]
    xy = np.asarray(s.draws[0].positions)[:, :2]
    assert np.array_equal(xy % 1, np.full_like(xy, 0.5))
    # the degenerate cases have zero area, exactly
    for name in ("point", "repeated-vertex", "collinear", "collinear-through-centres", "collinear-diagonal-centres"):
        a, b, c = ([Fraction(v) for v in p[:2]] for p in by_id[f"triangles/degenerate/{name}"].draws[0].positions)
        assert (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) == 0, name
    # near-plane clipping: some vertices lie between the eye and the near plane (z_eye > -1), all in front of the eye
    for i, s in by_id.items():
        if i.startswith("triangles/clip-near/") and s.watertight:
            p = np.asarray(s.draws[0].positions)
            z_eye = p[:, 2] / p[:, 3]
            assert (z_eye > -1).any() and (z_eye < -1).any() and (z_eye < 0).all(), i
    w = np.asarray(by_id["triangles/clip-near/tilt-y/w-varying"].draws[0].positions)[:, 3]
    assert len(set(w)) > 1


def test_flat_scenes_give_the_provoking_vertex_its_own_colour(by_id):
    flat = [s for i, s in by_id.items() if i.startswith("triangles/flat/")]
    assert {i.split("/")[2] for i in by_id if i.startswith("triangles/flat/")} == {"triangles", "strip", "fan"}
    for s in flat:
        assert s.shade_model == "flat"
        for d in s.draws:
            for t in triangles_of(d):
                last = d.colors[t[2]]
                assert last != d.colors[t[0]] and last != d.colors[t[1]], s.id


def test_perspective_colour_quads_need_perspective_correction(by_id):
    group = [s for i, s in by_id.items() if i.startswith("triangles/perspective-colour/")]
    assert len(group) >= 4
    for s in group:
        d = s.draws[0]
        assert len(set(d.colors)) == len(d.colors), s.id
        w = window_xyw(s, d)[:, 2]
        assert (w > 0).all() and w.max() / w.min() > 1.2, s.id  # depths differ: affine would be visibly wrong


def test_lighting_scenes_are_tessellated_lit_surfaces(by_id):
    group = [s for s in by_id.values() if s.family == "lighting"]
    assert len(group) >= 150
    for s in group:
        assert s.lighting is not None, s.id
        assert all(d.normals is not None for d in s.draws), s.id
        triangles = sum(len(triangles_of(d)) for d in s.draws)
        assert triangles >= 128, s.id
    shininess = {dict(s.parameters)["shininess"] for i, s in by_id.items() if i.startswith("lighting/specular/")}
    assert shininess == {0, 1, 5, 10, 20, 50, 100, 128}
    shader = [s for s in group if scene_features(s) & {"fragment_lighting", "phong_specular"}]
    assert len(shader) >= 4
    for k in range(1, 8):
        assert f"lighting/defaults/light{k}" in by_id
    assert max(len(s.lighting.lights) for s in group) == 8


def test_world_and_camera_lights_differ_only_in_the_light_matrix(by_id):
    pairs = [(i, i[:-len("world")] + "camera") for i in by_id if i.startswith("lighting/frame/") and
             i.endswith("/world")]
    assert len(pairs) >= 4
    for world_id, camera_id in pairs:
        world, camera = by_id[world_id], by_id[camera_id]
        identity = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))
        assert world.modelview == camera.modelview != identity
        assert world.lighting.lights[0].modelview == world.modelview
        assert camera.lighting.lights[0].modelview == identity
        assert world.lighting.lights[0].position == camera.lighting.lights[0].position


def test_lighting_edge_cases_are_exact(by_id):
    # shininess 0 with n.h = 0 and n.VP > 0: VP = (0, 1, 0), h = (0, 1, 1)/sqrt 2, n = (0, 1, -1)
    s = by_id["lighting/edge/shininess0-nh0"]
    vp = np.asarray(s.lighting.lights[0].position[:3])
    h = vp + (0, 0, 1)
    h = h / np.linalg.norm(h)
    for d in s.draws:
        for n in d.normals:
            assert float(np.dot(n, h)) == 0.0 and float(np.dot(n, vp)) > 0
    assert s.lighting.front_material.shininess == 0.0
    # spot at cutoff 90: the plane's row y = 0 is exactly on the cone (V - P) . s = 0
    s = by_id["lighting/edge/spot-at-cutoff90/exponent0"]
    light = s.lighting.lights[0]
    on_cone = [p for d in s.draws for p in d.positions
               if sum(Fraction(v) * Fraction(c) for v, c in zip(np.subtract(p[:3], light.position[:3]),
                                                                 light.spot_direction)) == 0]
    assert len(on_cone) >= 16 and light.spot_cutoff == 90.0
    # spot at cutoff 45 from height 5/8: the vertices at horizontal distance 5/8 lie on the cone exactly
    s = by_id["lighting/edge/spot-at-cutoff45"]
    light = s.lighting.lights[0]
    h = Fraction(light.position[2])
    cone = {(p[0], p[1]) for d in s.draws for p in d.positions
            if Fraction(p[0]) ** 2 + Fraction(p[1]) ** 2 == h * h}
    assert len(cone) == 12 and light.spot_cutoff == 45.0 and light.spot_direction == (0.0, 0.0, -1.0)
    # normal perpendicular to the light
    s = by_id["lighting/edge/perpendicular-directional"]
    lp = s.lighting.lights[0].position
    assert all(float(np.dot(n, lp[:3])) == 0.0 for d in s.draws for n in d.normals)
