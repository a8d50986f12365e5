"""moderngl backend: a core-profile (3.3+) context through moderngl's EGL standalone mode, lighting in GLSL.

The shaders implement GL 2.1's lighting equation (section 2.14.1: all lights, attenuation, spot, local viewer,
two-sided lighting, separate specular, colour material, NORMALIZE / RESCALE_NORMAL) per vertex (Gouraud, as fixed
function does), and as scene options per fragment (lighting.stage == "fragment") and with Phong's reflection-vector
specular (lighting.specular_model == "phong"). Conventions follow the reference: per-fragment lighting interpolates
the eye-space position (homogeneous, perspective-correct) and the eye-space normal (after the NORMALIZE / RESCALE
rule) and normalizes the normal per fragment; with flat shading the provoking vertex's per-vertex colour is used.
Flat shading is GLSL's `flat` qualifier with GL's default provoking vertex (the last). Core profiles have no wide
lines, so "wide_lines" is not supported. Runs in its own worker process like the other GL backends.
"""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np

from ..scene import Scene
from ..scene.features import FEATURES
from .base import BackendError, BackendUnavailable
from .packed import draw_arrays
from .worker import WorkerBackend, WorkerSpec

INSTALL = "pip install moderngl glcontext && apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
MODERNGL_FEATURES = frozenset(FEATURES) - {"wide_lines"}
GL_DITHER = 0x0BD0
GL_MULTISAMPLE = 0x809D


def moderngl_backend(device_index: int = 0, scene_timeout: float = 120.0) -> WorkerBackend:
    import importlib.util
    if importlib.util.find_spec("moderngl") is None:
        raise BackendUnavailable("the moderngl package is not installed", INSTALL)
    if ctypes.util.find_library("EGL") is None:
        raise BackendUnavailable("libEGL is not installed", INSTALL)
    return WorkerBackend(WorkerSpec(
        name="moderngl", renderer="glconform.backends.moderngl_backend:ModernGLRenderer",
        options={"device_index": device_index}, env={"GALLIUM_DRIVER": "llvmpipe"}, scene_timeout=scene_timeout))


