"""A standalone C program that reproduces one result on a Mesa driver, for an upstream bug report.

The program makes an OSMesa or EGL (surfaceless, framebuffer object) compatibility context, sets every piece of
state the scene controls exactly as the osmesa and egl backends do (backends/fixed_function.py, in the same order),
draws the scene with glDrawArrays from client arrays, reads the framebuffer back and prints the pixels around the
finding: one line per row, top row first, each pixel RGBA in hex. It needs only the C library, libGL/libEGL or
libOSMesa; the OSMesa entry points are declared here, so the libosmesa6-dev header is not needed."""

from __future__ import annotations

import numpy as np

from ..scene import Scene

APIS = ("osmesa", "egl")
RADIUS = 3  # the printed neighbourhood: (2 * RADIUS + 1) pixels a side
MODES = {"lines": "GL_LINES", "line_strip": "GL_LINE_STRIP", "line_loop": "GL_LINE_LOOP",
         "triangles": "GL_TRIANGLES", "triangle_strip": "GL_TRIANGLE_STRIP", "triangle_fan": "GL_TRIANGLE_FAN"}
FACES = {"front": "GL_FRONT", "back": "GL_BACK", "front_and_back": "GL_FRONT_AND_BACK"}
COLOR_MATERIAL_MODES = {"emission": "GL_EMISSION", "ambient": "GL_AMBIENT", "diffuse": "GL_DIFFUSE",
                        "specular": "GL_SPECULAR", "ambient_and_diffuse": "GL_AMBIENT_AND_DIFFUSE"}
FIXED_CAPS_OFF = ("GL_DITHER", "GL_MULTISAMPLE", "GL_SCISSOR_TEST", "GL_STENCIL_TEST", "GL_ALPHA_TEST",
                  "GL_CULL_FACE", "GL_LINE_SMOOTH", "GL_POLYGON_SMOOTH", "GL_LINE_STIPPLE", "GL_POLYGON_STIPPLE",
                  "GL_POLYGON_OFFSET_FILL", "GL_FOG", "GL_TEXTURE_2D", "GL_COLOR_LOGIC_OP", "GL_COLOR_SUM",
                  "GL_SAMPLE_ALPHA_TO_COVERAGE")


class ReproError(ValueError):
    """A scene or backend a repro program cannot be written for; the message says why."""


def repro_target(backend: str) -> tuple[str, str]:
    """(api, Gallium driver) of a Mesa backend name: osmesa-softpipe -> ("osmesa", "softpipe")."""
    api, _, driver = backend.partition("-")
    if api not in APIS or driver not in ("llvmpipe", "softpipe"):
        raise ReproError(f"backend {backend!r}: repro programs draw with Mesa's fixed-function pipeline; allowed: "
                         "osmesa-llvmpipe, osmesa-softpipe, egl-llvmpipe, egl-softpipe")
    return api, driver


def _f(v) -> str:
    text = f"{float(np.float32(v)):.9g}"
    return text + ("f" if any(c in text for c in ".e") else ".0f")


def _floats(values) -> str:
    return ", ".join(_f(v) for v in np.asarray(values, dtype=np.float64).ravel())


def _matrix(name: str, matrix) -> str:
    """A static column-major matrix for glLoadMatrixf (our matrices are rows: M @ column vector)."""
    return f"static const GLfloat {name}[16] = {{{_floats(np.asarray(matrix, dtype=np.float64).T)}}};"


def _state(scene: Scene) -> list[str]:
    lines = [f"    glDisable({cap});" for cap in FIXED_CAPS_OFF]
    lines += ["    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);", "    glFrontFace(GL_CCW);",
              "    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);", "    glDepthMask(GL_TRUE);",
              "    glDepthRange(0.0, 1.0);", "    glPixelStorei(GL_PACK_ALIGNMENT, 1);",
              f"    glViewport(0, 0, {scene.width}, {scene.height});",
              f"    glShadeModel({'GL_FLAT' if scene.shade_model == 'flat' else 'GL_SMOOTH'});",
              f"    glLineWidth({_f(scene.line_width if scene.line_width > 0 else 1.0)});"]
    if scene.blend == "additive":
        lines += ["    glEnable(GL_BLEND);", "    glBlendEquation(GL_FUNC_ADD);", "    glBlendFunc(GL_ONE, GL_ONE);"]
    else:
        lines.append("    glDisable(GL_BLEND);")
    if scene.depth_test:
        lines += ["    glEnable(GL_DEPTH_TEST);", "    glDepthFunc(GL_LESS);"]
    else:
        lines.append("    glDisable(GL_DEPTH_TEST);")
    lines += [f"    glClearColor({_floats(scene.clear_color)});", "    glClearDepth(1.0);",
              "    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);",
              "    glMatrixMode(GL_PROJECTION);", "    glLoadMatrixf(projection);", "    glMatrixMode(GL_MODELVIEW);"]
    return lines


