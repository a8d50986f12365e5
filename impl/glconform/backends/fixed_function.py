"""Draw a Scene with the real fixed-function pipeline of the current GL compatibility context.

Shared by the osmesa and egl backends: each makes a context current with a framebuffer of at least the scene's size
bound for drawing and reading, then calls draw_scene(). Runs only inside a backend worker process: PyOpenGL is
imported lazily so that importing this module (e.g. for FIXED_FUNCTION_FEATURES) never fixes PyOpenGL's platform.

Every piece of state a scene controls is set on every scene (the context is reused across scenes, so nothing may
leak from the previous one); state a scene never changes is reset to the GL default that the reference assumes.
"""

from __future__ import annotations

import numpy as np

from ..scene import Scene
from ..scene.features import FEATURES
from .base import BackendError
from .packed import draw_arrays

# Everything except what only shaders can do (GL 2.1 lights per vertex with Blinn's halfway vector).
FIXED_FUNCTION_FEATURES = frozenset(FEATURES) - {"fragment_lighting", "phong_specular"}

GL_ERROR_NAMES = {0x0500: "GL_INVALID_ENUM", 0x0501: "GL_INVALID_VALUE", 0x0502: "GL_INVALID_OPERATION",
                  0x0503: "GL_STACK_OVERFLOW", 0x0504: "GL_STACK_UNDERFLOW", 0x0505: "GL_OUT_OF_MEMORY",
                  0x0506: "GL_INVALID_FRAMEBUFFER_OPERATION"}


def gl_error_name(code: int) -> str:
    return GL_ERROR_NAMES.get(int(code), f"GL error 0x{int(code):04x}")


def gl_strings() -> dict:
    """The current context's identity as BackendInfo fields (GL_VENDOR, GL_RENDERER, GL_VERSION, GL_SUBPIXEL_BITS)."""
    from OpenGL import GL
    return {"vendor": GL.glGetString(GL.GL_VENDOR).decode(), "renderer": GL.glGetString(GL.GL_RENDERER).decode(),
            "version": GL.glGetString(GL.GL_VERSION).decode(),
            "subpixel_bits": int(GL.glGetIntegerv(GL.GL_SUBPIXEL_BITS))}


def gl_alpha_bits() -> int:
    """GL_ALPHA_BITS of the framebuffer bound for drawing (compatibility contexts)."""
    from OpenGL import GL
    return int(GL.glGetIntegerv(GL.GL_ALPHA_BITS))


def column_major(matrix) -> np.ndarray:
    """glLoadMatrixf takes columns first; our matrices are rows (M @ column vector)."""
    return np.ascontiguousarray(np.asarray(matrix, dtype=np.float32).T)


def draw_scene(scene: Scene, out: np.ndarray | None = None) -> np.ndarray:
    """Render into the bound framebuffer and read it back into `out` (a new array if None): (H, W, 4) uint8, row 0 =
    bottom (glReadPixels order)."""
    from OpenGL import GL
    from OpenGL.error import GLError

    unsupported = _unsupported(scene)
    if unsupported:
        raise BackendError(f"the fixed-function pipeline cannot draw {unsupported} (scene {scene.id})")
    try:
        _set_fixed_state(GL, scene)
        _clear(GL, scene)
        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadMatrixf(column_major(scene.projection))
        GL.glMatrixMode(GL.GL_MODELVIEW)
        _set_lighting(GL, scene)
        GL.glLoadMatrixf(column_major(scene.modelview))
        for draw in scene.draws:
            _draw(GL, draw)
        GL.glFinish()
        image = np.empty((scene.height, scene.width, 4), np.uint8) if out is None else out
        GL.glReadPixels(0, 0, scene.width, scene.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, image)  # no bytes copy
        errors = []
        while (code := GL.glGetError()) != GL.GL_NO_ERROR and len(errors) < 16:
            errors.append(gl_error_name(code))
    except GLError as e:
        # PyOpenGL checks glGetError after each call: the error was raised by that call or was pending before it.
        raise BackendError(f"{gl_error_name(e.err)} reported at {getattr(e.baseOperation, '__name__', e.baseOperation)} "
                           f"(scene {scene.id})") from None
    if errors:
        raise BackendError(f"glGetError after drawing scene {scene.id}: {', '.join(errors)}")
    return image


