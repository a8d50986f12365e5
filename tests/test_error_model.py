"""The error model's bounds on hand-computed cases (GL 2.1 section 2.14.1 evaluated with the model's documented
per-operation errors: DELTA = 2^-20, a dot product of unit vectors +- 8 DELTA, pow() relative (1 + s) DELTA).

Every case: one vertex at the eye-space point (0, 0, -5), normal (0, 0, 1), an infinite viewer V = (0, 0, 1), light 0
directional, model ambient and material ambient 0 unless said, so the lit colour is one term we can write down.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from glconform.compare.error_model import DELTA, DOT_ERROR, pixel_bounds, position_uncertainty, vertex_bounds
from glconform.reference import render
from glconform.reference.geometry import window_primitives
from glconform.reference.lighting import shade
from glconform.scene import Draw, Light, Lighting, Material, Scene
from glconform.scene.families import scenes_for
from glconform.scene.matrices import pixel_ortho

EYE = np.array([[0.0, 0.0, -5.0, 1.0]])
N = np.array([[0.0, 0.0, 1.0]])
WHITE = np.array([[1.0, 1.0, 1.0, 1.0]])
DARK = Material(ambient=(0.0, 0.0, 0.0, 1.0), diffuse=(0.0, 0.0, 0.0, 1.0))


def bounds(lighting: Lighting, normal=N, eye=EYE):
    b = vertex_bounds(lighting, eye, normal, WHITE, back=False)
    nominal = sum(shade(lighting, eye, normal, WHITE, back=False))
    assert np.all(b.lo <= nominal + 1e-15) and np.all(nominal <= b.hi + 1e-15)
    return float(b.lo[0, 0]), float(b.hi[0, 0]), float(nominal[0, 0])


def test_diffuse_half_lit():
    # n . VP = 1/2 (light 60 degrees off the normal), diffuse 0.8: c = 0.4 +- 0.8 x 8 DELTA, then the sum's rounding
    # DELTA x |0.8 (1/2 + 8 DELTA)|
    light = Light(index=0, position=(0.0, math.sqrt(3) / 2, 0.5, 0.0), specular=(0.0, 0.0, 0.0, 1.0))
    lo, hi, c = bounds(Lighting(lights=(light,), model_ambient=(0, 0, 0, 1),
                                front_material=Material(ambient=(0, 0, 0, 1), diffuse=(0.8, 0.8, 0.8, 1.0))))
    assert c == pytest.approx(0.4)
    top = 0.8 * (0.5 + DOT_ERROR)
    assert lo == pytest.approx(0.8 * (0.5 - DOT_ERROR) - DELTA * top, abs=1e-14)
    assert hi == pytest.approx(top + DELTA * top, abs=1e-14)
    assert (hi - lo) * 255 < 0.01  # well-conditioned: a hundredth of an LSB


def specular(shininess: float, angle: float) -> tuple[float, float, float]:
    """Specular only (0.5 white), the light `angle` degrees off the view axis about y."""
    a = math.radians(angle)
    position = (1.0, 0.0, 0.0, 0.0) if angle == 90 else (math.sin(a), 0.0, math.cos(a), 0.0)
    light = Light(index=0, position=position)
    mat = Material(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1), specular=(0.5, 0.5, 0.5, 1.0), shininess=shininess)
    return bounds(Lighting(lights=(light,), model_ambient=(0, 0, 0, 1), front_material=mat))


def test_shininess_128_at_n_dot_h_1_is_ill_conditioned():
    # light along the view axis: h = normalize((0,0,2)) = n, n . h = 1; |VP + V| = 2, so n . h carries
    # 4 DELTA + 16 DELTA / 2 = 12 DELTA; (1 - 12 DELTA)^128 x (1 - 129 DELTA) <= h^128 <= 1 + 129 DELTA, and the
    # sum's rounding DELTA x its largest term 0.5 (1 + 129 DELTA)
    lo, hi, c = specular(128.0, 0.0)
    assert c == 0.5
    top = 0.5 * (1 + 129 * DELTA)
    assert lo == pytest.approx(0.5 * (1 - 12 * DELTA) ** 128 * (1 - 129 * DELTA) - DELTA * top, rel=1e-12)
    assert hi == pytest.approx(top * (1 + DELTA), rel=1e-12)
    lo1, hi1, _ = specular(1.0, 0.0)
    # shininess multiplies the error of n . h: about 128 x wider than with shininess 1
    assert (hi - lo) / (hi1 - lo1) > 50
    assert (hi - lo) * 255 > 0.2  # a visible fraction of an LSB


def test_spot_cone_vertex_may_be_lit_or_not():
    # a spot light 1 above the vertex aiming at (1, 0, -1): the vertex is exactly 45 degrees off the axis, on a
    # 45 degree cone; float32 may put it either side, so the colour is anything from unlit (0) to lit:
    # diffuse 1 x n . VP (= 1, the light straight above) x spot 1 (exponent 0)
    light = Light(index=0, position=(0.0, 0.0, -4.0, 1.0), spot_direction=(1.0, 0.0, -1.0), spot_cutoff=45.0,
                  specular=(0, 0, 0, 1))
    lit = Lighting(lights=(light,), model_ambient=(0, 0, 0, 1),
                   front_material=Material(ambient=(0, 0, 0, 1), diffuse=(1, 1, 1, 1)))
    lo, hi, _ = bounds(lit)
    assert lo == 0.0 and hi == pytest.approx(1.0, abs=1e-4)
    # 10 degrees inside the cone: a sharp interval again
    off = math.radians(35)
    inside = Light(index=0, position=(0.0, 0.0, -4.0, 1.0), spot_direction=(math.sin(off), 0.0, -math.cos(off)),
                   spot_cutoff=45.0, specular=(0, 0, 0, 1))
    lo, hi, c = bounds(Lighting(lights=(inside,), model_ambient=(0, 0, 0, 1),
                                front_material=Material(ambient=(0, 0, 0, 1), diffuse=(1, 1, 1, 1))))
    assert c == pytest.approx(1.0) and hi - lo < 1e-4


def test_grazing_light_highlight_may_appear_or_not():
    # light perpendicular to n: n . VP = 0, so f_i (2.14.1) may be 0 or 1 in float32: the highlight is in
    # [0, (n . h)^s] with h = normalize((1,0,1)), n . h = 1/sqrt 2; shininess 1, specular 0.5
    lo, hi, c = specular(1.0, 90.0)
    assert c == 0.0 and lo == 0.0
    assert hi == pytest.approx(0.5 / math.sqrt(2), rel=1e-4)
    # 30 degrees off the normal: f_i is certain, the interval is sharp
    lo, hi, c = specular(1.0, 30.0)
    assert lo > 0 and (hi - lo) * 255 < 0.05


def test_reference_lies_inside_its_bound_on_lighting_scenes():
    # every edge case and every fifth of the others (all of them: a few seconds more)
    scenes = scenes_for("lighting")
    for scene in [s for i, s in enumerate(scenes) if "/edge/" in s.id or i % 5 == 0]:
        image = render(scene, 8).reshape(-1, 4).astype(int)
        b = pixel_bounds(scene, 8, 8)
        inside = (image >= b.lo) & (image <= b.hi)
        assert inside.all(), scene.id


def test_interpolation_term_is_gradient_times_position_uncertainty():
    # a 64-px-wide ramp from red 0 to 1 in x: gradient 1/64 per px; 4 backend bits and the reference at 8: vertices
    # up to 1/16 + 1/512 px apart per axis, so the colour may move by (1/16 + 1/512) / 64, width twice that
    size = 64
    quad = ((0, 0), (size, 0), (size, size), (0, 0), (size, size), (0, size))
    colours = tuple((x / size, 0.0, 0.0, 1.0) for x, _ in quad)
    scene = Scene(id="triangles/ramp", width=size, height=size, projection=pixel_ortho(size, size),
                  draws=(Draw(mode="triangles", positions=tuple((float(x), float(y), 0.0, 1.0) for x, y in quad),
                              colors=colours),))
    assert position_uncertainty(4, 8) == 1 / 16 + 1 / 512
    b = pixel_bounds(scene, 8, 4)
    terms = b.terms_at(20 * size + 40, 0)
    assert terms["interpolation"] == pytest.approx(2 * (1 / 16 + 1 / 512) / 64 * 255, abs=1e-3)
    assert terms["lighting"] == 0 and terms["vertex fixed point"] == 1 and terms["unorm"] == 1
    # "float" (no snapping): only the reference's half step remains
    assert pixel_bounds(scene, 8, None).terms_at(20 * size + 40, 0)["interpolation"] == \
        pytest.approx(2 * (1 / 512) / 64 * 255, abs=1e-3)
    assert window_primitives(scene, 8)[1].vertices.shape == (2, 3, 2)


def _red_blue(edge_x: float, size: int = 16) -> Scene:
    """Two flat quads meeting at the vertical edge x = edge_x: red on the left, blue on the right."""
    def quad(x0, x1, colour):
        pts = ((x0, 0), (x1, 0), (x1, size), (x0, 0), (x1, size), (x0, size))
        return Draw(mode="triangles", positions=tuple((float(x), float(y), 0.0, 1.0) for x, y in pts),
                    colors=(colour,) * 6)
    return Scene(id="triangles/red-blue", width=size, height=size, projection=pixel_ortho(size, size),
                 shade_model="flat", draws=(quad(0, edge_x, (1.0, 0.0, 0.0, 1.0)),
                                            quad(edge_x, size, (0.0, 0.0, 1.0, 1.0))))


@pytest.mark.parametrize("backend_bits, edge_x, takes_both", [
    (8, 8.5, True),     # the centre (8.5, y + 1/2) on the shared edge: GL's tie rule is the implementation's
    (4, 8.55, True),    # 0.05 px off: a 4-bit grid (up to 1/16 px per axis) may put the edge on either side
    (8, 8.55, False),   # 0.05 px off: farther than an 8-bit grid moves it (1/256 + 1/512 px per axis)
])
def test_a_centre_within_the_position_uncertainty_of_an_edge_may_take_the_colour_across(backend_bits, edge_x,
                                                                                      takes_both):
    # 14.6.1: which triangle produces a centre on (or, after snapping, near) an edge is the implementation's; the
    # bound of pixel (8, 5) holds both colours exactly when its centre is within position_uncertainty * sqrt(2)
    scene = _red_blue(edge_x)
    assert (abs(8.5 - edge_x) <= position_uncertainty(backend_bits, 8) * math.sqrt(2)) == takes_both
    near, far = 5 * 16 + 8, 5 * 16 + 3  # pixel (3, 5): 5 px inside the red quad
    b = pixel_bounds(scene, 8, backend_bits, ids=np.array([far, near]))
    red, blue = np.array([255, 0, 0, 255]), np.array([0, 0, 255, 255])
    assert np.all(b.lo[0] <= red) and np.all(red <= b.hi[0]) and b.hi[0, 2] <= 2  # far: red only
    holds = [bool(np.all(b.lo[1] <= c) and np.all(c <= b.hi[1])) for c in (red, blue)]
    assert (holds == [True, True]) if takes_both else (sum(holds) == 1)
