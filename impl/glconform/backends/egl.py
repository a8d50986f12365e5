"""EGL backends: a headless desktop-GL compatibility context per EGL device, through PyOpenGL (PYOPENGL_PLATFORM=egl).

Devices come from EGL_EXT_device_enumeration (eglQueryDevicesEXT + eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT)),
so the same code drives Mesa's software device here and a vendor's GPU (NVIDIA, ...) where one is present; without
device enumeration it falls back to Mesa's surfaceless platform. There is no window and no pbuffer: the context is
made current with EGL_NO_SURFACE (EGL_KHR_surfaceless_context) and draws into a framebuffer object (RGBA8 colour +
24-bit depth renderbuffers). Drawing is the shared fixed-function code of fixed_function.py.

Backend names say the device: the renderer for Mesa's software drivers (egl-llvmpipe), else the GL vendor
(egl-nvidia, egl-amd, egl-intel); a second device with the same name gets -1, -2, ...
"""

from __future__ import annotations

import ctypes
import ctypes.util
import re
from dataclasses import dataclass

from .base import BackendError, BackendUnavailable
from .fixed_function import FIXED_FUNCTION_FEATURES, draw_scene, gl_alpha_bits, gl_strings
from .worker import WorkerBackend, WorkerSpec, call_in_worker

INSTALL = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
EGL_PLATFORM_SURFACELESS_MESA = 0x31DD  # EGL_MESA_platform_surfaceless (not in PyOpenGL's tables)
# Mesa's software device renders with llvmpipe unless told otherwise; pin it so the name is stable.
WORKER_ENV = {"PYOPENGL_PLATFORM": "egl", "GALLIUM_DRIVER": "llvmpipe"}
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "lavapipe", "zink")
VENDOR_ALIASES = {"ati": "amd", "advanced": "amd", "nvidia": "nvidia", "intel": "intel"}


@dataclass(frozen=True)
class EGLDevice:
    """One usable EGL display: how to open it again in a worker, and what it reported."""

    name: str  # the backend name without "egl-"
    platform: str  # "device" or "surfaceless"
    index: int  # position in eglQueryDevicesEXT's list (0 for surfaceless)
    vendor: str
    renderer: str
    version: str


def egl_library() -> str | None:
    return ctypes.util.find_library("EGL")


def device_slug(vendor: str, renderer: str) -> str:
    """The short device name a backend is called after: 'llvmpipe', 'nvidia', 'amd', ..."""
    first = re.split(r"[^a-z0-9]+", renderer.lower().strip()) or [""]
    if first[0] in SOFTWARE_RENDERERS:
        return first[0]
    word = (re.split(r"[^a-z0-9]+", vendor.lower().strip()) or ["gpu"])[0] or "gpu"
    return VENDOR_ALIASES.get(word, word)


def probe_devices(timeout: float = 60.0) -> list[EGLDevice]:
    """Enumerate EGL devices in a spawned worker (never in this process: PyOpenGL's platform is process-global)."""
    if egl_library() is None:
        raise BackendUnavailable("libEGL is not installed", INSTALL)
    found = call_in_worker("glconform.backends.egl:list_devices", WORKER_ENV, timeout=timeout)
    return [EGLDevice(**d) for d in found]


def egl_backend(device: EGLDevice, scene_timeout: float = 120.0) -> WorkerBackend:
    return WorkerBackend(WorkerSpec(
        name=f"egl-{device.name}", renderer="glconform.backends.egl:EGLRenderer",
        options={"platform": device.platform, "index": device.index, "expect": device.name},
        env=WORKER_ENV, scene_timeout=scene_timeout))


# -- worker side ---------------------------------------------------------------------------------------------------

def list_devices() -> list[dict]:
    """Worker-side probe: open a context on every EGL device (or the surfaceless display) and name it."""
    displays = [("device", i) for i in range(_device_count())] or [("surfaceless", 0)]
    found, names, errors = [], {}, []
    for platform, index in displays:
        try:
            ctx = _EGLContext(platform, index)
        except BackendError as e:
            errors.append(f"{platform} {index}: {e}")
            continue
        strings = gl_strings()
        ctx.close()
        slug = device_slug(strings["vendor"], strings["renderer"])
        count = names.get(slug, 0)
        names[slug] = count + 1
        found.append({"name": slug if count == 0 else f"{slug}-{count}", "platform": platform, "index": index,
                      "vendor": strings["vendor"], "renderer": strings["renderer"], "version": strings["version"]})
    if not found and displays[0][0] == "device":
        try:  # devices listed but none opened: Mesa's surfaceless platform may still work
            ctx = _EGLContext("surfaceless", 0)
            strings = gl_strings()
            ctx.close()
            found.append({"name": device_slug(strings["vendor"], strings["renderer"]), "platform": "surfaceless",
                          "index": 0, "vendor": strings["vendor"], "renderer": strings["renderer"],
                          "version": strings["version"]})
        except BackendError as e:
            errors.append(f"surfaceless: {e}")
    if not found:
        raise BackendError("no EGL display gave a desktop GL context: " + "; ".join(errors))
    return found


def _device_count() -> int:
    from OpenGL import EGL
    from OpenGL.EGL.EXT.device_base import eglQueryDevicesEXT
    client = EGL.eglQueryString(EGL.EGL_NO_DISPLAY, EGL.EGL_EXTENSIONS) or b""
    if b"EGL_EXT_device_enumeration" not in client and b"EGL_EXT_device_base" not in client:
        return 0
    count = EGL.EGLint()
    if not eglQueryDevicesEXT(0, None, ctypes.byref(count)):
        return 0
    return count.value