# One lighting function, compiled into both stages (per-vertex and per-fragment evaluation share every line).
LIGHTING_GLSL = """
const int MAX_LIGHTS = 8;
uniform int u_num_lights;
uniform vec4 u_light_position[MAX_LIGHTS];   // eye space (transformed by each light's modelview on the CPU)
uniform vec3 u_light_spot_direction[MAX_LIGHTS];
uniform vec4 u_light_ambient[MAX_LIGHTS];
uniform vec4 u_light_diffuse[MAX_LIGHTS];
uniform vec4 u_light_specular[MAX_LIGHTS];
uniform float u_light_spot_exponent[MAX_LIGHTS];
uniform float u_light_spot_cutoff[MAX_LIGHTS];
uniform float u_light_spot_cos_cutoff[MAX_LIGHTS];
uniform vec3 u_light_attenuation[MAX_LIGHTS];  // k0, k1, k2
uniform vec4 u_material_emission[2];   // [0] front, [1] back
uniform vec4 u_material_ambient[2];
uniform vec4 u_material_diffuse[2];
uniform vec4 u_material_specular[2];
uniform float u_material_shininess[2];
uniform vec4 u_model_ambient;
uniform bool u_local_viewer;
uniform bool u_separate_specular;
uniform bool u_phong;
uniform bool u_color_material[2];    // does COLOR_MATERIAL apply to the front / back material
uniform int u_color_material_mode;   // 1 emission, 2 ambient, 3 diffuse, 4 specular, 5 ambient_and_diffuse

vec3 safe_normalize(vec3 v) {  // zero stays zero: no direction, no lighting term (as the reference)
    float len = length(v);
    return len > 0.0 ? v / len : vec3(0.0);
}

float power(float base, float e) {  // GLSL's pow is undefined at 0^0; the formula gives 1 there
    if (e == 0.0) return 1.0;
    return base <= 0.0 ? 0.0 : pow(base, e);
}

vec3 scaled(float s, vec3 term) {  // a zero term stays zero even for an infinite attenuation
    return mix(s * term, vec3(0.0), equal(term, vec3(0.0)));
}

// c = e_cm + a_cm*a_cs + sum_i att_i*spot_i*(a_cm*a_cli + (n.VP_i)*d_cm*d_cli + f_i*(n.h_i)^s_rm*s_cm*s_cli)
void shade(vec4 eye, vec3 n, vec4 color, int face, out vec4 primary, out vec4 secondary) {
    if (face == 1) n = -n;
    vec4 emission = u_material_emission[face];
    vec4 ambient = u_material_ambient[face];
    vec4 diffuse = u_material_diffuse[face];
    vec4 specular = u_material_specular[face];
    if (u_color_material[face]) {
        if (u_color_material_mode == 1) emission = color;
        if (u_color_material_mode == 2 || u_color_material_mode == 5) ambient = color;
        if (u_color_material_mode == 3 || u_color_material_mode == 5) diffuse = color;
        if (u_color_material_mode == 4) specular = color;
    }
    float shininess = u_material_shininess[face];
    vec3 pri = emission.rgb + ambient.rgb * u_model_ambient.rgb;
    vec3 sec = vec3(0.0);
    bool finite = eye.w != 0.0;
    vec3 p = finite ? eye.xyz / eye.w : vec3(0.0);
    vec3 to_eye = u_local_viewer ? safe_normalize(finite ? -p : -eye.xyz) : vec3(0.0, 0.0, 1.0);
    for (int i = 0; i < u_num_lights; ++i) {
        vec4 L = u_light_position[i];
        vec3 to_light;
        if (L.w != 0.0) to_light = finite ? L.xyz / L.w - p : -eye.xyz;
        else to_light = finite ? L.xyz : L.xyz - eye.xyz;
        vec3 vp = safe_normalize(to_light);
        float n_vp = dot(n, vp);
        float base;
        if (u_phong) base = max(dot(2.0 * n_vp * n - vp, to_eye), 0.0);  // (r . v), r = reflect(-VP, n)
        else base = max(dot(n, safe_normalize(vp + to_eye)), 0.0);      // (n . h), h = VP + VP_e
        float highlight = n_vp > 0.0 ? power(base, shininess) : 0.0;
        float att = 1.0;
        if (L.w != 0.0) {
            vec3 k = u_light_attenuation[i];
            if (finite) {
                float d = length(to_light);
                att = 1.0 / (k.x + k.y * d + k.z * d * d);
            } else {
                att = (k.y != 0.0 || k.z != 0.0) ? 0.0 : 1.0 / k.x;  // a vertex at infinity is infinitely far
            }
        }
        float spot = 1.0;
        if (u_light_spot_cutoff[i] != 180.0) {
            vec3 s = u_light_spot_direction[i];
            vec3 from_light = -to_light;
            float along = max(dot(from_light, s), 0.0);
            float c = u_light_spot_cos_cutoff[i];
            bool inside = along * along >= c * c * dot(from_light, from_light) * dot(s, s);
            float cosine = min(dot(safe_normalize(from_light), safe_normalize(s)), 1.0);
            spot = inside ? power(max(cosine, 0.0), u_light_spot_exponent[i]) : 0.0;
        }
        float scale = att * spot;
        vec3 diffuse_ambient = ambient.rgb * u_light_ambient[i].rgb
                             + max(n_vp, 0.0) * diffuse.rgb * u_light_diffuse[i].rgb;
        vec3 spec = highlight * specular.rgb * u_light_specular[i].rgb;
        if (u_separate_specular) {
            pri += scaled(scale, diffuse_ambient);
            sec += scaled(scale, spec);
        } else {
            pri += scaled(scale, diffuse_ambient + spec);
        }
    }
    primary = vec4(clamp(pri, 0.0, 1.0), clamp(diffuse.a, 0.0, 1.0));
    secondary = vec4(clamp(sec, 0.0, 1.0), 0.0);
}
"""

# u_mode: 0 unlit, 1 lit per vertex, 2 lit per fragment. A runtime branch (not #ifdef) keeps every attribute
# active in every program, so one vertex layout fits all.
VERTEX_GLSL = """
#version 330
in vec4 in_position;
in vec4 in_color;
in vec3 in_normal;
uniform mat4 u_projection;
uniform mat4 u_modelview;
uniform mat3 u_normal_matrix;  // inverse transpose of the modelview's upper-left 3x3, RESCALE_NORMAL applied
uniform bool u_normalize;
uniform bool u_two_side;
uniform int u_mode;
INTERP out vec4 v_front;
INTERP out vec4 v_back;
out vec4 v_eye;
out vec3 v_normal;
out vec4 v_color;
""" + LIGHTING_GLSL + """
void main() {
    vec4 eye = u_modelview * in_position;
    gl_Position = u_projection * eye;
    vec3 n = u_normal_matrix * in_normal;
    if (u_normalize) n = safe_normalize(n);
    v_eye = eye;
    v_normal = n;
    v_color = in_color;
    if (u_mode == 0) {
        v_front = clamp(in_color, 0.0, 1.0);  // colours are clamped when lighting is off (GL 2.1 2.14.8)
        v_back = v_front;
    } else {
        vec4 p, s;
        shade(eye, n, in_color, 0, p, s);
        v_front = p + s;
        v_back = v_front;
        if (u_two_side) {
            shade(eye, n, in_color, 1, p, s);
            v_back = p + s;
        }
    }
}
"""

