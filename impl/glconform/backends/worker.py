"""Process isolation for GL backends: one spawned worker process per backend, reused across scenes.

Why a process: PyOpenGL chooses its platform (osmesa, egl, ...) once per process from PYOPENGL_PLATFORM, Mesa picks
its driver from GALLIUM_DRIVER, and a driver can crash or hang. The worker sets those variables before anything
imports PyOpenGL, builds the backend's renderer there, and answers one scene at a time. A crash (any signal), a hang
past the per-scene timeout, or an exception in the worker becomes a BackendError for that scene whose message names
the exit signal, the traceback and the tail of the worker's stderr; the next scene starts a fresh worker.

The child side knows nothing of this module's parent half: a renderer is any object made by a factory named
"package.module:callable" (called with the spec's JSON options) that has
    info() -> dict                 vendor, renderer, version, subpixel_bits, features (list), notes
    render(scene[, out]) -> array  (H, W, 4) uint8, row 0 = bottom; a render that takes `out` draws into that
                                   (H, W, 4) uint8 view of the shared block and returns it
    close() -> None
Transport (bench/bench_transport.py measures it against the render time): a shared-memory block, owned by the
parent (SharedBlocks), holds the image first and the scene's vertex data after it. The parent copies each draw's
float64 arrays (made once per Draw: backends.packed, no per-vertex Python) into the block and pipes the rest of the
scene with the arrays' places; the renderer reads them as views of the block (no copy) and writes the image straight
into its region, so only the image's size crosses the pipe back, and the caller gets the image as a view of the
block: the pixels are never copied. The block goes back to the parent's pool when the image does. A renderer in the
worker therefore sees each draw's positions, colors and normals as read-only (N, 4), (N, 4) and (N, 3) float64
arrays (colors and normals may be None; backends.packed.draw_arrays reads both kinds of draw), valid while it
renders, the rest of the Scene unchanged.
"""

from __future__ import annotations

import ctypes
import faulthandler
import importlib
import inspect
import json
import multiprocessing
import os
import platform
import signal
import sys
import tempfile
import time
import traceback
import weakref
from dataclasses import dataclass, field
from multiprocessing import shared_memory

import numpy as np

from ..scene import Scene
from ..scene.fields import replace_checked_fields
from .base import BackendError, BackendInfo, check_image, missing_features
from .packed import pack_draws, unpack_draws, write_payload

STDERR_TAIL_BYTES = 4000
# glibc's mallopt parameters (malloc.h) and the values its own dynamic thresholds reach at most on 64-bit
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD_BYTES, TRIM_THRESHOLD_BYTES = 32 << 20, 64 << 20
LENT_BLOCKS_MAX = 4  # images a caller holds as views of their block at once; past this an image is a copy
FREE_BLOCKS_MAX = 2  # blocks kept mapped, unused, for the next scenes


@dataclass(frozen=True)
class WorkerSpec:
    """What to run in the worker: the renderer factory, its options and the environment it needs."""

    name: str
    renderer: str  # "package.module:callable", imported in the child after `env` is set
    options: dict = field(default_factory=dict)  # JSON-able keyword arguments of the factory
    env: dict = field(default_factory=dict)  # set before the renderer module is imported
    kind: str = "gl"
    scene_timeout: float = 120.0  # seconds one scene may take (softpipe on an 8192^2 viewport is slow)
    start_timeout: float = 60.0  # seconds for the worker to start and create its context


def pack_scene(scene: Scene) -> tuple[Scene, list, list[np.ndarray], int]:
    """(the scene without its draws, the draws' layout, their float64 arrays, the arrays' bytes): backends.packed."""
    return (replace_checked_fields(scene, draws=()), *pack_draws(scene.draws))


def unpack_scene(bare: Scene, layout: list, buffer, offset: int = 0) -> Scene:
    """The worker's side of pack_scene: PackedDraws whose arrays are views of the payload at `offset` in `buffer`."""
    return replace_checked_fields(bare, draws=unpack_draws(layout, buffer, offset))


