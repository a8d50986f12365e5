"""The textbook edge walker (classic.algorithms.edge_walk_triangles) against a hand-worked triangle and against a
plain scanline loop written here, one triangle and one float32 addition at a time, as the seed slides walk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glconform.classic.algorithms import edge_walk_triangles


def _scanline_loop(v, width: int, height: int) -> list[tuple[int, int]]:
    """One triangle (device coordinates), the slides' loop: edges x += 1/m in single precision per scanline."""
    (xa, ya), (xb, yb), (xc, yc) = sorted((tuple(map(float, p)) for p in v), key=lambda p: p[1])
    if yc == ya:
        return []
    y0, ymid, y1 = (math.floor(y + 0.5) for y in (ya, yb, yc))
    with np.errstate(all="ignore"):
        slopes = {"ac": np.float32((xc - xa) / (yc - ya)),
                  "ab": np.float32((xb - xa) / (yb - ya)) if yb != ya else np.float32(0),
                  "bc": np.float32((xc - xb) / (yc - yb)) if yc != yb else np.float32(0)}
    x = {}
    fragments = []
    for row in range(max(y0, 0), min(y1, height - 1) + 1):
        edge = "ab" if row < ymid else "bc"
        for e, (sx, sy) in (("ac", (xa, ya)), (edge, (xa, ya) if edge == "ab" else (xb, yb))):
            with np.errstate(all="ignore"):
                x[e] = (np.float32(sx + (row - sy) * float(slopes[e])) if e not in x
                        else np.float32(x[e] + slopes[e]))
        lo, hi = sorted((float(x["ac"]), float(x[edge])))
        if math.isnan(lo) or math.isnan(hi):
            lo = hi = math.nan
        lo, hi = min(max(lo, -1.0), width), min(max(hi, -1.0), width)
        if math.isnan(lo):
            continue  # a NaN edge (0 * inf) spans nothing the scissor keeps
        left, right = max(math.floor(lo + 0.5), 0), min(math.floor(hi + 0.5), width - 1)
        fragments += [(px, row) for px in range(left, right + 1)]
    return fragments


def test_hand_worked_right_triangle():
    # (0,0), (4,0), (0,4): the long edge a-c is x = 0, the upper short edge b-c walks 4, 3, 2, 1, 0 (slope -1)
    index, xy = edge_walk_triangles(np.array([[[0, 0], [4, 0], [0, 4]]], float), 8, 8)
    want = [(x, y) for y in range(5) for x in range(0, 5 - y)]
    assert [tuple(p) for p in xy] == want and len(want) == 15
    assert np.all(index == 0)


def test_spans_are_scissored_to_the_viewport():
    index, xy = edge_walk_triangles(np.array([[[-3, -2], [9, 1], [2, 7]]], float), 4, 4)
    assert len(xy) and xy.min() >= 0 and xy[:, 0].max() <= 3 and xy[:, 1].max() <= 3


@pytest.mark.parametrize("kind", ["uniform", "half-pixel", "flat-bottom", "sliver", "huge"])
def test_many_triangles_at_once_walk_as_one_at_a_time(kind):
    rng = np.random.default_rng(["uniform", "half-pixel", "flat-bottom", "sliver", "huge"].index(kind))
    for _ in range(40):
        n = int(rng.integers(1, 12))
        v = rng.uniform(-6, 38, (n, 3, 2))
        if kind == "half-pixel":
            v = np.round(v * 2) / 2
        elif kind == "flat-bottom":
            v[:, 1, 1] = v[:, 0, 1]
        elif kind == "sliver":
            v[:, :, 1] = v[:, :1, 1] + rng.uniform(0, 1e-6, (n, 3))
        elif kind == "huge":
            v = rng.uniform(-1e6, 1e6, (n, 3, 2))
        index, xy = edge_walk_triangles(v, 32, 32)
        want = [(i, p) for i, t in enumerate(v) for p in _scanline_loop(t, 32, 32)]
        assert list(zip(index.tolist(), map(tuple, xy.tolist()))) == want