FRAGMENT_GLSL = """
#version 330
INTERP in vec4 v_front;
INTERP in vec4 v_back;
in vec4 v_eye;
in vec3 v_normal;
in vec4 v_color;
uniform bool u_two_side;
uniform int u_mode;
out vec4 f_color;
""" + LIGHTING_GLSL + """
void main() {
    if (u_mode == 2) {
        vec4 p, s;
        // Two-sided lighting chooses by the window-space orientation (gl_FrontFacing; always true for lines).
        shade(v_eye, safe_normalize(v_normal), v_color, (u_two_side && !gl_FrontFacing) ? 1 : 0, p, s);
        f_color = p + s;
    } else {
        f_color = gl_FrontFacing ? v_front : v_back;
    }
}
"""

_MODES = {"lines": "LINES", "line_strip": "LINE_STRIP", "line_loop": "LINE_LOOP", "triangles": "TRIANGLES",
          "triangle_strip": "TRIANGLE_STRIP", "triangle_fan": "TRIANGLE_FAN"}
_COLOR_MATERIAL_MODES = {"emission": 1, "ambient": 2, "diffuse": 3, "specular": 4, "ambient_and_diffuse": 5}


def column_major(matrix) -> bytes:
    """GLSL matrices are column-major; ours are rows."""
    return np.ascontiguousarray(np.asarray(matrix, dtype=np.float32).T).tobytes()


def normal_matrix(lighting, modelview) -> np.ndarray:
    """The inverse transpose of the upper-left 3x3 (GL 2.1 2.11.3), scaled by RESCALE_NORMAL's factor
    1 / sqrt(m31^2 + m32^2 + m33^2) of the inverse's third row."""
    m = np.asarray(modelview, dtype=np.float64)[:3, :3]
    try:
        inverse = np.linalg.inv(m)
    except np.linalg.LinAlgError:
        raise BackendError("the modelview's upper-left 3x3 is singular: normals cannot be transformed") from None
    n = inverse.T
    if lighting.rescale_normal:
        n = n / np.sqrt(inverse[2] @ inverse[2])
    return n