def _unsupported(scene: Scene) -> str:
    lighting = scene.lighting
    if lighting is not None and lighting.stage != "vertex":
        return "per-fragment lighting (fragment_lighting)"
    if lighting is not None and lighting.specular_model != "blinn":
        return "Phong's reflection-vector specular (phong_specular)"
    return ""


def _set_fixed_state(GL, scene: Scene) -> None:
    """State no scene changes, pinned to the defaults the reference assumes (and dithering off: GL 2.1 4.1.10)."""
    for cap in (GL.GL_DITHER, GL.GL_MULTISAMPLE, GL.GL_SCISSOR_TEST, GL.GL_STENCIL_TEST, GL.GL_ALPHA_TEST,
                GL.GL_CULL_FACE, GL.GL_LINE_SMOOTH, GL.GL_POLYGON_SMOOTH, GL.GL_LINE_STIPPLE, GL.GL_POLYGON_STIPPLE,
                GL.GL_POLYGON_OFFSET_FILL, GL.GL_FOG, GL.GL_TEXTURE_2D, GL.GL_COLOR_LOGIC_OP, GL.GL_COLOR_SUM,
                GL.GL_SAMPLE_ALPHA_TO_COVERAGE):
        GL.glDisable(cap)
    GL.glPolygonMode(GL.GL_FRONT_AND_BACK, GL.GL_FILL)
    GL.glFrontFace(GL.GL_CCW)
    GL.glColorMask(True, True, True, True)
    GL.glDepthMask(True)
    GL.glDepthRange(0.0, 1.0)
    GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
    GL.glViewport(0, 0, scene.width, scene.height)
    GL.glShadeModel(GL.GL_FLAT if scene.shade_model == "flat" else GL.GL_SMOOTH)
    # GL rounds the width itself (GL 2.1 3.4.2); a width of 0 is an error in the API but acts as 1 in our scenes.
    GL.glLineWidth(scene.line_width if scene.line_width > 0 else 1.0)
    if scene.blend == "additive":
        GL.glEnable(GL.GL_BLEND)
        GL.glBlendEquation(GL.GL_FUNC_ADD)
        GL.glBlendFunc(GL.GL_ONE, GL.GL_ONE)
    else:
        GL.glDisable(GL.GL_BLEND)
    if scene.depth_test:
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(getattr(GL, f"GL_{scene.depth_func.upper()}"))
    else:
        GL.glDisable(GL.GL_DEPTH_TEST)


def _clear(GL, scene: Scene) -> None:
    GL.glClearColor(*scene.clear_color)
    GL.glClearDepth(scene.clear_depth)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)


_FACES = {"front": "GL_FRONT", "back": "GL_BACK", "front_and_back": "GL_FRONT_AND_BACK"}
_COLOR_MATERIAL_MODES = {"emission": "GL_EMISSION", "ambient": "GL_AMBIENT", "diffuse": "GL_DIFFUSE",
                         "specular": "GL_SPECULAR", "ambient_and_diffuse": "GL_AMBIENT_AND_DIFFUSE"}


