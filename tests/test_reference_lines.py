"""The reference's diamond-exit rule (GL 4.6 section 14.5.1) against hand-worked cases and an independent oracle.

The oracle intersects the segment with each candidate open diamond directly (four strict half-planes, exact rational
arithmetic) with the perturbation -(eps, eps^2) taken as a concrete eps far below the 1/256 grid: a different method
from the reference's per-column evaluation.
"""

import math
from fractions import Fraction

import numpy as np
import pytest

from glconform.reference import render
from glconform.reference.lines import diamond_exit_fragments
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho

BITS = 8
S = 1 << BITS


def fragments(ax, ay, bx, by, bits=BITS):
    s = 1 << bits
    a = np.array([[round(ax * s), round(ay * s)]])
    b = np.array([[round(bx * s), round(by * s)]])
    _, frags = diamond_exit_fragments(a, b, bits)
    return [tuple(int(v) for v in f) for f in frags]


def oracle(ax, ay, bx, by, xs=None, ys=None):
    eps = Fraction(1, 1 << 40)
    a = (Fraction(ax) - eps, Fraction(ay) - eps * eps)
    b = (Fraction(bx) - eps, Fraction(by) - eps * eps)
    d = (b[0] - a[0], b[1] - a[1])

    def meets(cx, cy, p_lo=Fraction(0), p_hi=Fraction(1)):
        # feasible t in [0, 1] with s1*(x - cx) + s2*(y - cy) < 1/2 for all four sign pairs (strict)
        lo, hi, lo_open, hi_open = p_lo, p_hi, False, False
        for s1 in (1, -1):
            for s2 in (1, -1):
                alpha = s1 * (a[0] - cx) + s2 * (a[1] - cy)
                beta = s1 * d[0] + s2 * d[1]
                limit = Fraction(1, 2) - alpha  # need beta * t < limit
                if beta == 0:
                    if limit <= 0:
                        return False
                elif beta > 0:
                    t = limit / beta
                    if t < hi or (t == hi):
                        hi, hi_open = t, True
                else:
                    t = limit / beta
                    if t > lo or (t == lo):
                        lo, lo_open = t, True
        return lo < hi or (lo == hi and not lo_open and not hi_open)

    def contains(p, cx, cy):
        return abs(p[0] - cx) + abs(p[1] - cy) < Fraction(1, 2)

    def far(cx, cy):
        # a diamond lies inside the disc of radius 1/2 about its centre: a segment farther than that (with a margin
        # far above float rounding and the 2^-40 perturbation) cannot meet it, and the exact test is not needed;
        # only for short segments, whose float arithmetic is far from overflow
        if max(abs(ax), abs(ay), abs(bx), abs(by)) > 1e6:
            return False
        dx, dy = bx - ax, by - ay
        t = min(1.0, max(0.0, ((cx - ax) * dx + (cy - ay) * dy) / (dx * dx + dy * dy))) if dx or dy else 0.0
        return math.hypot(ax + t * dx - cx, ay + t * dy - cy) > 0.5 + 1e-6

    xs = xs if xs is not None else range(int(min(ax, bx)) - 2, int(max(ax, bx)) + 3)
    ys = ys if ys is not None else range(int(min(ay, by)) - 2, int(max(ay, by)) + 3)
    out = set()
    for x in xs:
        for y in ys:
            if far(x + 0.5, y + 0.5):
                continue
            c = (Fraction(2 * x + 1, 2), Fraction(2 * y + 1, 2))
            if meets(*c) and not contains(b, *c):
                out.add((x, y))
    return out


def test_spec_example_40_fragments():
    # (0.5, 0.5) -> (40.5, 20.5): x-major, one fragment per column centre 0.5 .. 39.5; the end (40.5, 20.5) is the
    # centre of pixel (40, 20), whose diamond contains p_b, so it is not drawn.
    f = fragments(0.5, 0.5, 40.5, 20.5)
    assert len(f) == 40
    assert [x for x, _ in f] == list(range(40))