class _EGLContext:
    """A desktop-GL context made current without a surface on one EGL display."""

    def __init__(self, platform: str, index: int):
        from OpenGL import EGL
        from OpenGL.EGL.EXT.platform_base import eglGetPlatformDisplayEXT
        from OpenGL.raw.EGL.EXT.platform_device import EGL_PLATFORM_DEVICE_EXT
        self._EGL = EGL
        if platform == "device":
            from OpenGL.EGL.EXT.device_base import eglQueryDevicesEXT
            count = EGL.EGLint()
            eglQueryDevicesEXT(0, None, ctypes.byref(count))
            if index >= count.value:
                raise BackendError(f"EGL device {index} is gone (there are {count.value})")
            devices = (EGL.EGLDeviceEXT * count.value)()
            eglQueryDevicesEXT(count.value, devices, ctypes.byref(count))
            self.display = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[index], None)
        elif platform == "surfaceless":
            self.display = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL.EGL_DEFAULT_DISPLAY, None)
        else:
            raise BackendError(f"unknown EGL platform {platform!r}; allowed: device, surfaceless")
        if not self.display:
            raise BackendError(f"eglGetPlatformDisplayEXT gave no display for {platform} {index}")
        major, minor = EGL.EGLint(), EGL.EGLint()
        try:
            if not EGL.eglInitialize(self.display, ctypes.byref(major), ctypes.byref(minor)):
                raise BackendError("eglInitialize failed")
            extensions = (EGL.eglQueryString(self.display, EGL.EGL_EXTENSIONS) or b"").decode()
            if "EGL_KHR_surfaceless_context" not in extensions:
                raise BackendError("the display lacks EGL_KHR_surfaceless_context")
            if not EGL.eglBindAPI(EGL.EGL_OPENGL_API):
                raise BackendError("eglBindAPI(EGL_OPENGL_API) failed: no desktop OpenGL on this display")
            config = EGL.EGLConfig()
            n = EGL.EGLint()
            attribs = (EGL.EGLint * 5)(EGL.EGL_RENDERABLE_TYPE, EGL.EGL_OPENGL_BIT, EGL.EGL_SURFACE_TYPE,
                                       EGL.EGL_PBUFFER_BIT, EGL.EGL_NONE)
            if not EGL.eglChooseConfig(self.display, attribs, ctypes.byref(config), 1, ctypes.byref(n)) or n.value < 1:
                raise BackendError("no EGL config with EGL_OPENGL_BIT")
            # No attributes: GL 1.0 requested, which drivers answer with their newest compatibility profile.
            self.context = EGL.eglCreateContext(self.display, config, EGL.EGL_NO_CONTEXT, None)
            if not self.context:
                raise BackendError("eglCreateContext failed")
            if not EGL.eglMakeCurrent(self.display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, self.context):
                raise BackendError("eglMakeCurrent without a surface failed")
        except BackendError:
            EGL.eglTerminate(self.display)
            raise
        except Exception as e:  # PyOpenGL raises EGLError for EGL's error codes
            EGL.eglTerminate(self.display)
            raise BackendError(f"{type(e).__name__}: {e}") from None

    def close(self) -> None:
        EGL = self._EGL
        EGL.eglMakeCurrent(self.display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT)
        EGL.eglDestroyContext(self.display, self.context)
        EGL.eglTerminate(self.display)


class EGLRenderer:
    """Worker-side renderer: an EGL context and a framebuffer object resized to each scene."""

    def __init__(self, platform: str, index: int, expect: str):
        from OpenGL import GL
        self._GL = GL
        self._ctx = _EGLContext(platform, index)
        self._strings = gl_strings()
        got = device_slug(self._strings["vendor"], self._strings["renderer"])
        if not expect.startswith(got):
            raise BackendError(f"EGL {platform} {index} is now {self._strings['renderer']!r}, not {expect}")
        if "core" in self._strings["version"].lower():
            raise BackendError(f"EGL gave a core profile ({self._strings['version']}); fixed function needs "
                               "a compatibility context")
        self._fbo = GL.glGenFramebuffers(1)
        self._color, self._depth = GL.glGenRenderbuffers(2)
        self._size = None
        self._max = int(GL.glGetIntegerv(GL.GL_MAX_RENDERBUFFER_SIZE))
        self._resize(1, 1)  # the framebuffer object every scene draws into: its alpha bits
        self._strings["alpha_bits"] = gl_alpha_bits()

    def _resize(self, width: int, height: int) -> None:
        GL = self._GL
        if self._size == (width, height):
            return
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self._fbo)
        for rb, fmt, attachment in ((self._color, GL.GL_RGBA8, GL.GL_COLOR_ATTACHMENT0),
                                    (self._depth, GL.GL_DEPTH_COMPONENT24, GL.GL_DEPTH_ATTACHMENT)):
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, rb)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, fmt, width, height)
            GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, attachment, GL.GL_RENDERBUFFER, rb)
        status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
        if status != GL.GL_FRAMEBUFFER_COMPLETE:
            raise BackendError(f"framebuffer of {width}x{height} incomplete (status 0x{int(status):04x})")
        GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT0)
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
        self._size = (width, height)

    def info(self) -> dict:
        return {**self._strings, "features": sorted(FIXED_FUNCTION_FEATURES),
                "notes": "EGL surfaceless compatibility context, framebuffer object, fixed-function pipeline"}

    def render(self, scene, out=None):
        """Draw and read the pixels into `out` ((H, W, 4) uint8; None: a new array), which is returned."""
        if max(scene.width, scene.height) > self._max:
            raise BackendError(f"scene is {scene.width}x{scene.height}; GL_MAX_RENDERBUFFER_SIZE is {self._max}")
        self._resize(scene.width, scene.height)
        return draw_scene(scene, out)

    def close(self) -> None:
        if self._ctx is not None:
            self._ctx.close()
            self._ctx = None