def image_bytes(scene: Scene) -> int:
    """The size of the block's image region, which the vertex data follows (64-byte aligned)."""
    return -(-scene.width * scene.height * 4 // 64) * 64


class SharedBlocks:
    """The parent's shared-memory blocks, one per render in flight or image held.

    A render takes a free block that is large enough (or a new one); the worker draws the image into it, and the
    caller gets the image as a view of the block (lend). The block is free again once that image and every view of
    it are gone (weakref.finalize), so its pages stay mapped and warm for the next scene and no image is ever
    overwritten while someone holds it. A caller that keeps many images would hold as many blocks (and file
    descriptors): past LENT_BLOCKS_MAX at once, an image is a copy and its block is free at once."""

    def __init__(self):
        self._blocks: dict[str, shared_memory.SharedMemory] = {}  # every block made here and not yet retired
        self._free: list[shared_memory.SharedMemory] = []
        self._lent = 0
        self._closed = False
        self.made = 0  # blocks made so far, for tests

    def names(self) -> tuple[str, ...]:
        """The blocks that exist: the worker keeps these attached and lets go of the others."""
        return tuple(self._blocks)

    def take(self, size: int) -> shared_memory.SharedMemory:
        """A block of at least `size` bytes that nothing else uses."""
        _close_unmapped()
        fits = [block for block in self._free if block.size >= size]
        if fits:
            block = min(fits, key=lambda b: b.size)
            self._free.remove(block)
            return block
        if len(self._free) >= FREE_BLOCKS_MAX:  # all too small for this scene: make room for one that fits
            self._forget(min(self._free, key=lambda b: b.size)).close()
        block = shared_memory.SharedMemory(create=True, size=max(size, 1))
        self._blocks[block.name] = block
        self.made += 1
        return block

    def lend(self, shape: tuple, block: shared_memory.SharedMemory) -> np.ndarray:
        """The image at the block's start as the caller's: a view of the block, or past LENT_BLOCKS_MAX a copy."""
        view = np.ndarray(shape, np.uint8, buffer=block.buf)
        if self._lent >= LENT_BLOCKS_MAX:
            image = view.copy()
            del view
            self.give_back(block)
            return image
        self._lent += 1
        weakref.finalize(view, self._returned, block).atexit = False
        return view

    def give_back(self, block: shared_memory.SharedMemory) -> None:
        """A block nothing refers to any more: free for the next render."""
        self._release(block, unmap_now=True)

    def _returned(self, block: shared_memory.SharedMemory) -> None:
        # called while the image is being freed, before it lets go of the block's memory: the block can be drawn
        # into again from now on, but unmapped only once the image is gone (_close_unmapped)
        self._lent -= 1
        self._release(block, unmap_now=False)

    def _release(self, block: shared_memory.SharedMemory, unmap_now: bool) -> None:
        """Free `block`; the block a closed pool or one free too many retires is unmapped now or, where an image
        may still be going, by _close_unmapped later."""
        retired = block if self._closed else None
        if retired is None:
            self._free.append(block)
            if len(self._free) > FREE_BLOCKS_MAX:
                retired = min(self._free, key=lambda b: b.size)
        if retired is not None:
            self._forget(retired)
            if unmap_now:
                retired.close()
            else:
                _UNMAPPED.append(retired)

    def _forget(self, block: shared_memory.SharedMemory) -> shared_memory.SharedMemory:
        """Take the block out of the pool and remove its name (its memory stays until it is closed)."""
        if block in self._free:
            self._free.remove(block)
        if self._blocks.pop(block.name, None) is not None:
            block.unlink()
        return block

    def close(self) -> None:
        """Unmap the free blocks; a lent one is unmapped once its image is gone."""
        self._closed = True
        for block in list(self._free):
            self._forget(block).close()
        for block in list(self._blocks.values()):
            self._forget(block)
        _close_unmapped()


_UNMAPPED: list[shared_memory.SharedMemory] = []  # blocks whose image has just gone, unmapped at the next chance


def _close_unmapped() -> None:
    # never while an array views the block: numpy keeps a reference to the buffer's owner, not an export, so an
    # unmapped block would fault under its image
    while _UNMAPPED:
        _UNMAPPED.pop().close()


class WorkerBackend:
    """The parent-side half: implements the Backend protocol by talking to the worker process."""

    def __init__(self, spec: WorkerSpec):
        self.spec = spec
        self.name = spec.name
        self._ctx = multiprocessing.get_context("spawn")
        self._proc = None
        self._conn = None
        self._stderr_path: str | None = None
        self._info: BackendInfo | None = None
        self._blocks = SharedBlocks()  # vertices there, the image back
        self.starts = 0  # worker processes started so far
        self.last_render_seconds = float("nan")  # the renderer's own time on the last scene, inside the worker

    @property
    def restarts(self) -> int:
        """Workers started after the first (after a crash, hang or close), for reports and tests."""
        return max(self.starts - 1, 0)

    # -- Backend protocol ------------------------------------------------------------------------------------------

    def describe(self) -> BackendInfo:
        """GL strings and features as the worker's context reports them (cached; starts the worker once)."""
        if self._info is None:
            self._start()
        return self._info

    def render(self, scene: Scene) -> np.ndarray:
        info = self.describe()
        missing = missing_features(info, scene)
        if missing:  # the caller should have skipped the scene; never draw it some other way
            raise BackendError(f"{self.name} does not support {', '.join(missing)} (scene {scene.id})")
        if not self._alive():
            self._start()
        mark = self._stderr_size()
        bare, layout, arrays, size = pack_scene(scene)
        vertices_at = image_bytes(scene)
        block = self._blocks.take(vertices_at + size)
        try:
            write_payload(arrays, block.buf, vertices_at)
            width, height = self._render_in(scene, (bare, layout, block.name, vertices_at, self._blocks.names()),
                                            mark)
        except BaseException:
            self._blocks.give_back(block)  # the worker is done with it: it answered, or it was killed
            raise
        return check_image(self._blocks.lend((height, width, 4), block), scene, self.name)

    def _render_in(self, scene: Scene, request: tuple, mark: int) -> tuple[int, int]:
        """Send the render request and wait for the worker's answer: the image's (width, height)."""
        try:
            self._conn.send(("render", *request))
        except (BrokenPipeError, OSError) as e:
            self._fail(f"could not send scene {scene.id} to the worker: {e}", mark)
        if not self._conn.poll(self.spec.scene_timeout):
            self._kill()
            raise BackendError(f"{self.name}: scene {scene.id} did not finish within {self.spec.scene_timeout:g} s; "
                               f"worker killed and restarted for the next scene{self._tail(mark)}")
        reply = self._receive(f"rendering scene {scene.id}", mark)
        if reply[0] == "error":
            raise BackendError(f"{self.name}: scene {scene.id}: {reply[1]}{self._tail(mark)}")
        _, width, height, self.last_render_seconds = reply
        return width, height

    def close(self) -> None:
        if self._conn is not None and self._alive():
            try:
                self._conn.send(("close",))
                self._proc.join(5.0)
            except (BrokenPipeError, OSError):
                pass
        self._kill()
        self._blocks.close()  # images still lent keep their blocks until they go
        self._blocks = SharedBlocks()  # a render after close() starts a new worker and a new pool
        if self._stderr_path is not None:
            try:
                os.unlink(self._stderr_path)
            except OSError:
                pass
            self._stderr_path = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # -- process management ----------------------------------------------------------------------------------------

    def _alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive()

    def _start(self) -> None:
        self._kill()
        self.starts += 1
        if self._stderr_path is None:
            fd, self._stderr_path = tempfile.mkstemp(prefix=f"glconform-{self.name.replace('/', '_')}-",
                                                     suffix=".stderr")
            os.close(fd)
        else:
            open(self._stderr_path, "wb").close()  # a new worker starts a new log: it must not grow for ever
        mark = 0
        parent_conn, child_conn = self._ctx.Pipe(duplex=True)
        spec = {"name": self.spec.name, "renderer": self.spec.renderer, "options": self.spec.options,
                "env": self.spec.env}
        proc = self._ctx.Process(target=child_main, args=(child_conn, json.dumps(spec), self._stderr_path),
                                 name=f"glconform-{self.name}", daemon=True)
        _start_process(proc, self.name)
        child_conn.close()  # so that the worker's death reads as EOF here
        self._proc, self._conn = proc, parent_conn
        if not parent_conn.poll(self.spec.start_timeout):
            self._kill()
            raise BackendError(f"{self.name}: worker did not start within {self.spec.start_timeout:g} s"
                               f"{self._tail(mark)}")
        reply = self._receive("starting", mark)
        if reply[0] == "error":
            self._kill()
            raise BackendError(f"{self.name}: worker could not start: {reply[1]}{self._tail(mark)}")
        info = dict(reply[1])
        info.update(name=self.name, kind=self.spec.kind)
        self._info = BackendInfo.from_dict(info)

    def _receive(self, doing: str, mark: int):
        try:
            return self._conn.recv()
        except (EOFError, OSError, ConnectionError):
            self._fail(f"worker died while {doing}", mark)

    def _fail(self, what: str, mark: int):
        self._proc.join(5.0)
        code = self._proc.exitcode
        self._kill()
        raise BackendError(f"{self.name}: {what} ({describe_exit(code)}); restarted for the next scene"
                           f"{self._tail(mark)}")

    def _kill(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join(5.0)
            self._proc = None

    def _stderr_size(self) -> int:
        try:
            return os.path.getsize(self._stderr_path) if self._stderr_path else 0
        except OSError:
            return 0

    def _tail(self, mark: int) -> str:
        """What the worker wrote to stderr since `mark` (last STDERR_TAIL_BYTES), as a message suffix."""
        if not self._stderr_path:
            return ""
        try:
            with open(self._stderr_path, "rb") as f:
                f.seek(max(mark, self._stderr_size() - STDERR_TAIL_BYTES))
                text = f.read().decode("utf-8", "replace").strip()
        except OSError:
            return ""
        return f"\n--- worker stderr (tail) ---\n{text}" if text else ""


def describe_exit(code: int | None) -> str:
    """multiprocessing's exit code in words: a negative code is the signal that ended the process."""
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def call_in_worker(target: str, env: dict, timeout: float = 60.0, **kwargs):
    """Call "package.module:function"(**kwargs) once in a fresh spawned process with `env` set first, and return
    its JSON-able result. For probes (e.g. which EGL devices exist) that must not touch this process's PyOpenGL."""
    ctx = multiprocessing.get_context("spawn")
    fd, stderr_path = tempfile.mkstemp(prefix="glconform-probe-", suffix=".stderr")
    os.close(fd)
    parent_conn, child_conn = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_call_child, args=(child_conn, target, json.dumps(env), json.dumps(kwargs), stderr_path),
                       name=f"glconform-probe-{target}", daemon=True)
    try:
        _start_process(proc, target)
        child_conn.close()
        if not parent_conn.poll(timeout):
            raise BackendError(f"{target} did not answer within {timeout:g} s")
        try:
            status, value = parent_conn.recv()
        except (EOFError, OSError):
            proc.join(5.0)
            raise BackendError(f"{target} died ({describe_exit(proc.exitcode)})") from None
        if status == "error":
            raise BackendError(f"{target}: {value}")
        return json.loads(value)
    except BackendError as e:
        with open(stderr_path, "rb") as f:
            tail = f.read()[-STDERR_TAIL_BYTES:].decode("utf-8", "replace").strip()
        raise BackendError(f"{e}\n--- worker stderr (tail) ---\n{tail}" if tail else str(e)) from None
    finally:
        parent_conn.close()
        child_conn.close()
        if proc.pid is not None:
            if proc.is_alive():
                proc.kill()
            proc.join(5.0)
        os.unlink(stderr_path)


def _start_process(proc, who: str) -> None:
    try:
        proc.start()
    except RuntimeError as e:
        # The spawn start method re-imports the main module in the child; a script without the
        # `if __name__ == "__main__":` guard would start workers from inside that import.
        raise BackendError(f"{who}: cannot start a worker process while the main module is being imported; "
                           "guard the script's top level with `if __name__ == \"__main__\":` "
                           f"({str(e).strip().splitlines()[0]})") from None


def _call_child(conn, target: str, env_json: str, kwargs_json: str, stderr_path: str) -> None:
    fd = os.open(stderr_path, os.O_WRONLY | os.O_APPEND)
    os.dup2(fd, 2)
    os.close(fd)
    faulthandler.enable()
    os.environ.update(json.loads(env_json))
    try:
        module_name, _, attr = target.partition(":")
        result = getattr(importlib.import_module(module_name), attr)(**json.loads(kwargs_json))
        conn.send(("ok", json.dumps(result)))
    except BaseException as e:  # noqa: BLE001
        conn.send(("error", _exception_text(e)))


# -- the child ---------------------------------------------------------------------------------------------------------

def child_main(conn, spec_json: str, stderr_path: str) -> None:
    """Entry point of the worker process (spawn start method: a fresh interpreter)."""
    spec = json.loads(spec_json)
    keep_heap_memory()
    # Driver messages go to file descriptor 2 directly: capture them at the descriptor, not only sys.stderr.
    fd = os.open(stderr_path, os.O_WRONLY | os.O_APPEND)
    os.dup2(fd, 2)
    os.close(fd)
    faulthandler.enable()  # a segfault or abort prints the Python stack to the captured stderr
    platform = spec["env"].get("PYOPENGL_PLATFORM")
    if platform and "OpenGL" in sys.modules and os.environ.get("PYOPENGL_PLATFORM") != platform:
        conn.send(("error", f"PyOpenGL was imported before PYOPENGL_PLATFORM={platform} could be set "
                            f"(imported by the main module {sys.modules['__main__'].__file__!r}?)"))
        return
    os.environ.update(spec["env"])
    try:
        module_name, _, attr = spec["renderer"].partition(":")
        factory = getattr(importlib.import_module(module_name), attr)
        renderer = factory(**spec["options"])
        info = dict(renderer.info())
        info["features"] = sorted(info.get("features", ()))
    except BaseException as e:  # noqa: BLE001 - every failure must reach the parent as text
        conn.send(("error", _exception_text(e)))
        return
    conn.send(("ready", info))
    takes_out = _takes_out(renderer)
    blocks: dict[str, shared_memory.SharedMemory] = {}  # the parent's blocks, each attached once
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            break  # the parent went away
        if request[0] == "close":
            break
        try:
            _, bare, layout, name, vertices_at, live = request
            for gone in [n for n in blocks if n not in live]:
                _detach(blocks.pop(gone))
            if name not in blocks:
                blocks[name] = shared_memory.SharedMemory(name=name)
            block = blocks[name]
            reply = _render_into(renderer, takes_out, unpack_scene(bare, layout, block.buf, vertices_at), block)
        except BaseException as e:  # noqa: BLE001
            reply = ("error", _exception_text(e))
        conn.send(reply)
    for block in blocks.values():
        _detach(block)
    try:
        renderer.close()
    except Exception:
        pass


def keep_heap_memory() -> None:
    """Serve the worker's large allocations from the heap and keep freed heap memory (glibc only; elsewhere a no-op).

    glibc serves a request above its mmap threshold (128 KiB at first) with a fresh mapping, zero-filled page by
    page on first touch and unmapped when freed, and raises the threshold only when such a block is freed. A
    process that renders into its own arrays soon frees a 4 MiB image and raises it; the worker renders into the
    shared block and never does, so every scene's float32 vertex copies and the driver's per-draw buffers came from
    fresh pages: 230-460 page faults per 1024^2 x 10k llvmpipe scene, a tenth or more of its render time. Fixed
    thresholds as high as glibc's dynamic ones can go give the worker the allocator a long-lived process has."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return
    mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
    mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)


def _render_into(renderer, takes_out: bool, scene: Scene, block: shared_memory.SharedMemory) -> tuple:
    """Render into the block's image region; the reply carries only the image's size and the render time."""
    out = np.ndarray((scene.height, scene.width, 4), np.uint8, buffer=block.buf)
    start = time.perf_counter()
    image = renderer.render(scene, out=out) if takes_out else renderer.render(scene)
    seconds = time.perf_counter() - start
    if image is out:
        return ("image", scene.width, scene.height, seconds)
    image = np.asarray(image, dtype=np.uint8)
    if image.ndim != 3 or image.shape[2] != 4:
        raise BackendError(f"renderer returned shape {image.shape}; expected (height, width, 4)")
    if image.shape[:2] != out.shape[:2]:
        raise BackendError(f"renderer returned {image.shape[1]}x{image.shape[0]} pixels for a "
                           f"{scene.width}x{scene.height} scene")
    np.copyto(out, image)
    return ("image", scene.width, scene.height, seconds)


def _takes_out(renderer) -> bool:
    """Whether the renderer's render accepts `out` (a subclass may override render without it)."""
    try:
        return "out" in inspect.signature(renderer.render).parameters
    except (TypeError, ValueError):
        return False


def _detach(block: shared_memory.SharedMemory | None) -> None:
    if block is None:
        return
    try:
        block.close()
    except BufferError:  # a renderer kept a view of the old block: its mapping goes when the view does
        pass


def _exception_text(e: BaseException) -> str:
    """The exception on one line, then its traceback (the first line is what reports show)."""
    return f"{type(e).__name__}: {e}\n{''.join(traceback.format_exception(e)).rstrip()}"