# Hand-worked: start (8.0, 8.5) is the shared corner of the diamonds of pixels (7, 8) and (8, 8); perturbed by
# -(eps, eps^2) it lies inside the diamond of (7, 8), so (7, 8) is always produced. Ends lie on corners likewise.
# Column centres in [min x, max x); y at each centre gives the row (y values at quarter pixels: no ties).
OCTANTS = [
    # x-major: y(Cx) = 8.5 +- 0.5 (Cx - 8) at Cx = 8.5..11.5 or 4.5..7.5
    ((8.0, 8.5, 12.0, 10.5), [(7, 8), (8, 8), (9, 9), (10, 9)]),   # end (12, 10.5): diamond (11, 10) dropped
    ((8.0, 8.5, 4.0, 10.5), [(7, 8), (6, 9), (5, 9), (4, 10)]),    # end diamond (3, 10) is not in the set
    ((8.0, 8.5, 12.0, 6.5), [(7, 8), (8, 8), (9, 7), (10, 7)]),
    ((8.0, 8.5, 4.0, 6.5), [(7, 8), (6, 7), (5, 7), (4, 6)]),
    # y-major from (8.5, 8.0): the bottom corner of (8, 8); perturbed it is at the top corner of (8, 7), not inside
    # (u = 0), so no start diamond; x(Cy) = 8.5 +- 0.5 (Cy - 8)
    ((8.5, 8.0, 10.5, 12.0), [(8, 8), (9, 9), (9, 10), (10, 11)]),
    ((8.5, 8.0, 6.5, 12.0), [(8, 8), (7, 9), (7, 10), (6, 11)]),
    ((8.5, 8.0, 10.5, 4.0), [(8, 7), (9, 6), (9, 5), (10, 4)]),
    ((8.5, 8.0, 6.5, 4.0), [(8, 7), (7, 6), (7, 5), (6, 4)]),
]


@pytest.mark.parametrize("segment,expected", OCTANTS, ids=[f"octant{i + 1}" for i in range(8)])
def test_octants_from_diamond_corners(segment, expected):
    assert fragments(*segment) == expected


# Ties at column centres, settled by the perturbation: an x-major line moves by slope*eps - eps^2 (up for a
# positive slope, down otherwise); a y-major line by -eps (left).
TIES = [
    ((2.5, 8.0, 6.5, 8.0), [(2, 7), (3, 7), (4, 7), (5, 7)]),  # horizontal on a row boundary: goes down
    ((6.5, 8.0, 2.5, 8.0), [(5, 7), (4, 7), (3, 7), (2, 7)]),  # same set in reverse order (range is [2.5, 6.5))
    ((8.0, 2.5, 8.0, 6.5), [(7, 2), (7, 3), (7, 4), (7, 5)]),  # vertical on a column boundary: goes left
    ((2.5, 2.0, 6.5, 6.0), [(2, 2), (3, 3), (4, 4), (5, 5)]),  # 45 degrees through bottom corners: slope 1 up
    ((2.5, 6.0, 6.5, 2.0), [(2, 5), (3, 4), (4, 3), (5, 2)]),  # slope -1: down
    ((1.0, 0.5, 4.0, 0.5), [(0, 0), (1, 0), (2, 0)]),          # starts on a left corner: pixel 0 is entered
    ((0.5, 0.5, 0.5, 0.5), []),                                 # zero length: its only diamond holds p_b
]


@pytest.mark.parametrize("segment,expected", TIES)
def test_ties_follow_the_perturbation(segment, expected):
    assert fragments(*segment) == expected


def _special_points():
    # diamond corners, diamond edge midpoints, pixel centres and pixel corners around (3, 3)
    pts = []
    for ox, oy in ((0.5, 0.0), (0.0, 0.5), (1.0, 0.5), (0.5, 1.0), (0.25, 0.25), (0.75, 0.25), (0.5, 0.5),
                   (0.0, 0.0), (0.25, 0.75)):
        pts.append((3 + ox, 3 + oy))
    return pts


def test_against_oracle_on_special_endpoints_all_directions():
    ends = [(3 + dx, 3 + dy) for dx, dy in ((4, 1), (1, 4), (-4, 1), (-1, 4), (4, -1), (1, -4), (-4, -1), (-1, -4),
                                            (4, 0), (0, 4), (-4, 0), (0, -4), (3, 3), (-3, 3), (3, -3), (-3, -3))]
    checked = 0
    for a in _special_points():
        for e in ends:
            for b_off in _special_points():
                b = (e[0] + b_off[0] - 3, e[1] + b_off[1] - 3)
                assert set(fragments(*a, *b)) == oracle(*a, *b), (a, b)
                checked += 1
    assert checked == 9 * 16 * 9


def test_against_oracle_random_grid_segments():
    rng = np.random.default_rng(7)
    for _ in range(150):
        ax, ay, bx, by = (rng.integers(0, 16 * 12, 4) / 16).tolist()
        assert set(fragments(ax, ay, bx, by)) == oracle(ax, ay, bx, by), (ax, ay, bx, by)


def test_x_major_lines_have_one_fragment_per_column():
    rng = np.random.default_rng(3)
    a = rng.integers(0, 64 * S, (200, 2))
    b = rng.integers(0, 64 * S, (200, 2))
    seg, frags = diamond_exit_fragments(a, b, BITS)
    d = np.abs(b - a)
    for i in np.flatnonzero(d[:, 0] >= d[:, 1]):
        cols = frags[seg == i][:, 0]
        assert len(cols) == len(set(cols.tolist()))