def _v(values) -> str:
    return f"(const GLfloat[]){{{_floats(values)}}}"


def _lighting(scene: Scene) -> list[str]:
    """GL 2.1 section 2.14, in the order of backends/fixed_function.py _set_lighting."""
    lines = ["    glDisable(GL_COLOR_MATERIAL);"] + [f"    glDisable(GL_LIGHT{i});" for i in range(8)]
    lighting = scene.lighting
    if lighting is None:
        return lines + ["    glDisable(GL_LIGHTING);", "    glDisable(GL_NORMALIZE);",
                        "    glDisable(GL_RESCALE_NORMAL);"]
    lines.append("    glEnable(GL_LIGHTING);")
    for light in lighting.lights:
        gl = f"GL_LIGHT{light.index}"
        lines += [f"    glLightfv({gl}, GL_AMBIENT, {_v(light.ambient)});",
                  f"    glLightfv({gl}, GL_DIFFUSE, {_v(light.diffuse)});",
                  f"    glLightfv({gl}, GL_SPECULAR, {_v(light.specular)});",
                  f"    glLightf({gl}, GL_SPOT_EXPONENT, {_f(light.spot_exponent)});",
                  f"    glLightf({gl}, GL_SPOT_CUTOFF, {_f(light.spot_cutoff)});",
                  f"    glLightf({gl}, GL_CONSTANT_ATTENUATION, {_f(light.constant_attenuation)});",
                  f"    glLightf({gl}, GL_LINEAR_ATTENUATION, {_f(light.linear_attenuation)});",
                  f"    glLightf({gl}, GL_QUADRATIC_ATTENUATION, {_f(light.quadratic_attenuation)});",
                  "    /* position and spot direction are transformed by the modelview current now (2.14.2) */",
                  f"    glLoadMatrixf({_v(np.asarray(light.modelview, dtype=np.float64).T)});",
                  f"    glLightfv({gl}, GL_POSITION, {_v(light.position)});",
                  f"    glLightfv({gl}, GL_SPOT_DIRECTION, {_v(light.spot_direction)});"]
        if light.enabled:
            lines.append(f"    glEnable({gl});")
    for face, m in (("GL_FRONT", lighting.front_material), ("GL_BACK", lighting.back_material)):
        lines += [f"    glMaterialfv({face}, GL_AMBIENT, {_v(m.ambient)});",
                  f"    glMaterialfv({face}, GL_DIFFUSE, {_v(m.diffuse)});",
                  f"    glMaterialfv({face}, GL_SPECULAR, {_v(m.specular)});",
                  f"    glMaterialfv({face}, GL_EMISSION, {_v(m.emission)});",
                  f"    glMaterialf({face}, GL_SHININESS, {_f(m.shininess)});"]
    control = "GL_SEPARATE_SPECULAR_COLOR" if lighting.color_control == "separate_specular_color" else "GL_SINGLE_COLOR"
    lines += [f"    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, {_v(lighting.model_ambient)});",
              f"    glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, {int(lighting.local_viewer)});",
              f"    glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, {int(lighting.two_side)});",
              f"    glLightModeli(GL_LIGHT_MODEL_COLOR_CONTROL, {control});",
              f"    gl{'Enable' if lighting.normalize else 'Disable'}(GL_NORMALIZE);",
              f"    gl{'Enable' if lighting.rescale_normal else 'Disable'}(GL_RESCALE_NORMAL);"]
    cm = lighting.color_material
    if cm is not None:
        lines += ["    glColor4f(1.0f, 1.0f, 1.0f, 1.0f);  /* enabling COLOR_MATERIAL copies the current colour */",
                  f"    glColorMaterial({FACES[cm.face]}, {COLOR_MATERIAL_MODES[cm.mode]});",
                  "    glEnable(GL_COLOR_MATERIAL);"]
    return lines