def lighting_uniforms(scene: Scene) -> dict:
    """Uniform values (numpy arrays or scalars) of the scene's lighting state; lights in eye coordinates."""
    lighting = scene.lighting
    if lighting is None:
        return {"u_mode": 0, "u_normal_matrix": np.identity(3), "u_normalize": False, "u_two_side": False}
    lights = [light for light in sorted(lighting.lights, key=lambda l: l.index) if light.enabled]
    k = max(len(lights), 1)
    pos, spot_dir = np.zeros((k, 4)), np.zeros((k, 3))
    for i, light in enumerate(lights):
        m = np.asarray(light.modelview, dtype=np.float64)
        pos[i] = m @ np.asarray(light.position)  # GL 2.1 2.14.2: the modelview current at glLight time
        spot_dir[i] = m[:3, :3] @ np.asarray(light.spot_direction)
    column = lambda name: np.array([getattr(light, name) for light in lights] or [0.0], dtype=np.float64)
    rows = lambda name: np.array([getattr(light, name) for light in lights] or [(0.0,) * 4], dtype=np.float64)
    # Per-fragment lighting of flat-shaded primitives uses the provoking vertex's per-vertex colour (as the
    # reference does): only the smooth case evaluates the equation per fragment.
    mode = 2 if lighting.stage == "fragment" and scene.shade_model == "smooth" else 1
    cm = lighting.color_material
    materials = (lighting.front_material, lighting.back_material)
    return {
        "u_mode": mode, "u_normal_matrix": normal_matrix(lighting, scene.modelview),
        "u_normalize": lighting.normalize, "u_two_side": lighting.two_side,
        "u_num_lights": len(lights), "u_light_position": pos, "u_light_spot_direction": spot_dir,
        "u_light_ambient": rows("ambient"), "u_light_diffuse": rows("diffuse"), "u_light_specular": rows("specular"),
        "u_light_spot_exponent": column("spot_exponent"), "u_light_spot_cutoff": column("spot_cutoff"),
        "u_light_spot_cos_cutoff": np.array([_cos_degrees(l.spot_cutoff) for l in lights] or [1.0]),
        "u_light_attenuation": np.array([(l.constant_attenuation, l.linear_attenuation, l.quadratic_attenuation)
                                         for l in lights] or [(1.0, 0.0, 0.0)]),
        "u_material_emission": np.array([m.emission for m in materials]),
        "u_material_ambient": np.array([m.ambient for m in materials]),
        "u_material_diffuse": np.array([m.diffuse for m in materials]),
        "u_material_specular": np.array([m.specular for m in materials]),
        "u_material_shininess": np.array([m.shininess for m in materials]),
        "u_model_ambient": np.array(lighting.model_ambient), "u_local_viewer": lighting.local_viewer,
        "u_separate_specular": lighting.color_control == "separate_specular_color",
        "u_phong": lighting.specular_model == "phong",
        "u_color_material": np.array([cm is not None and cm.face in ("front", "front_and_back"),
                                      cm is not None and cm.face in ("back", "front_and_back")]),
        "u_color_material_mode": _COLOR_MATERIAL_MODES[cm.mode] if cm is not None else 0,
    }


def _cos_degrees(angle: float) -> float:
    """cos with the exact values at 0, 60 and 90 degrees, so a spot exactly at its cutoff stays inside."""
    return {0.0: 1.0, 60.0: 0.5, 90.0: 0.0}.get(float(angle), float(np.cos(np.radians(angle))))


