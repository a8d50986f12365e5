"""The comparator's shading gates, statistics and worst pixel, and the per-family default tolerances.

The lit surface: a 16x16 viewport filled by a quad (two triangles) facing the viewer, normal (0,0,1), the default
material (ambient 0.2, diffuse 0.8, no specular) and light 0 directional from (0, sqrt(3)/2, 1/2): n . VP = 1/2.
GL 2.1 section 2.14.1: c = a_cm * a_cs + (n . VP) d_cm d_cl = 0.2 * 0.2 + 0.5 * 0.8 = 0.44 -> round(0.44 * 255) = 112
in R, G, B; alpha = the diffuse alpha, 1 -> 255. Without the model ambient term it is 0.4 -> 102.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from glconform.compare import Tolerance, compare, default_tolerance, tolerance_family
from glconform.compare.shading import flip_available
from glconform.compare.verdict import FAIL, PASS
from glconform.reference import render
from glconform.scene import Draw, Light, Lighting, Material, Scene
from glconform.scene.matrices import ortho, pixel_ortho, translate


def p(x, y):
    return (float(x), float(y), 0.0, 1.0)


QUAD = (p(0, 0), p(16, 0), p(16, 16), p(0, 0), p(16, 16), p(0, 16))
LIGHT = Light(index=0, position=(0.0, math.sqrt(3) / 2, 0.5, 0.0))


def lit(lighting: Lighting, size=16, positions=QUAD, normals=None) -> Scene:
    return Scene(id="lighting/test", width=size, height=size, projection=pixel_ortho(size, size),
                 draws=(Draw(mode="triangles", positions=positions,
                             normals=normals or ((0.0, 0.0, 1.0),) * len(positions)),),
                 lighting=lighting)


FLAT_LIT = lit(Lighting(lights=(LIGHT,)))
NO_AMBIENT = lit(Lighting(lights=(LIGHT,), model_ambient=(0.0, 0.0, 0.0, 1.0)))


def independent_worst(expected, actual):
    """The largest max-channel difference and its position (x, y), first in row order from the bottom."""
    d = np.abs(expected.astype(np.int32) - actual.astype(np.int32)).max(axis=2)
    y, x = np.unravel_index(int(np.argmax(d)), d.shape)
    return int(x), int(y), int(d.max())


def test_hand_computed_colours():
    assert tuple(render(FLAT_LIT)[5, 7]) == (112, 112, 112, 255)
    assert tuple(render(NO_AMBIENT)[5, 7]) == (102, 102, 102, 255)


def test_missing_ambient_term_is_shading_with_hand_computed_statistics():
    expected, actual = render(FLAT_LIT), render(NO_AMBIENT)
    result = compare(FLAT_LIT, expected, actual)
    v = result.verdict
    assert v.verdict == FAIL
    assert v.counts == {"shading": 256}
    # every pixel differs by 10 in R, G, B and 0 in alpha: the worst is the first, (0, 0)
    assert (v.worst.x, v.worst.y, v.worst.difference) == (0, 0, 10)
    assert v.worst.expected == (112, 112, 112, 255) and v.worst.actual == (102, 102, 102, 255)
    assert v.worst.category == "shading"
    # the bound of 0.44: float32 lighting (a few 2^-20), +-1/2 LSB vertex fixed point (2.14.9), then truncate or round:
    # [floor((0.44 - 0.5/255) 255), round((0.44 + 0.5/255) 255)] = [floor(111.7), round(112.7)] = [111, 113]
    assert "worst (0, 0) expected (112,112,112,255) actual (102,102,102,255) diff 10: R 102 outside [111, 113]" \
        in v.message
    assert (v.bound["x"], v.bound["y"], v.bound["lo"], v.bound["hi"], v.bound["value"]) == (0, 0, 111, 113, 102)
    assert v.bound["terms"]["vertex fixed point"] == 1 and v.bound["terms"]["unorm"] == 1
    assert v.bound["terms"]["interpolation"] == 0  # a constant colour has no gradient
    assert v.bound["terms"]["lighting"] < 0.01
    assert (v.stats["bound_lo"], v.stats["bound_hi"], v.stats["bound_unorm_lsb"]) == (111, 113, 1)  # in results
    # mean |error| over 4 channels: 30 / 4; MSE (3 * 100) / 4 = 75; PSNR 10 log10(255^2 / 75)
    assert v.stats["mean_error"] == pytest.approx(7.5)
    assert v.stats["max_error"] == 10
    assert v.stats["mse"] == pytest.approx(75.0)
    assert v.stats["psnr"] == pytest.approx(10 * math.log10(255 ** 2 / 75))
    if flip_available():
        assert v.stats["flip_mean"] > 0
    assert v.tolerance.shading_model and v.tolerance.shading_slack_lsb == 0  # recorded
    [f] = [f for f in v.findings if f.category == "shading"]
    assert len(f.pixels) == 256


def test_gates():
    expected, actual = render(FLAT_LIT), render(NO_AMBIENT)
    # the constant gate (no error model) at 10: nothing exceeds it
    v = compare(FLAT_LIT, expected, actual, Tolerance(shading_lsb=10, shading_model=False)).verdict
    assert v.verdict == PASS and v.counts == {}
    assert "within tolerance" in v.message
    # at 9 with a count gate of 256: all 256 exceed it, as many as allowed
    v = compare(FLAT_LIT, expected, actual, Tolerance(shading_lsb=9, shading_count=256, shading_model=False)).verdict
    assert v.verdict == PASS and v.counts == {"shading": 256}
    assert "within the count gate" in v.message
    v = compare(FLAT_LIT, expected, actual, Tolerance(shading_lsb=9, shading_count=255, shading_model=False)).verdict
    assert v.verdict == FAIL
    # the model's bound [111, 113] widened by a slack: 102 is 9 below 111
    assert compare(FLAT_LIT, expected, actual, Tolerance(shading_slack_lsb=9)).verdict.verdict == PASS
    assert compare(FLAT_LIT, expected, actual, Tolerance(shading_slack_lsb=8)).verdict.counts == {"shading": 256}


DARK = lit(Lighting(lights=(), model_ambient=(0.2, 0.2, 0.2, 1.0)))  # 0.2 x 0.2 = 0.04 -> 10.2 -> 10


@pytest.mark.parametrize("offset, verdict", [(2, FAIL), (-2, FAIL), (1, PASS), (-1, PASS)])
def test_systematic_two_lsb_error_on_a_flat_dark_region_fails(offset, verdict):
    # well-conditioned (no light, constant colour): the bound is [floor(9.7), round(10.7)] = [9, 11]
    expected = render(DARK)
    assert tuple(expected[8, 8]) == (10, 10, 10, 255)
    actual = expected.copy()
    actual[..., :3] = (expected[..., :3].astype(int) + offset).astype(np.uint8)
    v = compare(DARK, expected, actual).verdict
    assert v.verdict == verdict
    if verdict == FAIL:
        assert v.counts == {"shading": 256} and (v.bound["lo"], v.bound["hi"]) == (9, 11)


def spot_scene(model: str, stage: str) -> Scene:
    # a 48x48 quad at eye z = -40 and a local light 60 above it, with a local viewer: Blinn's (n . h)^s and Phong's
    # (r . v)^s differ by up to half the highlight (GL 2.1 section 2.14.1 names Blinn's halfway vector)
    mat = Material(specular=(1.0, 1.0, 1.0, 1.0), shininess=5.0, diffuse=(0.5, 0.3, 0.2, 1.0))
    light = Light(index=0, position=(10.0, 10.0, 20.0, 1.0))
    quad = tuple(p(3 * x, 3 * y) for x, y, _, _ in QUAD)
    return Scene(id="lighting/spot", width=48, height=48, projection=ortho(0, 48, 0, 48, -100, 100),
                 modelview=translate(-24, -24, -40),
                 draws=(Draw(mode="triangles", positions=quad, normals=((0.0, 0.0, 1.0),) * 6),),
                 lighting=Lighting(lights=(light,), front_material=mat, local_viewer=True, stage=stage,
                                   specular_model=model))


@pytest.mark.parametrize("stage", ["vertex", "fragment"])
def test_phong_instead_of_blinn_is_shading_at_the_right_worst_pixel(stage):
    expected, actual = render(spot_scene("blinn", stage)), render(spot_scene("phong", stage))
    x, y, d = independent_worst(expected, actual)
    assert d > 3
    result = compare(spot_scene("blinn", stage), expected, actual, Tolerance(shading_lsb=3, shading_model=False))
    v = result.verdict
    assert v.verdict == FAIL
    assert set(v.counts) == {"shading"}  # the shared diagonal carries interpolated colours: no edge ownership
    assert (v.worst.x, v.worst.y, v.worst.difference) == (x, y, d)
    assert v.worst.expected == tuple(int(c) for c in expected[y, x])
    assert v.worst.actual == tuple(int(c) for c in actual[y, x])
    over = np.abs(expected.astype(int) - actual.astype(int)).max(axis=2) > 3
    assert v.counts["shading"] == int(over.sum())
    assert np.array_equal(result.category_map == 7, over)
    # under the error model too (the default): the specular model is no float32 effect; every pixel beyond 3 LSB
    # of a highlight of shininess 5 lies outside its bound
    model = compare(spot_scene("blinn", stage), expected, actual).verdict
    assert model.verdict == FAIL and set(model.counts) == {"shading"}
    assert model.counts["shading"] >= int(over.sum())


def test_reference_against_itself_passes_with_zero_statistics():
    image = render(spot_scene("blinn", "fragment"))
    v = compare(spot_scene("blinn", "fragment"), image, image.copy()).verdict
    assert v.verdict == PASS and v.message == "pass: identical"
    assert v.stats["max_error"] == 0 and v.stats["mean_error"] == 0
    assert "psnr" not in v.stats  # infinite: left out so results stay valid JSON
    assert v.worst is None


def test_interior_only_ignores_differences_near_edges():
    expected = render(FLAT_LIT)
    actual = expected.copy()
    actual[8, 8] = (120, 112, 112, 255)   # 8 LSB at (8,8): its centre (8.5, 8.5) is on the diagonal
    actual[3, 10] = (120, 112, 112, 255)  # (10,3): 4.9 px from the diagonal, 3.5 px from the bottom edge
    assert compare(FLAT_LIT, expected, actual).verdict.counts == {"shading": 2}
    v = compare(FLAT_LIT, expected, actual, Tolerance(interior_only=True)).verdict
    assert v.counts == {"shading": 1} and (v.worst.x, v.worst.y) == (10, 3)


def test_family_defaults():
    line = Scene(id="lines/x", width=8, height=8, draws=(Draw(mode="lines", positions=(p(0, 0), p(1, 1))),))
    tri = Scene(id="triangles/x", width=8, height=8, draws=(Draw(mode="triangles", positions=QUAD[:3]),))
    assert [tolerance_family(s) for s in (line, tri, FLAT_LIT)] == ["lines", "triangles", "lighting"]
    assert default_tolerance(line).shading_lsb == 2 and default_tolerance(line).line_t_px == 0.5
    assert default_tolerance(tri).shading_lsb == 2
    assert default_tolerance(FLAT_LIT).shading_lsb == 3
    assert all(default_tolerance(s).shading_count == 0 and default_tolerance(s).tie_band_px is None
               for s in (line, tri, FLAT_LIT))
    assert default_tolerance(tri, shading_lsb=5).shading_lsb == 5
    with pytest.raises(ValueError, match="shading_lbs.*allowed"):
        default_tolerance(tri, shading_lbs=5)


def test_one_source_for_tolerance_options():
    # glconform run, glconform compare and the pytest plugin expose every Tolerance field, with its doc as help
    import dataclasses

    from glconform.cli import build_parser
    from glconform.compare.tolerance import tolerance_options, tolerance_overrides
    fields = [f.name for f in dataclasses.fields(Tolerance)]
    assert [name for name, _, _ in tolerance_options()] == fields
    parser = build_parser()
    for command in ("run", "compare"):
        extra = ["scene.json", "--backend", "reference"] if command == "compare" else []
        args = parser.parse_args([command, *extra, "--shading-lsb", "4", "--no-line-deviations", "--tie-band-px",
                                  "0.25", "--no-shading-model", "--shading-slack-lsb", "1", "--interior-only"])
        assert tolerance_overrides(lambda name: getattr(args, name)) == {
            "shading_lsb": 4, "line_deviations": False, "tie_band_px": 0.25, "shading_model": False,
            "shading_slack_lsb": 1, "interior_only": True}
        assert tolerance_overrides(lambda name: getattr(parser.parse_args([command, *extra]), name)) == {}
    helps = {flag: kw["help"] for _, flag, kw in tolerance_options()}
    assert helps["--shading-count"].startswith("count gate")
    assert all(helps.values())


@pytest.mark.skipif(not flip_available(), reason="OpenImageIO without FLIP_diff")
def test_flip_policy():
    # FLIP is a statistic for triage: by default computed for failing verdicts only, never for passes.
    # A pass with differing pixels: one pixel 1 LSB off (shading_lsb is at least 1 for every family).
    expected, failing = render(FLAT_LIT), render(NO_AMBIENT)
    near = expected.copy()
    near[5, 7, 0] += 1
    fail = compare(FLAT_LIT, expected, failing).verdict
    assert fail.verdict == FAIL and fail.stats["flip_mean"] > 0 and "flip_computed" not in fail.stats
    ok = compare(FLAT_LIT, expected, near).verdict
    assert ok.verdict == PASS and "flip_mean" not in ok.stats and ok.stats["flip_computed"] == 0
    assert compare(FLAT_LIT, expected, near, flip="always").verdict.stats["flip_mean"] > 0
    assert compare(FLAT_LIT, expected, near, flip=True).verdict.stats["flip_mean"] > 0  # the former bool
    never = compare(FLAT_LIT, expected, failing, flip="never").verdict
    assert "flip_mean" not in never.stats and never.stats["flip_computed"] == 0
    assert compare(FLAT_LIT, expected, expected).verdict.stats["flip_mean"] == 0  # identical: 0 without computing
    with pytest.raises(ValueError):
        compare(FLAT_LIT, expected, near, flip="sometimes")
    # the verdict itself never depends on FLIP
    for policy in ("failing", "always", "never"):
        v = compare(FLAT_LIT, expected, failing, flip=policy).verdict
        assert (v.verdict, v.counts, v.message) == (fail.verdict, fail.counts, fail.message)
