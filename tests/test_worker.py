"""Process isolation of backends: a crash, a hang or an exception in the worker becomes a BackendError for that scene
with the reason in words, and the next scene renders in a fresh worker.

The test renderers below run inside real spawned worker processes (this module is imported there by name);
CrashTestRenderer draws the clear colour with numpy and misbehaves on request (scene id "crash/<how>"), and
AbortingOSMesa is the real OSMesa renderer that aborts on request, to show that a GL worker comes back too.
"""

from __future__ import annotations

import ctypes
import os
import platform
import resource
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from glconform.backends.base import BackendError
from glconform.backends.worker import WorkerBackend, WorkerSpec, call_in_worker, describe_exit
from glconform.scene import Draw, Scene
from glconform.scene.features import FEATURES
from glconform.scene.matrices import pixel_ortho

MARK_AT_IMPORT = os.environ.get("GLCONFORM_TEST_MARK")  # read when the worker imports this module


class CrashTestRenderer:
    def __init__(self, features=None, fail_at_start=False):
        if fail_at_start:
            raise RuntimeError("no context for you")
        self.features = sorted(FEATURES) if features is None else features

    def info(self):
        return {"vendor": "glconform tests", "renderer": "crash-test", "version": "1.0", "subpixel_bits": 8,
                "features": self.features, "notes": f"pid={os.getpid()} mark-at-import={MARK_AT_IMPORT}"}

    def render(self, scene):
        how = scene.id.removeprefix("crash/") if scene.id.startswith("crash/") else ""
        if how == "abort":
            os.write(2, b"driver: about to abort\n")
            os.abort()
        if how == "segv":
            ctypes.string_at(0)  # a real invalid read: SIGSEGV
        if how == "hang":
            time.sleep(3600)
        if how == "raise":
            raise ValueError("renderer failed on purpose")
        if how == "exit":
            os._exit(7)
        if how == "garbage":
            return np.zeros((2, 2, 3), np.uint8)
        image = np.empty((scene.height, scene.width, 4), np.uint8)
        image[...] = np.round(np.asarray(scene.clear_color) * 255)
        return image

    def close(self):
        pass


class AllocatingRenderer(CrashTestRenderer):
    """Reports the page faults of allocating, touching and freeing 4 MiB three times, inside the worker."""

    def info(self):
        faults = []
        for _ in range(3):
            before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            np.ones(4 << 20, np.uint8)  # touched, then freed at once
            faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
        return {**super().info(), "notes": " ".join(map(str, faults))}


def _renderer_path(cls):
    return f"{__name__}:{cls.__name__}"


def _scene(how="", color=(0.2, 0.4, 0.6, 1.0)):
    return Scene(id=f"crash/{how}" if how else "ok", width=8, height=6, clear_color=color,
                 projection=pixel_ortho(8, 6), draws=(Draw("triangles", ((1, 1, 0, 1), (7, 1, 0, 1), (4, 5, 0, 1))),))


@pytest.fixture
def worker():
    backend = WorkerBackend(WorkerSpec(name="crash-test", renderer=_renderer_path(CrashTestRenderer),
                                       env={"GLCONFORM_TEST_MARK": "set-before-import"}, scene_timeout=1.5,
                                       start_timeout=30))
    yield backend
    backend.close()


def _pid(backend):
    return backend.describe().notes.split()[0]


def _assert_renders(backend):
    image = backend.render(_scene(color=(0.2, 0.4, 0.6, 1.0)))
    assert image.shape == (6, 8, 4) and np.all(image == [51, 102, 153, 255])


def test_describe_comes_from_the_worker_and_env_is_set_before_import(worker):
    info = worker.describe()
    assert info.name == "crash-test" and info.kind == "gl" and info.renderer == "crash-test"
    assert info.features == frozenset(FEATURES)
    assert "mark-at-import=set-before-import" in info.notes
    assert _pid(worker) != f"pid={os.getpid()}"
    assert worker.describe() is info  # cached: no second round trip