def _set_lighting(GL, scene: Scene) -> None:
    """GL 2.1 section 2.14: lights, materials, light model, colour material, normal rescaling. Leaves MODELVIEW
    current (the caller loads the scene's modelview afterwards)."""
    GL.glDisable(GL.GL_COLOR_MATERIAL)
    for i in range(8):
        GL.glDisable(GL.GL_LIGHT0 + i)
    lighting = scene.lighting
    if lighting is None:
        GL.glDisable(GL.GL_LIGHTING)
        GL.glDisable(GL.GL_NORMALIZE)
        GL.glDisable(GL.GL_RESCALE_NORMAL)
        return
    GL.glEnable(GL.GL_LIGHTING)
    for light in lighting.lights:
        gl_light = GL.GL_LIGHT0 + light.index
        GL.glLightfv(gl_light, GL.GL_AMBIENT, light.ambient)
        GL.glLightfv(gl_light, GL.GL_DIFFUSE, light.diffuse)
        GL.glLightfv(gl_light, GL.GL_SPECULAR, light.specular)
        GL.glLightf(gl_light, GL.GL_SPOT_EXPONENT, light.spot_exponent)
        GL.glLightf(gl_light, GL.GL_SPOT_CUTOFF, light.spot_cutoff)
        GL.glLightf(gl_light, GL.GL_CONSTANT_ATTENUATION, light.constant_attenuation)
        GL.glLightf(gl_light, GL.GL_LINEAR_ATTENUATION, light.linear_attenuation)
        GL.glLightf(gl_light, GL.GL_QUADRATIC_ATTENUATION, light.quadratic_attenuation)
        # Position and spot direction are transformed by the modelview current now (GL 2.1 2.14.2).
        GL.glLoadMatrixf(column_major(light.modelview))
        GL.glLightfv(gl_light, GL.GL_POSITION, light.position)
        GL.glLightfv(gl_light, GL.GL_SPOT_DIRECTION, light.spot_direction)
        if light.enabled:
            GL.glEnable(gl_light)
    for face, material in ((GL.GL_FRONT, lighting.front_material), (GL.GL_BACK, lighting.back_material)):
        GL.glMaterialfv(face, GL.GL_AMBIENT, material.ambient)
        GL.glMaterialfv(face, GL.GL_DIFFUSE, material.diffuse)
        GL.glMaterialfv(face, GL.GL_SPECULAR, material.specular)
        GL.glMaterialfv(face, GL.GL_EMISSION, material.emission)
        GL.glMaterialf(face, GL.GL_SHININESS, material.shininess)
    GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, lighting.model_ambient)
    GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(lighting.local_viewer))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(lighting.two_side))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL,
                     GL.GL_SEPARATE_SPECULAR_COLOR if lighting.color_control == "separate_specular_color"
                     else GL.GL_SINGLE_COLOR)
    for cap, on in ((GL.GL_NORMALIZE, lighting.normalize), (GL.GL_RESCALE_NORMAL, lighting.rescale_normal)):
        (GL.glEnable if on else GL.glDisable)(cap)
    cm = lighting.color_material
    if cm is not None:
        # Enabling COLOR_MATERIAL copies the current colour at once (GL 2.1 2.14.3): make it the default first.
        GL.glColor4f(1.0, 1.0, 1.0, 1.0)
        GL.glColorMaterial(getattr(GL, _FACES[cm.face]), getattr(GL, _COLOR_MATERIAL_MODES[cm.mode]))
        GL.glEnable(GL.GL_COLOR_MATERIAL)


_MODES = {"lines": "GL_LINES", "line_strip": "GL_LINE_STRIP", "line_loop": "GL_LINE_LOOP",
          "triangles": "GL_TRIANGLES", "triangle_strip": "GL_TRIANGLE_STRIP", "triangle_fan": "GL_TRIANGLE_FAN"}


def _draw(GL, draw) -> None:
    """One glDrawArrays with client-side vertex arrays; absent attributes use the current value (GL 2.1 2.7)."""
    # float32 copies of the float64 arrays (the same rounding as from the tuples); these locals keep the client
    # arrays alive until glDrawArrays has read them
    positions, colors, normals = (None if a is None else a.astype(np.float32) for a in draw_arrays(draw))
    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glVertexPointer(4, GL.GL_FLOAT, 0, positions)
    if colors is not None:
        GL.glEnableClientState(GL.GL_COLOR_ARRAY)
        GL.glColorPointer(4, GL.GL_FLOAT, 0, colors)
    else:
        GL.glDisableClientState(GL.GL_COLOR_ARRAY)
        GL.glColor4f(1.0, 1.0, 1.0, 1.0)
    if normals is not None:
        GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
        GL.glNormalPointer(GL.GL_FLOAT, 0, normals)
    else:
        GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
        GL.glNormal3f(0.0, 0.0, 1.0)
    GL.glDrawArrays(getattr(GL, _MODES[draw.mode]), 0, len(positions))
    for state in (GL.GL_VERTEX_ARRAY, GL.GL_COLOR_ARRAY, GL.GL_NORMAL_ARRAY):
        GL.glDisableClientState(state)
    # GL_COLOR_ARRAY leaves the current colour undefined after drawing (GL 2.1 2.8): reset it for the next draw.
    GL.glColor4f(1.0, 1.0, 1.0, 1.0)