def _draws(scene: Scene) -> tuple[list[str], list[str]]:
    """Static vertex arrays, and one glDrawArrays per draw (absent attributes: the current value, GL 2.1 2.7)."""
    data, calls = [], []
    for k, draw in enumerate(scene.draws):
        n = len(draw.positions)
        data.append(f"static const GLfloat positions{k}[{4 * n}] = {{{_floats(draw.positions)}}};")
        calls += ["    glEnableClientState(GL_VERTEX_ARRAY);", f"    glVertexPointer(4, GL_FLOAT, 0, positions{k});"]
        if draw.colors is not None:
            data.append(f"static const GLfloat colors{k}[{4 * n}] = {{{_floats(draw.colors)}}};")
            calls += ["    glEnableClientState(GL_COLOR_ARRAY);", f"    glColorPointer(4, GL_FLOAT, 0, colors{k});"]
        else:
            calls += ["    glDisableClientState(GL_COLOR_ARRAY);", "    glColor4f(1.0f, 1.0f, 1.0f, 1.0f);"]
        if draw.normals is not None:
            data.append(f"static const GLfloat normals{k}[{3 * n}] = {{{_floats(draw.normals)}}};")
            calls += ["    glEnableClientState(GL_NORMAL_ARRAY);", f"    glNormalPointer(GL_FLOAT, 0, normals{k});"]
        else:
            calls += ["    glDisableClientState(GL_NORMAL_ARRAY);", "    glNormal3f(0.0f, 0.0f, 1.0f);"]
        calls += [f"    glDrawArrays({MODES[draw.mode]}, 0, {n});", "    glDisableClientState(GL_VERTEX_ARRAY);",
                  "    glDisableClientState(GL_COLOR_ARRAY);", "    glDisableClientState(GL_NORMAL_ARRAY);",
                  "    glColor4f(1.0f, 1.0f, 1.0f, 1.0f);  /* the colour array leaves it undefined (2.8) */"]
    return data, calls


OSMESA_CONTEXT = """/* OSMesa entry points (libOSMesa), declared here: the header is in libosmesa6-dev */
typedef struct osmesa_context *OSMesaContext;
OSMesaContext OSMesaCreateContextExt(GLenum format, GLint depthBits, GLint stencilBits, GLint accumBits,
                                     OSMesaContext sharelist);
GLboolean OSMesaMakeCurrent(OSMesaContext ctx, void *buffer, GLenum type, GLsizei width, GLsizei height);
void OSMesaDestroyContext(OSMesaContext ctx);

static void *color_buffer;

static int make_context(int width, int height)
{
    OSMesaContext ctx = OSMesaCreateContextExt(GL_RGBA, 24, 0, 0, NULL);  /* OSMESA_RGBA == GL_RGBA */
    if (!ctx) { fprintf(stderr, "OSMesaCreateContextExt failed\\n"); return 0; }
    color_buffer = malloc((size_t)width * height * 4);
    if (!OSMesaMakeCurrent(ctx, color_buffer, GL_UNSIGNED_BYTE, width, height)) {
        fprintf(stderr, "OSMesaMakeCurrent failed\\n");
        return 0;
    }
    return 1;
}
"""