class ModernGLRenderer:
    """Worker-side renderer: a moderngl EGL standalone context, two programs (smooth / flat), one framebuffer."""

    def __init__(self, device_index: int = 0):
        import moderngl
        self._mgl = moderngl
        try:
            self._ctx = moderngl.create_context(standalone=True, backend="egl", require=330,
                                                device_index=device_index)
        except Exception as e:
            raise BackendError(f"moderngl could not create an EGL core context: {type(e).__name__}: {e}") from None
        info = self._ctx.info
        self._strings = {"vendor": info["GL_VENDOR"], "renderer": info["GL_RENDERER"], "version": info["GL_VERSION"],
                         "subpixel_bits": int(info["GL_SUBPIXEL_BITS"])}
        self._programs = {}
        for interp in ("smooth", "flat"):
            self._programs[interp] = self._ctx.program(vertex_shader=VERTEX_GLSL.replace("INTERP", interp),
                                                       fragment_shader=FRAGMENT_GLSL.replace("INTERP", interp))
        self._fbo = None
        self._size = None
        self._max = int(info["GL_MAX_RENDERBUFFER_SIZE"])
        self._gl_disable = _gl_disable_function()

    def info(self) -> dict:
        return {**self._strings, "features": sorted(MODERNGL_FEATURES),
                "notes": "moderngl EGL standalone core-profile context, GLSL lighting"}

    def _framebuffer(self, width: int, height: int):
        if self._size != (width, height):
            old = self._fbo
            # Make the new framebuffer current before deleting the old one: binding a deleted framebuffer name
            # (which moderngl would restore) is GL_INVALID_OPERATION in a core profile.
            self._fbo = self._ctx.framebuffer(color_attachments=[self._ctx.renderbuffer((width, height), 4)],
                                              depth_attachment=self._ctx.depth_renderbuffer((width, height)))
            self._fbo.use()
            if old is not None:
                for attachment in (*old.color_attachments, old.depth_attachment):
                    attachment.release()
                old.release()
            self._size = (width, height)
        return self._fbo

    def render(self, scene: Scene, out: np.ndarray | None = None) -> np.ndarray:
        """Draw and read the pixels into `out` ((H, W, 4) uint8; None: a new array), which is returned."""
        missing = sorted({"wide_lines"} & _features(scene))
        if missing:
            raise BackendError(f"moderngl (core profile) cannot draw {', '.join(missing)} (scene {scene.id})")
        if max(scene.width, scene.height) > self._max:
            raise BackendError(f"scene is {scene.width}x{scene.height}; GL_MAX_RENDERBUFFER_SIZE is {self._max}")
        mgl, ctx = self._mgl, self._ctx
        fbo = self._framebuffer(scene.width, scene.height)
        fbo.use()
        fbo.viewport = (0, 0, scene.width, scene.height)
        # GL 4.6 17.3.10: dithering is on by default; no conformance comparison wants it.
        if self._gl_disable is not None:
            self._gl_disable(GL_DITHER)
            self._gl_disable(GL_MULTISAMPLE)
        ctx.disable(mgl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.line_width = 1.0
        if scene.depth_test:
            ctx.enable(mgl.DEPTH_TEST)
            ctx.depth_func = _DEPTH_FUNCS[scene.depth_func]
        else:
            ctx.disable(mgl.DEPTH_TEST)
        if scene.blend == "additive":
            ctx.enable(mgl.BLEND)
            ctx.blend_equation = mgl.FUNC_ADD
            ctx.blend_func = (mgl.ONE, mgl.ONE)
        else:
            ctx.disable(mgl.BLEND)
        fbo.clear(*scene.clear_color, depth=scene.clear_depth)
        program = self._programs["flat" if scene.shade_model == "flat" else "smooth"]
        uniforms = {"u_projection": np.asarray(scene.projection), "u_modelview": np.asarray(scene.modelview),
                    **lighting_uniforms(scene)}
        for name, value in uniforms.items():
            _set_uniform(program, name, value)
        for draw in scene.draws:
            self._draw(program, draw)
        ctx.finish()
        error = ctx.error
        if error != "GL_NO_ERROR":
            raise BackendError(f"{error} after drawing scene {scene.id}")
        image = np.empty((scene.height, scene.width, 4), np.uint8) if out is None else out
        fbo.read_into(image, components=4, alignment=1)  # bottom row first, as glReadPixels
        return image

    def _draw(self, program, draw) -> None:
        positions, colors, normals = draw_arrays(draw)
        n = len(positions)
        data = np.empty((n, 11), np.float32)  # interleaved "4f 4f 3f", filled column block by column block
        data[:, :4] = positions
        data[:, 4:8] = (1.0, 1.0, 1.0, 1.0) if colors is None else colors
        data[:, 8:] = (0.0, 0.0, 1.0) if normals is None else normals
        vbo = self._ctx.buffer(data)
        vao = self._ctx.vertex_array(program, [(vbo, "4f 4f 3f", "in_position", "in_color", "in_normal")])
        try:
            vao.render(getattr(self._mgl, _MODES[draw.mode]), vertices=n)
        finally:
            vao.release()
            vbo.release()

    def close(self) -> None:
        self._ctx.release()


# moderngl's names for glDepthFunc's comparisons
_DEPTH_FUNCS = {"never": "0", "less": "<", "equal": "==", "lequal": "<=", "greater": ">", "notequal": "!=",
                "gequal": ">=", "always": "1"}


def _features(scene: Scene) -> frozenset[str]:
    from ..scene.features import scene_features
    return scene_features(scene)


def _set_uniform(program, name: str, value) -> None:
    """Write a uniform if the linker kept it (unused uniforms are removed); matrices go column-major."""
    if name not in program:
        return
    uniform = program[name]
    if isinstance(value, (bool, np.bool_)) or name in ("u_mode", "u_num_lights", "u_color_material_mode"):
        uniform.value = int(value)
        return
    array = np.asarray(value)
    if name in ("u_projection", "u_modelview", "u_normal_matrix"):
        uniform.write(column_major(array))
        return
    if uniform.array_length > 1 and len(array) < uniform.array_length:
        # Unused trailing lights are zero; the shader reads only the first u_num_lights.
        array = np.concatenate([array, np.zeros((uniform.array_length - len(array),) + array.shape[1:], array.dtype)])
    uniform.write(np.ascontiguousarray(array, dtype=np.int32 if array.dtype == np.bool_ else np.float32).tobytes())


def _gl_disable_function():
    """glDisable of the current context through eglGetProcAddress (moderngl exposes no GL_DITHER switch)."""
    path = ctypes.util.find_library("EGL")
    if path is None:
        return None
    egl = ctypes.CDLL(path)
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = egl.eglGetProcAddress(b"glDisable")
    if not address:
        return None
    return ctypes.CFUNCTYPE(None, ctypes.c_uint)(address)