def test_the_worker_is_reused_across_scenes(worker):
    first = _pid(worker)
    for _ in range(3):
        _assert_renders(worker)
    assert worker.restarts == 0 and _pid(worker) == first


def test_abort_is_an_error_naming_the_signal_and_the_next_scene_renders(worker):
    _assert_renders(worker)
    with pytest.raises(BackendError) as e:
        worker.render(_scene("abort"))
    message = str(e.value)
    assert "SIGABRT" in message and "crash/abort" in message
    assert "driver: about to abort" in message  # the worker's stderr tail
    assert "Fatal Python error: Aborted" in message  # faulthandler's report of where it happened
    _assert_renders(worker)
    assert worker.restarts == 1


def test_segfault_is_an_error_naming_the_signal(worker):
    with pytest.raises(BackendError, match="SIGSEGV") as e:
        worker.render(_scene("segv"))
    assert "Segmentation fault" in str(e.value) and "string_at" in str(e.value)
    _assert_renders(worker)


def test_hang_past_the_timeout_is_an_error_and_the_worker_is_replaced(worker):
    worker.describe()
    start = time.monotonic()
    with pytest.raises(BackendError, match=r"did not finish within 1\.5 s"):
        worker.render(_scene("hang"))
    assert time.monotonic() - start < 10
    _assert_renders(worker)
    assert worker.restarts == 1


def test_exception_is_an_error_with_the_traceback_and_the_worker_survives(worker):
    first = _pid(worker)
    with pytest.raises(BackendError) as e:
        worker.render(_scene("raise"))
    message = str(e.value)
    assert "ValueError: renderer failed on purpose" in message and "Traceback" in message
    _assert_renders(worker)
    assert worker.restarts == 0 and _pid(worker) == first


def test_exit_and_bad_output_are_errors(worker):
    with pytest.raises(BackendError, match="exit status 7"):
        worker.render(_scene("exit"))
    with pytest.raises(BackendError, match=r"shape \(2, 2, 3\)"):
        worker.render(_scene("garbage"))
    _assert_renders(worker)


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's allocator thresholds")
def test_the_worker_reuses_freed_heap_memory_instead_of_faulting_in_fresh_pages():
    # A fresh mapping per large allocation would fault in its 1024 pages every time (the worker renders into the
    # shared block, so glibc never raised its threshold by itself): 230-460 faults per llvmpipe scene, measured.
    with WorkerBackend(WorkerSpec(name="allocating", renderer=_renderer_path(AllocatingRenderer))) as backend:
        first, *again = map(int, backend.describe().notes.split())
    assert first >= 64 and max(again) < first / 8, (first, again)  # the first 4 MiB are new pages, the rest reused


def test_a_renderer_that_cannot_start_is_an_error():
    backend = WorkerBackend(WorkerSpec(name="no-start", renderer=_renderer_path(CrashTestRenderer),
                                       options={"fail_at_start": True}))
    with pytest.raises(BackendError, match="could not start: RuntimeError: no context for you"):
        backend.describe()
    backend.close()


def test_unknown_renderer_module_is_an_error():
    backend = WorkerBackend(WorkerSpec(name="nowhere", renderer="glconform.no_such_module:Renderer"))
    with pytest.raises(BackendError, match="No module named 'glconform.no_such_module'"):
        backend.describe()
    backend.close()


def test_a_scene_needing_a_missing_feature_never_reaches_the_worker():
    backend = WorkerBackend(WorkerSpec(name="no-lines", renderer=_renderer_path(CrashTestRenderer),
                                       options={"features": ["triangles"]}))
    line = Scene(id="crash/abort", width=4, height=4, draws=(Draw("lines", ((0, 0, 0, 1), (1, 1, 0, 1))),))
    try:
        with pytest.raises(BackendError, match="does not support lines"):
            backend.render(line)  # the worker would abort on this id if it ever received it
        assert backend.restarts == 0
    finally:
        backend.close()


def test_describe_exit():
    assert describe_exit(-6) == "killed by signal SIGABRT"
    assert describe_exit(-11) == "killed by signal SIGSEGV"
    assert describe_exit(3) == "exit status 3"