EGL_CONTEXT = """#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glext.h>

/* EGL_MESA_platform_surfaceless display, a compatibility context current with no surface, an RGBA8 + depth24
 * framebuffer object to draw into */
static int make_context(int width, int height)
{
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    EGLDisplay dpy = get_display ? get_display(0x31DD /* EGL_PLATFORM_SURFACELESS_MESA */, EGL_DEFAULT_DISPLAY, NULL)
                                 : EGL_NO_DISPLAY;
    EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_NONE}, n = 0;
    EGLConfig config;
    EGLContext ctx;
    GLuint fbo, rb[2];
    if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, NULL, NULL)) { fprintf(stderr, "no EGL display\\n"); return 0; }
    eglBindAPI(EGL_OPENGL_API);
    if (!eglChooseConfig(dpy, attribs, &config, 1, &n) || n < 1) { fprintf(stderr, "no EGL config\\n"); return 0; }
    ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, NULL);
    if (ctx == EGL_NO_CONTEXT || !eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
        fprintf(stderr, "eglCreateContext / eglMakeCurrent failed\\n");
        return 0;
    }
    PFNGLGENFRAMEBUFFERSPROC gen_fb = (PFNGLGENFRAMEBUFFERSPROC)eglGetProcAddress("glGenFramebuffers");
    PFNGLBINDFRAMEBUFFERPROC bind_fb = (PFNGLBINDFRAMEBUFFERPROC)eglGetProcAddress("glBindFramebuffer");
    PFNGLGENRENDERBUFFERSPROC gen_rb = (PFNGLGENRENDERBUFFERSPROC)eglGetProcAddress("glGenRenderbuffers");
    PFNGLBINDRENDERBUFFERPROC bind_rb = (PFNGLBINDRENDERBUFFERPROC)eglGetProcAddress("glBindRenderbuffer");
    PFNGLRENDERBUFFERSTORAGEPROC storage = (PFNGLRENDERBUFFERSTORAGEPROC)eglGetProcAddress("glRenderbufferStorage");
    PFNGLFRAMEBUFFERRENDERBUFFERPROC attach =
        (PFNGLFRAMEBUFFERRENDERBUFFERPROC)eglGetProcAddress("glFramebufferRenderbuffer");
    gen_fb(1, &fbo);
    bind_fb(GL_FRAMEBUFFER, fbo);
    gen_rb(2, rb);
    bind_rb(GL_RENDERBUFFER, rb[0]);
    storage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    attach(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
    bind_rb(GL_RENDERBUFFER, rb[1]);
    storage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    attach(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
    glDrawBuffer(GL_COLOR_ATTACHMENT0);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    return 1;
}
"""

MAIN = """int main(void)
{
    const int width = %(width)d, height = %(height)d, x0 = %(x0)d, x1 = %(x1)d, y0 = %(y0)d, y1 = %(y1)d;
    unsigned char *pixels = malloc((size_t)width * height * 4);
    GLenum error;
    int x, y;
    setenv("GALLIUM_DRIVER", "%(driver)s", 0);  /* glconform's %(backend)s backend */
    if (!pixels || !make_context(width, height)) return 2;
    printf("GL_VENDOR: %%s\\nGL_RENDERER: %%s\\nGL_VERSION: %%s\\n", (const char *)glGetString(GL_VENDOR),
           (const char *)glGetString(GL_RENDERER), (const char *)glGetString(GL_VERSION));
    draw();
    glFinish();
    glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, pixels);
    while ((error = glGetError()) != GL_NO_ERROR) printf("glGetError: 0x%%04x\\n", error);
    printf("pixels x %%d..%%d, y %%d..%%d (window coordinates, origin lower left), top row first, RGBA hex:\\n",
           x0, x1, y0, y1);
    for (y = y1; y >= y0; y--) {
        printf("y=%%-5d", y);
        for (x = x0; x <= x1; x++) {
            const unsigned char *p = pixels + 4 * ((size_t)y * width + x);
            printf(" %%02x%%02x%%02x%%02x", p[0], p[1], p[2], p[3]);
        }
        printf("\\n");
    }
    return 0;
}
"""


def neighbourhood(scene: Scene, x: int, y: int, radius: int = RADIUS) -> tuple[int, int, int, int]:
    """The window the program prints, (x0, x1, y0, y1) inclusive, clipped to the framebuffer."""
    return (max(0, x - radius), min(scene.width - 1, x + radius), max(0, y - radius), min(scene.height - 1, y + radius))