def _strip_scene(points, width=40, height=40):
    n = len(points)
    unit = 16 / 255
    return Scene(id="t/strip", width=width, height=height, projection=pixel_ortho(width, height),
                 clear_color=(0, 0, 0, 0), blend="additive",
                 draws=(Draw(mode="line_strip", positions=tuple((x, y, 0, 1) for x, y in points),
                             colors=((unit, unit, unit, unit),) * n),))


@pytest.mark.parametrize("points", [
    [(1.5, 2.25), (11.0, 6.5), (23.25, 9.0), (37.5, 12.75)],      # x-major, left to right
    [(37.5, 30.0), (25.25, 27.5), (14.0, 26.0), (2.5, 20.5)],     # x-major, right to left
    [(4.5, 1.5), (7.25, 13.0), (9.0, 25.5), (12.5, 38.25)],       # y-major, bottom to top
    [(30.5, 38.5), (28.0, 26.0), (27.25, 13.5), (24.5, 2.0)],     # y-major, top to bottom
])
def test_strip_in_one_direction_has_no_duplicate_and_no_gap(points):
    # additive blending with 16 per hit: a duplicate fragment at a joint would read 32
    img = render(_strip_scene(points))
    counts = img[:, :, 0] // 16
    assert counts.max() == 1
    # continuity: along the major axis every column (row) between the first and last is hit exactly once
    ys, xs = np.nonzero(counts)
    x_major = abs(points[-1][0] - points[0][0]) >= abs(points[-1][1] - points[0][1])
    major = xs if x_major else ys
    assert sorted(major.tolist()) == list(range(major.min(), major.max() + 1))
    # the segments as one: equals the union of each segment's diamond-exit fragments (no joint lost or added)
    union = []
    for p, q in zip(points, points[1:]):
        union += fragments(*p, *q)
    assert len(union) == len(set(union)) == int(counts.sum())


def test_wide_line_is_a_column_of_w_fragments():
    # width 3, x-major horizontal through centres at y = 10.5: offset by (w-1)/2 = 1 -> base row 9, rows 9, 10, 11
    scene = Scene(id="t/wide", width=20, height=20, projection=pixel_ortho(20, 20), line_width=3,
                  draws=(Draw(mode="lines", positions=((2.5, 10.5, 0, 1), (12.5, 10.5, 0, 1))),))
    ys, xs = np.nonzero(render(scene)[:, :, 0])
    assert sorted(set(ys.tolist())) == [9, 10, 11]
    assert sorted(set(xs.tolist())) == list(range(2, 12))
    assert len(xs) == 30


def test_subpixel_bits_change_snapping():
    # 0.53 snaps to 136/256 = 0.53125 at 8 bits but to 8/16 = 0.5 at 4 bits: with 4 bits the start is the pixel
    # centre (0.5, 0.5) exactly, with 8 bits just right of it; both produce pixel 0 first.
    assert fragments(0.53, 0.5, 5.5, 0.5, bits=8)[0] == (0, 0)
    assert fragments(0.53, 0.5, 5.5, 0.5, bits=4)[0] == (0, 0)
    # (1.03, 0.5): 8 bits keeps it right of the corner (1.03125 -> not in pixel 0's diamond, in pixel 1's);
    # 4 bits snaps it to 1.0, exactly the corner, which the perturbation puts into pixel 0's diamond.
    assert fragments(1.03, 0.5, 5.5, 0.5, bits=8)[0] == (1, 0)
    assert fragments(1.03, 0.5, 5.5, 0.5, bits=4)[0] == (0, 0)


def test_line_colour_is_perspective_correct():
    # frustum(-1, 1, -1, 1, 1, 10) on a 64x64 viewport: x_ndc = x / -z. Endpoints a = (-0.5, y_a, -1) and
    # b = (1.5, y_b, -3) land at window x 16 and 48 (w_a = 1, w_b = 3), on the row of centres y = 32.5.
    # 14.5.1: t = projection of the fragment centre, then c = ((1-t) c_a / w_a + t c_b / w_b) / ((1-t)/w_a + t/w_b)
    from glconform.scene.matrices import frustum
    ya, yb = 1 / 64 * 1, 1 / 64 * 3
    ca, cb = 0.2, 1.0
    scene = Scene(id="t/persp", width=64, height=64, projection=frustum(-1, 1, -1, 1, 1, 10),
                  draws=(Draw("lines", ((-0.5, ya, -1.0, 1.0), (1.5, yb, -3.0, 1.0)),
                              ((ca, 0.0, 0.0, 1.0), (cb, 0.0, 0.0, 1.0))),))
    row = render(scene)[32, :, 0]
    # both ends lie on diamond corners, (16, 32.5) and (48, 32.5): perturbed, they fall into the diamonds of
    # pixels 15 and 47, so 15 is the first fragment and 47 is not drawn (half-open)
    drawn = np.flatnonzero(row)
    assert drawn.min() == 15 and drawn.max() == 46 and len(drawn) == 32
    for x in (15, 16, 24, 31, 40, 46):
        t = min(max((x + 0.5 - 16) / 32, 0.0), 1.0)
        c = ((1 - t) * ca + t * cb / 3) / ((1 - t) + t / 3)
        assert row[x] == int(c * 255 + 0.5), (x, row[x], c * 255)
    # t = 0.484375 at x = 31: c = 0.391, where a ramp linear in the window would give 0.588
    assert row[31] == 100


