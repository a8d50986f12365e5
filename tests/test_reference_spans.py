"""Triangle coverage against an independent per-pixel evaluation in Python integers (GL 4.6 14.6.1): the
renderer's exact row spans (the fragment lists of triangles.py and the compiled kernel render() draws with) must
accept exactly the centres that the three edge functions and the tie rule accept, on coordinates chosen so that
centres fall exactly on edges and vertices."""

from __future__ import annotations

import numpy as np
import pytest

from glconform.reference import render
from glconform.reference.triangles import triangle_fragments
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho


def _brute_force(tri, bits, width, height, rule):
    s, h = 1 << bits, (1 << bits) // 2
    (ax, ay), (bx, by), (cx, cy) = (tuple(int(c) for c in p) for p in tri)
    area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
    if area == 0:
        return set()
    if area < 0:
        (bx, by), (cx, cy) = (cx, cy), (bx, by)
    edges = (((bx, by), (cx, cy)), ((cx, cy), (ax, ay)), ((ax, ay), (bx, by)))
    out = set()
    for py in range(height):
        for px in range(width):
            X, Y = px * s + h, py * s + h
            ok = True
            for (x0, y0), (x1, y1) in edges:
                dx, dy = x1 - x0, y1 - y0
                f = dx * (Y - y0) - dy * (X - x0)
                owned = dy < 0 or (dy == 0 and (dx < 0 if rule == "top-left" else dx > 0))
                ok &= f > 0 or (f == 0 and owned)
            if ok:
                out.add((px, py))
    return out


def _fragment_list(tri, bits, size, rule):
    _, xy, _ = triangle_fragments(tri[None], bits, size, size, rule)
    assert len(xy) == len(set(map(tuple, xy.tolist())))  # no pixel twice
    return set(map(tuple, xy.tolist()))


def _rendered(tri, bits, size, rule):
    """The pixels render() draws (its compiled kernel) for the triangle, white on black."""
    s = 1 << bits
    scene = Scene(id="t/span", width=size, height=size, projection=pixel_ortho(size, size),
                  draws=(Draw(mode="triangles", positions=tuple((x / s, y / s, 0.0, 1.0) for x, y in tri.tolist())),))
    ys, xs = np.nonzero(render(scene, bits, rule)[:, :, 0])
    return set(zip(xs.tolist(), ys.tolist()))


@pytest.mark.parametrize("covered", [_fragment_list, _rendered])
@pytest.mark.parametrize("rule", ["top-left", "bottom-left"])
def test_spans_match_a_per_pixel_evaluation(rule, covered):
    rng = np.random.default_rng(7)
    bits, size = 4, 12
    s = 1 << bits
    for k in range(60):
        # vertices on half-pixel multiples (and off the viewport), so many centres lie exactly on an edge; every
        # other triangle has a horizontal edge (where the two tie rules differ) through a row of centres
        tri = rng.integers(-4, 2 * size + 4, (3, 2)) * (s // 2)
        if k % 2:
            tri[1, 1] = tri[0, 1] = (2 * int(rng.integers(0, size)) + 1) * (s // 2)
        assert covered(tri, bits, size, rule) == _brute_force(tri, bits, size, size, rule), tri