def repro_program(scene: Scene, backend: str, x: int, y: int, radius: int = RADIUS, note: str = "") -> str:
    """The C source that draws `scene` as glconform's `backend` does and prints the pixels around (x, y)."""
    api, driver = repro_target(backend)
    if scene.lighting is not None and (scene.lighting.stage != "vertex" or scene.lighting.specular_model != "blinn"):
        raise ReproError(f"scene {scene.id}: per-fragment or Phong lighting needs shaders; the fixed-function "
                         "pipeline cannot draw it")
    x0, x1, y0, y1 = neighbourhood(scene, x, y, radius)
    data, calls = _draws(scene)
    link = "-lOSMesa" if api == "osmesa" else "-lEGL -lGL"
    comment = [f"/* glconform repro: scene {scene.id} ({scene.width}x{scene.height}) as the {backend} backend "
               "draws it.",
               f" * Build: gcc -o repro repro.c {link}    Run: ./repro",
               " * Prints GL's strings, any GL error and the pixels around the finding. */"]
    if note:
        comment.insert(1, " * " + note.replace("*/", "* /"))
    body = "\n".join(_state(scene) + _lighting(scene) + ["    glLoadMatrixf(modelview);"] + calls)
    parts = ["\n".join(comment), "#define _POSIX_C_SOURCE 200112L", "#include <stdio.h>", "#include <stdlib.h>",
             "#include <GL/gl.h>", "", OSMESA_CONTEXT if api == "osmesa" else EGL_CONTEXT,
             _matrix("projection", scene.projection), _matrix("modelview", scene.modelview), *data, "",
             "static void draw(void)\n{\n" + body + "\n}\n",
             MAIN % {"width": scene.width, "height": scene.height, "x0": x0, "x1": x1, "y0": y0, "y1": y1,
                     "driver": driver, "backend": backend}]
    return "\n".join(parts)


def parse_pixels(output: str) -> dict[tuple[int, int], tuple[int, int, int, int]]:
    """The printed neighbourhood of a repro program's output: (x, y) -> RGBA."""
    header = next(line for line in output.splitlines() if line.startswith("pixels x "))
    xs = header.split()[2]
    x0 = int(xs.split("..")[0])
    out = {}
    for line in output.splitlines():
        if line.startswith("y="):
            words = line[2:].split()
            y = int(words[0])
            for k, word in enumerate(words[1:]):
                out[(x0 + k, y)] = tuple(int(word[i:i + 2], 16) for i in (0, 2, 4, 6))
    return out


def load_scene_arg(scene: str) -> Scene:
    """A scene file, or the id of a scene of the suite's families."""
    from pathlib import Path

    from ..scene import load_scene
    from ..scene.families import all_scenes
    if Path(scene).is_file():
        try:
            return load_scene(scene)
        except ValueError as e:
            raise ReproError(f"{scene}: {e}") from None
    for s in all_scenes():
        if s.id == scene:
            return s
    raise ReproError(f"{scene}: neither a scene file nor the id of a suite scene")


def worst_pixel(scene: Scene, backend: str) -> tuple[int, int]:
    """Render the scene with the backend and the reference and compare: the verdict's worst pixel (else the
    first finding's first pixel, else the centre)."""
    from ..backends.base import check_image
    from ..backends.registry import open_backend
    from ..compare import compare
    from ..reference import render
    from ..run import OpenedBackend, detect_tie_rule, reference_bits
    opened = open_backend(backend)
    try:
        info = opened.describe()
        bits = reference_bits(info)
        rule = detect_tie_rule(OpenedBackend(info.name, opened, info))
        actual = check_image(opened.render(scene), scene, opened.name)
    finally:
        opened.close()
    verdict = compare(scene, render(scene, bits, rule), actual, None, bits, flip="never").verdict
    if verdict.worst is not None:
        return verdict.worst.x, verdict.worst.y
    for f in verdict.findings:
        if f.pixels:
            return f.pixels[0]
    return scene.width // 2, scene.height // 2


def write_repro(scene_arg: str, backend: str, out: str | None = None, at: str | None = None) -> str:
    """`glconform repro`: the program's source, written to `out` (then its path is returned) or returned."""
    scene = load_scene_arg(scene_arg)
    repro_target(backend)
    if at:
        try:
            x, y = (int(v) for v in at.split(","))
        except ValueError:
            raise ReproError(f"--at {at!r}: expected X,Y (window coordinates, origin lower left)") from None
    else:
        x, y = worst_pixel(scene, backend)
    source = repro_program(scene, backend, x, y)
    if out is None:
        return source
    from pathlib import Path
    Path(out).write_text(source, encoding="utf-8")
    return out
