"""The real GL backends (OSMesa, EGL, moderngl) render the same scenes as the reference.

Every GL backend the registry knows is a parameter; one that cannot run here is skipped with the reason and the
install command (CI, which installs them, turns such skips into failures: see conftest.py). One worker per backend
serves the whole session.

Tolerance, stated once:
- triangles: at pixel centres more than 1 pixel from every triangle edge (computed geometrically below), coverage is
  identical to the geometric inside test and to the reference, and each colour channel is within 2 LSB of the
  reference and of the hand-computed value;
- lines (GL 4.6 14.5.1 allows deviations from diamond-exit): every fragment lies within one pixel of a reference
  fragment and vice versa, the fragment count differs by at most one per segment, and where both draw a pixel whose
  centre is more than 1 pixel from every vertex the colours are within 2 LSB.
The reference renders with the backend's own GL_SUBPIXEL_BITS.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from glconform.backends.base import BackendError
from glconform.backends.registry import known_backends
from glconform.reference import render as reference_render
from glconform.scene import Draw, Light, Lighting, Material, Scene
from glconform.scene.matrices import pixel_ortho

LSB = 2  # colour tolerance, per channel
MARGIN = 1.0  # pixels: "away from edges"

GL_ENTRIES = [e for e in known_backends() if e.kind == "gl"]


def _param(entry):
    if entry.available:
        return pytest.param(entry.name, id=entry.name)
    return pytest.param(entry.name, id=entry.name, marks=pytest.mark.skip(
        reason=f"{entry.name}: {entry.reason} (install: {entry.install})"))


GL_PARAMS = [_param(e) for e in GL_ENTRIES]
FIXED_FUNCTION = [p for p in GL_PARAMS if p.values[0] != "moderngl"]


class BackendPool:
    """One open backend (one worker process) per name for the whole test session."""

    def __init__(self):
        self._open = {}

    def get(self, name):
        if name not in self._open:
            entry = next(e for e in GL_ENTRIES if e.name == name)
            self._open[name] = entry.factory()
        return self._open[name]

    def close(self):
        for backend in self._open.values():
            backend.close()


@pytest.fixture(scope="session")
def pool():
    p = BackendPool()
    yield p
    p.close()


@pytest.fixture(params=GL_PARAMS)
def backend(request, pool):
    return pool.get(request.param)


@pytest.fixture(params=FIXED_FUNCTION)
def ff_backend(request, pool):
    return pool.get(request.param)


# -- geometry of the expectations (independent of every renderer) ---------------------------------------------------

def pixel_centres(width, height):
    x, y = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    return np.stack([x, y], axis=-1)  # [row y][column x] = (x, y), row 0 at the bottom as in our images


def segment_distance(p, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    t = np.clip(((p - a) @ d) / (d @ d), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * d), axis=-1)


def triangle_masks(pts, width, height):
    """(inside, far): pixel centres inside the triangle, and those more than MARGIN from every edge."""
    p = pixel_centres(width, height)
    a, b, c = (np.asarray(v, float) for v in pts)
    area = (b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0]
    sides = [np.sign(area) * ((q - o)[0] * (p[..., 1] - o[1]) - (q - o)[1] * (p[..., 0] - o[0]))
             for o, q in ((a, b), (b, c), (c, a))]
    inside = np.all(np.stack(sides) > 0, axis=0)
    far = np.min(np.stack([segment_distance(p, o, q) for o, q in ((a, b), (b, c), (c, a))]), axis=0) > MARGIN
    return inside, far


def barycentric(pts, width, height):
    """Window-space barycentric weights of each pixel centre (affine = perspective-correct when every w is 1)."""
    p = pixel_centres(width, height)
    a, b, c = (np.asarray(v, float) for v in pts)
    m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    uv = (p - a) @ np.linalg.inv(m).T
    return np.stack([1 - uv[..., 0] - uv[..., 1], uv[..., 0], uv[..., 1]], axis=-1)


def covered(image):
    return image[..., :3].any(axis=-1)  # every scene here clears to black and draws non-black colours


def scene_of(draws, width=32, height=32, **kw):
    return Scene(id=kw.pop("id", "gl-test"), width=width, height=height, projection=pixel_ortho(width, height),
                 draws=tuple(draws), **kw)


def vertices(pts, z=0.0):
    return tuple((float(x), float(y), z, 1.0) for x, y in pts)


def assert_triangle_agrees(image, reference, pts, expected=None):
    """The triangle tolerance of the module docstring; `expected` (H, W, 4) is a hand-computed image or None."""
    inside, far = triangle_masks(pts, image.shape[1], image.shape[0])
    assert far.any() and (inside & far).sum() > 20, "the scene must have an interior to compare"
    got, ref = covered(image), covered(reference)
    bad = far & (got != inside)
    assert not bad.any(), f"coverage differs from the geometry at {np.argwhere(bad)[:5].tolist()} (row, col)"
    assert not (far & (ref != inside)).any(), "the reference's coverage differs from the geometry"
    interior = inside & far
    diff = np.abs(image.astype(int) - reference.astype(int))[interior]
    worst = np.unravel_index(np.argmax(diff), diff.shape)
    assert diff.max() <= LSB, f"colour differs from the reference by {diff.max()} LSB (pixel #{worst[0]})"
    if expected is not None:
        diff = np.abs(image.astype(int) - expected.astype(int))[interior]
        assert diff.max() <= LSB, f"colour differs from the hand-computed value by {diff.max()} LSB"


def assert_line_agrees(image, reference, points, segments):
    got, ref = covered(image), covered(reference)
    assert ref.sum() > 10
    g, r = np.argwhere(got), np.argwhere(ref)
    far_g = np.abs(g[:, None, :] - r[None, :, :]).max(axis=2).min(axis=1)
    far_r = np.abs(r[:, None, :] - g[None, :, :]).max(axis=2).min(axis=1)
    assert far_g.max(initial=0) <= 1, f"fragments more than one pixel from the reference line: {g[far_g > 1][:5]}"
    assert far_r.max(initial=0) <= 1, f"reference fragments with no fragment within a pixel: {r[far_r > 1][:5]}"
    assert abs(int(got.sum()) - int(ref.sum())) <= segments, f"{got.sum()} fragments, reference {ref.sum()}"
    p = pixel_centres(image.shape[1], image.shape[0])
    near_vertex = np.min(np.stack([np.linalg.norm(p - np.asarray(v, float), axis=-1) for v in points]), axis=0) <= 1
    both = got & ref & ~near_vertex
    assert both.sum() >= ref.sum() // 2, "too few common fragments to compare colours"
    diff = np.abs(image.astype(int) - reference.astype(int))[both]
    assert diff.max() <= LSB, f"line colour differs from the reference by {diff.max()} LSB"


def reference_for(backend, scene):
    return reference_render(scene, subpixel_bits=backend.describe().subpixel_bits)


# -- the tests -------------------------------------------------------------------------------------------------------

def test_reports_gl_strings(backend):
    info = backend.describe()
    assert info.name == backend.name and info.kind == "gl"
    assert info.vendor.strip() and info.renderer.strip() and info.version.strip()
    assert info.version[0].isdigit(), f"GL_VERSION should start with the version number: {info.version!r}"
    assert info.subpixel_bits >= 4, "GL requires at least 4 subpixel bits (GL 4.6 table 23.x, SUBPIXEL_BITS)"
    assert {"lines", "triangles", "lighting", "flat_shading"} <= info.features


TRI = ((3.3, 2.7), (28.6, 6.1), (9.4, 29.2))  # counter-clockwise, no vertex on the pixel grid
TRI_COLORS = ((1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 1.0), (0.0, 0.0, 1.0, 1.0))


def test_unlit_triangle(backend):
    scene = scene_of([Draw("triangles", vertices(TRI), colors=TRI_COLORS)])
    image = backend.render(scene)
    # By hand: the colour at a centre is the barycentric mix of the vertex colours, rounded (GL 4.6 14.6.1, 17.3).
    weights = barycentric(TRI, 32, 32)
    expected = np.round(np.clip(weights @ np.asarray(TRI_COLORS), 0, 1) * 255).astype(np.uint8)
    assert_triangle_agrees(image, reference_for(backend, scene), TRI, expected)


def test_flat_shaded_triangle_takes_the_last_vertex(backend):
    scene = scene_of([Draw("triangles", vertices(TRI), colors=TRI_COLORS)], shade_model="flat")
    image = backend.render(scene)
    expected = np.zeros((32, 32, 4), np.uint8)
    expected[...] = (0, 0, 255, 255)  # provoking vertex = the third (GL 4.6 table 10.x)
    assert_triangle_agrees(image, reference_for(backend, scene), TRI, expected)


MATERIAL = Material(ambient=(0.2, 0.1, 0.1, 1.0), diffuse=(0.6, 0.5, 0.3, 1.0), specular=(0.5, 0.4, 0.3, 1.0),
                    shininess=10.0)
LIGHT = Light(index=0, ambient=(0.1, 0.1, 0.1, 1.0), diffuse=(0.9, 0.8, 0.7, 1.0), specular=(1.0, 1.0, 1.0, 1.0),
              position=(1.0, 2.0, 3.0, 0.0))


def test_lit_triangle_directional_light_by_hand(backend):
    lighting = Lighting(lights=(LIGHT,), front_material=MATERIAL, back_material=MATERIAL,
                        model_ambient=(0.2, 0.2, 0.2, 1.0))
    scene = scene_of([Draw("triangles", vertices(TRI), normals=((0.0, 0.0, 1.0),) * 3)], lighting=lighting)
    image = backend.render(scene)
    # GL 2.1 2.14.1 by hand, n = (0,0,1), VP = (1,2,3)/sqrt(14), h = normalize(VP + (0,0,1)), infinite viewer.
    n_vp = 3 / math.sqrt(14)
    h = np.array([1, 2, 3]) / math.sqrt(14) + np.array([0, 0, 1])
    n_h = h[2] / np.linalg.norm(h)
    color = [MATERIAL.emission[i] + MATERIAL.ambient[i] * 0.2 + MATERIAL.ambient[i] * LIGHT.ambient[i]
             + n_vp * MATERIAL.diffuse[i] * LIGHT.diffuse[i] + n_h ** 10 * MATERIAL.specular[i] * LIGHT.specular[i]
             for i in range(3)]
    assert max(color) < 1.0, "the hand-computed colour must not saturate"
    expected = np.zeros((32, 32, 4), np.uint8)
    expected[...] = [round(c * 255) for c in color] + [255]
    assert_triangle_agrees(image, reference_for(backend, scene), TRI, expected)


def test_lit_triangle_gouraud_positional_light(backend):
    """Diffuse + specular + ambient, per-vertex normals, a positional attenuated light and a local viewer."""
    light = Light(index=0, ambient=(0.1, 0.1, 0.1, 1.0), diffuse=(0.9, 0.8, 0.7, 1.0), specular=(1.0, 1.0, 1.0, 1.0),
                  position=(20.0, 12.0, 30.0, 1.0), linear_attenuation=0.01)
    lighting = Lighting(lights=(light,), front_material=MATERIAL, back_material=MATERIAL, local_viewer=True)
    normals = ((0.0, 0.0, 1.0), (0.6, 0.0, 0.8), (0.0, -0.6, 0.8))
    scene = scene_of([Draw("triangles", vertices(TRI), normals=normals)], lighting=lighting)
    assert_triangle_agrees(backend.render(scene), reference_for(backend, scene), TRI)


def test_lit_triangle_two_sided_back_face(backend):
    """A clockwise triangle is a back face: two-sided lighting uses the back material and -n (GL 2.1 2.14.1)."""
    back = Material(ambient=(0.1, 0.2, 0.1, 1.0), diffuse=(0.2, 0.6, 0.4, 1.0), specular=(0.3, 0.3, 0.3, 1.0),
                    shininess=5.0)
    lighting = Lighting(lights=(LIGHT,), front_material=MATERIAL, back_material=back, two_side=True,
                        color_control="separate_specular_color")
    cw = TRI[::-1]
    scene = scene_of([Draw("triangles", vertices(cw), normals=((0.0, 0.0, -1.0),) * 3)], lighting=lighting)
    assert_triangle_agrees(backend.render(scene), reference_for(backend, scene), cw)


LINE = ((2.5, 3.2), (27.3, 11.8))  # x-major
STEEP = ((3.1, 2.2), (9.7, 28.4))  # y-major
STRIP = ((2.2, 2.6), (20.4, 9.3), (12.7, 27.9), (29.1, 30.2))


def _line_colors(n):
    return tuple((1.0 if i % 2 else 0.0, 0.5, 0.0 if i % 2 else 1.0, 1.0) for i in range(n))


@pytest.mark.parametrize("points", [LINE, STEEP], ids=["x-major", "y-major"])
def test_line(backend, points):
    scene = scene_of([Draw("lines", vertices(points), colors=_line_colors(2))])
    assert_line_agrees(backend.render(scene), reference_for(backend, scene), points, 1)


def test_line_strip(backend):
    scene = scene_of([Draw("line_strip", vertices(STRIP), colors=_line_colors(len(STRIP)))])
    assert_line_agrees(backend.render(scene), reference_for(backend, scene), STRIP, len(STRIP) - 1)


def test_additive_blend_and_depth_test(backend):
    """Two overlapping triangles: GL_ONE, GL_ONE adds them; with GL_LESS the nearer one (smaller z) wins."""
    a = ((2.0, 2.0), (30.0, 2.0), (16.0, 30.0))
    b = ((2.0, 30.0), (16.0, 2.0), (30.0, 30.0))
    red, green = ((0.4, 0.0, 0.0, 1.0),) * 3, ((0.0, 0.6, 0.0, 1.0),) * 3
    both = scene_of([Draw("triangles", vertices(a), colors=red), Draw("triangles", vertices(b), colors=green)],
                    blend="additive")
    image = backend.render(both)
    ia, fa = triangle_masks(a, 32, 32)
    ib, fb = triangle_masks(b, 32, 32)
    overlap = ia & ib & fa & fb
    assert overlap.sum() > 5
    assert np.all(np.abs(image[overlap][:, :3].astype(int) - [102, 153, 0]) <= 1)
    depth = scene_of([Draw("triangles", vertices(a, z=0.5), colors=red),
                      Draw("triangles", vertices(b, z=-0.5), colors=green)], depth_test=True)
    image = backend.render(depth)
    # pixel_ortho has near -1, far 1: window depth = (1 - z_eye) / 2, so red (z 0.5) is at 0.25 and green (z -0.5)
    # at 0.75; green, drawn second, fails GL_LESS where they overlap.
    assert np.all(image[overlap][:, :3] == [102, 0, 0])
    assert np.array_equal(image[overlap], reference_for(backend, depth)[overlap])


def test_fixed_function_backends_refuse_fragment_lighting(ff_backend):
    lighting = Lighting(lights=(LIGHT,), stage="fragment")
    scene = scene_of([Draw("triangles", vertices(TRI))], lighting=lighting)
    assert "fragment_lighting" not in ff_backend.describe().features
    with pytest.raises(BackendError, match="fragment_lighting"):
        ff_backend.render(scene)
    phong = scene_of([Draw("triangles", vertices(TRI))], lighting=Lighting(lights=(LIGHT,), specular_model="phong"))
    with pytest.raises(BackendError, match="phong_specular"):
        ff_backend.render(phong)


def test_fixed_function_module_refuses_what_it_cannot_draw():
    """The worker-side check, without a context: the drawing code itself will not draw these scenes differently."""
    from glconform.backends.fixed_function import FIXED_FUNCTION_FEATURES, _unsupported
    assert "fragment_lighting" not in FIXED_FUNCTION_FEATURES and "phong_specular" not in FIXED_FUNCTION_FEATURES
    assert _unsupported(scene_of([Draw("triangles", vertices(TRI))], lighting=Lighting(stage="fragment")))
    assert _unsupported(scene_of([Draw("triangles", vertices(TRI))], lighting=Lighting(specular_model="phong")))
    assert not _unsupported(scene_of([Draw("triangles", vertices(TRI))], lighting=Lighting()))


def test_wide_lines_on_fixed_function(ff_backend):
    """Width 3, x-major: three fragments per column (GL 4.6 14.5.2.1), as the reference draws them."""
    scene = scene_of([Draw("lines", vertices(((2.5, 10.2), (29.5, 16.6))), colors=((1.0, 1.0, 1.0, 1.0),) * 2)],
                     line_width=3.0)
    image = ff_backend.render(scene)
    columns = covered(image).sum(axis=0)
    assert set(columns[4:28]) == {3}, f"fragments per column: {columns.tolist()}"


# -- moderngl: GLSL lighting options -----------------------------------------------------------------------------------

@pytest.fixture
def moderngl(pool):
    entry = next((e for e in GL_ENTRIES if e.name == "moderngl"), None)
    if entry is None or not entry.available:
        pytest.skip(f"moderngl: {entry.reason if entry else 'not registered'} "
                    f"(install: {entry.install if entry else 'pip install moderngl'})")
    return pool.get("moderngl")


@pytest.mark.parametrize("stage,model", [("vertex", "phong"), ("fragment", "blinn"), ("fragment", "phong")],
                         ids=["vertex-phong", "fragment-blinn", "fragment-phong"])
def test_moderngl_lighting_options(moderngl, stage, model):
    """A spot light above the triangle and a directional one; the specular term changes the interior by up to
    24 (vertex, Phong) to 84 (fragment, Blinn) LSB, so a wrong highlight cannot pass. Normals are unnormalized
    (GL_NORMALIZE on)."""
    light = Light(index=0, position=(14.0, 12.0, 25.0, 1.0), specular=(1.0, 1.0, 1.0, 1.0),
                  spot_direction=(0.0, -0.2, -1.0), spot_cutoff=70.0, spot_exponent=2.0)
    lighting = Lighting(lights=(light, Light(index=1, diffuse=(0.3, 0.3, 0.3, 1.0), position=(1.0, 2.0, 3.0, 0.0))),
                        front_material=MATERIAL, stage=stage, specular_model=model, normalize=True)
    normals = ((0.0, 0.0, 2.0), (0.6, 0.0, 0.8), (0.0, -0.6, 0.8))
    scene = scene_of([Draw("triangles", vertices(TRI), normals=normals)], lighting=lighting)
    assert_triangle_agrees(moderngl.render(scene), reference_for(moderngl, scene), TRI)


def test_moderngl_fragment_lighting_differs_from_vertex(moderngl):
    """A highlight in the middle of a large triangle: per-fragment lighting finds it, per-vertex lighting cannot."""
    big = ((1.0, 1.0), (31.0, 1.0), (16.0, 31.0))
    light = Light(index=0, position=(16.0, 12.0, 6.0, 1.0))
    material = Material(diffuse=(0.2, 0.2, 0.2, 1.0), specular=(1.0, 1.0, 1.0, 1.0), shininess=40.0)
    images = {}
    for stage in ("vertex", "fragment"):
        lighting = Lighting(lights=(light,), front_material=material, stage=stage, local_viewer=True)
        scene = scene_of([Draw("triangles", vertices(big), normals=((0.0, 0.0, 1.0),) * 3)], lighting=lighting)
        images[stage] = moderngl.render(scene)
        assert_triangle_agrees(images[stage], reference_for(moderngl, scene), big)
    inside, far = triangle_masks(big, 32, 32)
    assert images["fragment"][inside & far, 0].max() > images["vertex"][inside & far, 0].max() + 100


def test_moderngl_refuses_wide_lines(moderngl):
    scene = scene_of([Draw("lines", vertices(LINE))], line_width=3.0)
    assert "wide_lines" not in moderngl.describe().features
    with pytest.raises(BackendError, match="wide_lines"):
        moderngl.render(scene)


# -- subpixel bits ---------------------------------------------------------------------------------------------------

def _osmesa(pool, driver):
    entry = next(e for e in GL_ENTRIES if e.name == f"osmesa-{driver}")
    if not entry.available:
        pytest.skip(f"{entry.name}: {entry.reason} (install: {entry.install})")
    return pool.get(entry.name)


def _snapping_triangles():
    """Triangles whose coverage at 4 and at 8 subpixel bits differs (found by the reference, checked here), with
    no pixel centre exactly on an edge at either precision, so tie rules play no part."""
    rng = np.random.default_rng(7)
    out = []
    while len(out) < 8:
        pts = rng.uniform(2, 62, size=(3, 2)).round(4)
        scene = scene_of([Draw("triangles", vertices(pts), colors=((1.0, 1.0, 1.0, 1.0),) * 3)], 64, 64)
        cov4, cov8 = covered(reference_render(scene, subpixel_bits=4)), covered(reference_render(scene, 8))
        if np.array_equal(cov4, cov8) or _has_tie(pts, 4) or _has_tie(pts, 8):
            continue
        out.append((scene, cov4, cov8))
    return out


def _has_tie(pts, bits):
    s = 1 << bits
    v = np.round(np.asarray(pts) * s).astype(np.int64)  # snapped vertices, in units of 1/2^bits
    c = (pixel_centres(64, 64) * s).astype(np.int64)
    for o, q in ((v[0], v[1]), (v[1], v[2]), (v[2], v[0])):
        if np.any((q - o)[0] * (c[..., 1] - o[1]) - (q - o)[1] * (c[..., 0] - o[0]) == 0):
            return True
    return False


def test_osmesa_subpixel_bits_are_what_mesa_documents(pool):
    """Mesa 22.3: llvmpipe answers PIPE_CAP_RASTERIZER_SUBPIXEL_BITS with 8 (lp_screen.c); softpipe keeps Gallium's
    default of 4 (u_screen.c, "GLES 2.0 minimum value"). GL_SUBPIXEL_BITS reports that cap."""
    assert _osmesa(pool, "llvmpipe").describe().subpixel_bits == 8
    assert _osmesa(pool, "softpipe").describe().subpixel_bits == 4


@pytest.mark.parametrize("name", ["osmesa-llvmpipe", "egl-llvmpipe", "moderngl"])
def test_llvmpipe_snaps_to_its_reported_subpixel_bits(pool, name):
    """With the reference at the reported bits, llvmpipe's coverage is identical everywhere, edges included; at
    4 bits it is not (so the comparison can tell the precisions apart)."""
    entry = next((e for e in GL_ENTRIES if e.name == name), None)
    if entry is None or not entry.available:
        pytest.skip(f"{name}: {entry.reason if entry else 'no such EGL device here'} "
                    f"(install: {entry.install if entry else 'apt-get install libegl-mesa0'})")
    backend = pool.get(name)
    if not backend.describe().renderer.startswith("llvmpipe"):
        pytest.skip(f"{name} runs on {backend.describe().renderer}, not llvmpipe")
    bits = backend.describe().subpixel_bits
    assert bits == 8
    mismatches_4 = 0
    for scene, cov4, cov8 in _snapping_triangles():
        got = covered(backend.render(scene))
        assert np.array_equal(got, cov8), f"{name}: coverage differs from the {bits}-bit reference"
        mismatches_4 += int((got != cov4).sum())
    assert mismatches_4 > 0


def test_softpipe_rasterizes_finer_than_its_reported_subpixel_bits(pool):
    """Recorded finding (Mesa 22.3.6): softpipe reports 4 subpixel bits but sets up edges in floating point without
    snapping to 1/16 pixel, so near edges its coverage follows the 8-bit reference far more closely than the 4-bit
    one. The interior comparisons above (reference at the reported 4 bits) are unaffected."""
    backend = _osmesa(pool, "softpipe")
    assert backend.describe().subpixel_bits == 4
    off4 = off8 = 0
    for scene, cov4, cov8 in _snapping_triangles():
        got = covered(backend.render(scene))
        off4 += int((got != cov4).sum())
        off8 += int((got != cov8).sum())
    assert off8 < off4, f"softpipe vs 4-bit reference: {off4} pixels differ, vs 8-bit: {off8}"


# -- registry, command line, EGL fallback --------------------------------------------------------------------------

def test_registry_knows_every_built_in_backend():
    from glconform.backends.registry import available_backends
    names = [e.name for e in known_backends()]
    for name in ("reference", "dda", "bresenham", "edgewalk", "osmesa-llvmpipe", "osmesa-softpipe", "moderngl"):
        assert name in names
    assert any(n == "egl" or n.startswith("egl-") for n in names)
    for entry in known_backends():
        assert entry.available == (entry.factory is not None)
        if not entry.available:
            assert entry.reason and entry.install, f"{entry.name} must say why and how to install"
    assert all(e.kind == "gl" for e in available_backends(kinds=("gl",)))
    with pytest.raises(ValueError, match="allowed: reference, classic, gl, plugin"):
        available_backends(kinds=("vulkan",))


def test_open_backend_errors_name_the_choices():
    from glconform.backends.base import BackendUnavailable
    from glconform.backends.registry import open_backend
    with pytest.raises(BackendUnavailable, match=r"unknown backend 'osmesa-swrast'; known: reference, .*osmesa-llvmpipe"):
        open_backend("osmesa-swrast")
    assert open_backend("reference-4bit").describe().subpixel_bits == 4


def test_an_unimportable_module_is_an_unavailable_entry():
    from glconform.backends.registry import _module_entry
    entry = _module_entry("ghost", "classic", "glconform.no_such_module", "Ghost", "")
    assert not entry.available and "glconform.no_such_module is not importable" in entry.reason
    assert entry.install == "pip install -e ."


def test_cli_backends_lists_gl_strings_and_subpixel_bits(capsys):
    import json
    from glconform.cli import main
    assert main(["backends", "--json"]) == 0
    listed = {item["name"]: item for item in json.loads(capsys.readouterr().out)}
    for entry in GL_ENTRIES:
        item = listed[entry.name]
        if entry.available:
            assert "error" not in item, item.get("error")
            info = item["info"]
            assert info["vendor"] and info["renderer"] and info["version"] and info["subpixel_bits"] >= 4
        else:
            assert item["reason"] and item["install"]
    assert main(["backends"]) == 0
    text = capsys.readouterr().out
    assert "osmesa-softpipe" in text and "GL_SUBPIXEL_BITS" in text


@pytest.mark.parametrize("name", [p.values[0] for p in GL_PARAMS],
                         ids=[p.values[0] for p in GL_PARAMS])
def test_cli_render_writes_the_image(tmp_path, name, pool):
    entry = next(e for e in GL_ENTRIES if e.name == name)
    if not entry.available:
        pytest.skip(f"{name}: {entry.reason} (install: {entry.install})")
    from glconform.cli import main
    from glconform.imagefile import read_image
    from glconform.scene import save_scene
    scene = scene_of([Draw("triangles", vertices(TRI), colors=TRI_COLORS)])
    save_scene(scene, tmp_path / "scene.json")
    assert main(["render", str(tmp_path / "scene.json"), "--backend", name, "--out", str(tmp_path / "out.png")]) == 0
    written, _ = read_image(tmp_path / "out.png")
    assert np.array_equal(written, pool.get(name).render(scene))  # same rows, same order as render()


def test_egl_surfaceless_platform_renders():
    """The fallback used where EGL has no device enumeration: Mesa's surfaceless platform."""
    from glconform.backends.egl import EGLDevice, egl_backend, egl_library
    if egl_library() is None:
        pytest.skip("libEGL is not installed (install: apt-get install libegl1 libegl-mesa0)")
    backend = egl_backend(EGLDevice("llvmpipe", "surfaceless", 0, "", "", ""))
    try:
        assert backend.describe().renderer.startswith("llvmpipe")
        scene = scene_of([Draw("triangles", vertices(TRI), colors=TRI_COLORS)])
        assert_triangle_agrees(backend.render(scene), reference_for(backend, scene), TRI)
    finally:
        backend.close()


def test_egl_device_names():
    from glconform.backends.egl import device_slug
    assert device_slug("Mesa/X.org", "llvmpipe (LLVM 15.0.6, 256 bits)") == "llvmpipe"
    assert device_slug("NVIDIA Corporation", "NVIDIA H100 80GB HBM3/PCIe/SSE2") == "nvidia"
    assert device_slug("AMD", "AMD Radeon RX 6800 (navi21, LLVM 15.0.7, DRM 3.49)") == "amd"
    assert device_slug("Intel", "Mesa Intel(R) UHD Graphics 620 (KBL GT2)") == "intel"