# --- lines reaching far beyond the viewport: clipped exactly (GL 4.6 section 13.7) --------------------------------

VIEW = 32


def _long_line_pixels(a, b, width=1.0):
    scene = Scene(id="t/long", width=VIEW, height=VIEW, projection=pixel_ortho(VIEW, VIEW), line_width=width,
                  draws=(Draw(mode="lines", positions=(a + (0.0, 1.0), b + (0.0, 1.0)),
                              colors=((1.0, 1.0, 1.0, 1.0),) * 2),))
    image = render(scene, BITS)
    ys, xs = np.nonzero(image[:, :, 0])
    return set(zip(xs.tolist(), ys.tolist()))


def _snapped(v):
    # the grid point of a window coordinate, exactly (pixel_ortho: window = object coordinates), round half even
    return Fraction(round(Fraction(v) * S), S)


LONG_LINES = [
    ((-1000.3, 5.1), (1000.7, 20.37)),               # both ends 30 viewports out, x-major
    ((-3999.5, -1990.0), (4000.5, 2010.0)),          # slope 1/2 through diamond corners (x = 0.5 + 2k, y integer)
    ((12.25, -5000.0), (15.75, 5000.0)),             # y-major, both ends far above and below
    ((-7000.0, -6990.5), (7000.0, 7009.5)),          # slope 1 through diamond corners
    ((3.2, 4.1), (9000.0, 9000.3)),                  # one end inside the viewport
    ((-123456.78, 17.125), (98765.43, 9.875)),       # ends beyond the guard band by thousands of viewports
    # near diamond corners inside the viewport: float clipping at the band moved these one row (found by search)
    ((-4672.3359375, -1517.71875), (3225.25, 1040.4609375)),
    ((-2119.1875, 423.15625), (2275.41015625, -433.671875)),
    ((-2771.45703125, -256.6171875), (2476.08203125, 272.48046875)),
    ((-1e308, 4.3), (1e308, 20.1)),                  # 1e308: overflows float window coordinates
    ((3.2, 4.1), (1e308, 1e308)),
]


@pytest.mark.parametrize("a, b", LONG_LINES)
def test_long_lines_match_the_exact_diamond_exit_of_the_whole_segment(a, b):
    # the oracle rasterizes the whole segment between the snapped ends (rational arithmetic) over the viewport
    want = oracle(*(_snapped(v) for v in a + b), xs=range(VIEW), ys=range(VIEW))
    assert want  # every case crosses the viewport
    assert _long_line_pixels(a, b) == want


def test_1e308_line_by_hand():
    # from (-1e308, 4.3) to (1e308, 20.1) the line is at y = 12.2 across the viewport (slope ~1e-308): every
    # column's diamond centred at row 12 (|12.2 - 12.5| < 1/2)
    assert _long_line_pixels((-1e308, 4.3), (1e308, 20.1)) == {(x, 12) for x in range(VIEW)}


def test_a_line_far_outside_the_viewport_draws_nothing():
    assert _long_line_pixels((-1e308, 40.0), (1e308, 40.0)) == set()
    assert _long_line_pixels((-1e6, -1e6 + 100.0), (-1e6 + 10.0, 1e6)) == set()


def test_a_long_wide_line_is_the_columns_of_the_exact_line():
    # width 3: the segment moved by -1 px along y, each fragment a column of 3 (14.5.2.1)
    a, b = (-1000.3, 5.1), (1000.7, 20.37)
    thin = oracle(*(_snapped(v) for v in (a[0], a[1] - 1, b[0], b[1] - 1)), xs=range(VIEW), ys=range(-2, VIEW))
    want = {(x, y + k) for x, y in thin for k in range(3) if 0 <= y + k < VIEW}
    assert _long_line_pixels(a, b, width=3.0) == want