def test_call_in_worker_returns_json_and_reports_failures():
    assert call_in_worker("os:getcwd", {}) == os.getcwd()
    assert call_in_worker(f"{__name__}:environment_value", {"GLCONFORM_TEST_MARK": "probe"},
                          name="GLCONFORM_TEST_MARK") == "probe"
    with pytest.raises(BackendError, match="SIGABRT"):
        call_in_worker("os:abort", {})


def environment_value(name):
    return os.environ.get(name)


# -- a real GL worker crashing and coming back -------------------------------------------------------------------

try:
    from glconform.backends.osmesa import OSMesaRenderer, osmesa_library
except ImportError:  # pragma: no cover - the module is part of the package
    OSMesaRenderer, osmesa_library = object, lambda: None


class AbortingOSMesa(OSMesaRenderer):
    def render(self, scene):
        if scene.id == "crash/abort":
            os.abort()
        if scene.id == "crash/gl-error":
            # Straight into libOSMesa, past PyOpenGL's own error check: 0x1234 is no capability, so GL_INVALID_ENUM
            # stays pending for the drawing code to find.
            ctypes.CDLL(osmesa_library()).glEnable(ctypes.c_uint(0x1234))
        return super().render(scene)


@pytest.mark.skipif(osmesa_library() is None, reason="libOSMesa is not installed (install: apt-get install libosmesa6)")
def test_a_crashed_osmesa_worker_is_restarted_and_a_gl_error_is_reported():
    backend = WorkerBackend(WorkerSpec(name="osmesa-aborting", renderer=_renderer_path(AbortingOSMesa),
                                       options={"driver": "llvmpipe"},
                                       env={"PYOPENGL_PLATFORM": "osmesa", "GALLIUM_DRIVER": "llvmpipe"},
                                       scene_timeout=30))
    triangle = Scene(id="ok", width=16, height=16, projection=pixel_ortho(16, 16),
                     draws=(Draw("triangles", ((1, 1, 0, 1), (15, 1, 0, 1), (8, 15, 0, 1)),
                                 colors=((1.0, 0.5, 0.25, 1.0),) * 3),))
    try:
        assert backend.describe().renderer.startswith("llvmpipe")
        before = backend.render(triangle)
        assert np.all(before[4, 8] == [255, 128, 64, 255])  # an interior pixel, colour rounded by hand
        with pytest.raises(BackendError, match="SIGABRT"):
            backend.render(triangle.replace(id="crash/abort"))
        assert np.array_equal(backend.render(triangle), before)
        assert backend.restarts == 1
        with pytest.raises(BackendError, match=r"crash/gl-error: BackendError: GL_INVALID_ENUM reported at gl\w+ "):
            backend.render(triangle.replace(id="crash/gl-error"))
        assert np.array_equal(backend.render(triangle), before)
        assert backend.restarts == 1  # a GL error is an error result, not a reason to restart
    finally:
        backend.close()


def test_the_parent_process_never_imports_pyopengl(tmp_path):
    """Listing and rendering with GL backends leaves PyOpenGL (whose platform is process-global) out of the parent."""
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import sys
        from glconform.backends.registry import available_backends, format_listing, list_backends, open_backend
        from glconform.scene import Draw, Scene
        if __name__ == "__main__":
            format_listing(list_backends(describe=False))
            names = [e.name for e in available_backends(kinds=("gl",))]
            for name in names:
                b = open_backend(name)
                b.describe()
                b.render(Scene(id="t", width=4, height=4, draws=(Draw("triangles", ((-1, -1), (1, -1), (0, 1))),)))
                b.close()
            print(len(names), "OpenGL" in sys.modules, "moderngl" in sys.modules)
    """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    count, opengl, moderngl = out.stdout.split()
    assert (opengl, moderngl) == ("False", "False"), "the parent imported a GL binding"
    if osmesa_library() is not None:
        assert int(count) >= 2, "osmesa-llvmpipe and osmesa-softpipe should have rendered"
