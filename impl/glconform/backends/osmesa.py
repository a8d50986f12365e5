"""OSMesa backends: Mesa's off-screen compatibility context through PyOpenGL (PYOPENGL_PLATFORM=osmesa).

One backend per Gallium driver (GALLIUM_DRIVER=llvmpipe | softpipe), each in its own worker process. The colour
buffer is client memory (RGBA, unsigned byte, Y up) that OSMesa renders into; draw_scene reads it with glReadPixels.
"""

from __future__ import annotations

import ctypes
import ctypes.util

from .base import BackendError, BackendUnavailable
from .fixed_function import FIXED_FUNCTION_FEATURES, draw_scene, gl_alpha_bits, gl_strings
from .worker import WorkerBackend, WorkerSpec

DRIVERS = ("llvmpipe", "softpipe")
INSTALL = "apt-get install libosmesa6 libgl1-mesa-dri"


def osmesa_library() -> str | None:
    return ctypes.util.find_library("OSMesa")


def osmesa_backend(driver: str, scene_timeout: float = 120.0) -> WorkerBackend:
    """The parent-side backend `osmesa-<driver>` (the worker starts on first use)."""
    if driver not in DRIVERS:
        raise ValueError(f"unknown OSMesa driver {driver!r}; allowed: {', '.join(DRIVERS)}")
    if osmesa_library() is None:
        raise BackendUnavailable("libOSMesa is not installed", INSTALL)
    return WorkerBackend(WorkerSpec(
        name=f"osmesa-{driver}", renderer="glconform.backends.osmesa:OSMesaRenderer", options={"driver": driver},
        env={"PYOPENGL_PLATFORM": "osmesa", "GALLIUM_DRIVER": driver}, scene_timeout=scene_timeout))


class OSMesaRenderer:
    """Worker-side renderer: one OSMesa context, its colour buffer resized to each scene."""

    def __init__(self, driver: str):
        from OpenGL import GL, osmesa
        self._GL, self._osmesa = GL, osmesa
        # RGBA, 24-bit depth, no stencil or accumulation buffer; OSMesa's default profile is compatibility.
        self._ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
        if not self._ctx:
            raise BackendError(f"OSMesaCreateContextExt failed (GALLIUM_DRIVER={driver})")
        self._size = None
        self._buffer = None
        self._make_current(1, 1)
        self._strings = {**gl_strings(), "alpha_bits": gl_alpha_bits()}
        if not self._strings["renderer"].startswith(driver):
            # GALLIUM_DRIVER is only a request: never report one driver under another's name.
            raise BackendError(f"asked Mesa for {driver} but got the renderer {self._strings['renderer']!r}")
        self._max = (int(osmesa.OSMesaGetIntegerv(osmesa.OSMESA_MAX_WIDTH)),
                     int(osmesa.OSMesaGetIntegerv(osmesa.OSMESA_MAX_HEIGHT)))

    def _make_current(self, width: int, height: int) -> None:
        if self._size == (width, height):
            return
        buffer = (ctypes.c_ubyte * (width * height * 4))()
        if not self._osmesa.OSMesaMakeCurrent(self._ctx, buffer, self._GL.GL_UNSIGNED_BYTE, width, height):
            raise BackendError(f"OSMesaMakeCurrent failed for a {width}x{height} buffer")
        self._buffer, self._size = buffer, (width, height)  # OSMesa keeps a pointer: keep the buffer alive

    def info(self) -> dict:
        return {**self._strings, "features": sorted(FIXED_FUNCTION_FEATURES),
                "notes": "OSMesa compatibility context, fixed-function pipeline"}

    def render(self, scene, out=None):
        """Draw and read the pixels into `out` ((H, W, 4) uint8; None: a new array), which is returned."""
        if scene.width > self._max[0] or scene.height > self._max[1]:
            raise BackendError(f"scene is {scene.width}x{scene.height}; OSMesa allows at most "
                               f"{self._max[0]}x{self._max[1]}")
        self._make_current(scene.width, scene.height)
        return draw_scene(scene, out)

    def close(self) -> None:
        if self._ctx:
            self._osmesa.OSMesaDestroyContext(self._ctx)
            self._ctx = None
