"""The process adapter: any executable that speaks the glconform adapter protocol (version 4; versions 1 to 3 are
still accepted) is a backend.

The protocol is specified in docs/adapter-protocol.md. In short: the scene goes to the program's stdin as JSON (the
shipped schema; version 3 on: a one-line JSON header without the vertex arrays, then the arrays as little-endian
float64 bytes), one image comes back on stdout (PNG, or raw RGBA8 after a 16-byte `GLCR` header, rows bottom-up);
`PROGRAM --describe` prints what the program is; `PROGRAM --serve` renders many scenes in one process, one request
in, one length-prefixed reply out. Version 4 lets a server that asks for it take the arrays from, and leave the image
in, a shared memory file it inherits (pipes here move a few GB/s, so megabytes of vertices and pixels through them
cost more than a tenth of the render). Every way a program can misbehave becomes a BackendError that quotes its
stderr. Nothing goes through a shell: the command is always an argument list.
"""

from __future__ import annotations

import fcntl
import json
import math
import mmap
import os
import select
import selectors
import signal
import struct
import subprocess
import tempfile
import threading
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..scene import Scene, scene_to_dict
from ..scene.features import FEATURES, IMPLIED_BY_V1
from ..scene.fields import replace_checked_fields
from ..scene.model import MAX_VIEWPORT
from .base import BackendError, BackendInfo, BackendUnavailable, Unsupported, check_image
from .packed import ATTRIBUTES, pack_draws, write_payload

PROTOCOL_VERSION = 4
PROTOCOLS = (1, 2, 3, 4)     # the versions this glconform speaks; a describe without "protocol" is version 1
BINARY_PROTOCOL = 3          # from this version on, requests carry the vertex arrays as binary payload
SHARED_MEMORY_FD = "GLCONFORM_SHARED_MEMORY_FD"  # the environment variable naming the server's descriptor
SHARED_IMAGE_ALIGN = 64      # the image's offset in the shared memory: the payload's end, rounded up to this
PAYLOAD_TYPE = "float64"     # protocol 3: IEEE 754 binary64, little-endian (the Scene's numbers exactly)
SUBPIXEL_FLOAT = "float"     # protocol 2 on: positions are not snapped (BackendInfo.subpixel_bits None)

RAW_MAGIC = b"GLCR"          # raw RGBA8 image: magic, uint32 version, uint32 width, uint32 height (little-endian)
RAW_HEADER = struct.Struct("<4sIII")
RAW_VERSION = 1
ERROR_MAGIC = b"GLCE"        # serve-mode error reply: magic, then a UTF-8 message
SHARED_MAGIC = b"GLCS"       # protocol 4 reply "the image is in the shared memory": GLCR's header, no pixels
UNSUPPORTED_MAGIC = b"GLCU"  # protocol 2 reply "this scene is unsupported": magic, then the UTF-8 reason (a skip)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
REPLY_LENGTH = struct.Struct("<Q")  # serve-mode reply prefix: payload length, uint64 little-endian

DEFAULT_TIMEOUT_S = 30.0
DESCRIBE_TIMEOUT_S = 10.0
STDERR_KEEP = 64 * 1024      # bytes of a server's stderr kept in memory
STDERR_TAIL_LINES = 20
STDERR_TAIL_CHARS = 2000

DESCRIBE_FIELDS_V1 = ("protocol", "name", "vendor", "renderer", "version", "subpixel_bits", "features", "serve",
                      "notes")
DESCRIBE_FIELDS_V2 = DESCRIBE_FIELDS_V1 + ("alpha_bits",)
DESCRIBE_FIELDS_V4 = DESCRIBE_FIELDS_V2 + ("shared_memory",)  # version 4: a server may ask for shared memory
DESCRIBE_FIELDS = {1: DESCRIBE_FIELDS_V1, 2: DESCRIBE_FIELDS_V2, 3: DESCRIBE_FIELDS_V2,  # version 3 changed requests
                   4: DESCRIBE_FIELDS_V4}
PIPE_BYTES = 1 << 20         # a server's pipes are enlarged to this (Linux's default limit): fewer wake-ups per image


def stderr_tail(data: bytes) -> str:
    """The last lines of a program's stderr, for error messages."""
    text = data.decode("utf-8", errors="replace").rstrip()
    if not text:
        return "stderr: (empty)"
    lines = text.splitlines()[-STDERR_TAIL_LINES:]
    tail = "\n".join(lines)[-STDERR_TAIL_CHARS:]
    return "stderr (last lines):\n" + "\n".join("  | " + line for line in tail.splitlines())


def exit_reason(returncode: int) -> str:
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = "unknown signal"
        return f"was killed by signal {-returncode} ({name})"
    return f"exited with status {returncode}"


def scene_request(scene: Scene) -> bytes:
    """The scene as one line of compact JSON, in canonical form (every vector at full size, every field present):
    a Scene is validated and normalized when it is made (scene.fields.Validated), so its dict is canonical already."""
    return json.dumps(scene_to_dict(scene), separators=(",", ":"), allow_nan=False).encode("utf-8") + b"\n"


def binary_request(scene: Scene) -> bytes:
    """Protocol 3's request: the scene's JSON without its vertex arrays as one line (each draw's attributes replaced
    by their places in the payload), then the payload: the arrays as little-endian float64 (backends.packed's
    layout, made once per Draw, so no per-vertex Python here)."""
    layout, arrays, size = pack_draws(scene.draws)
    return b"".join([_binary_header(scene, layout, size), *(a.astype("<f8", copy=False).data for a in arrays)])


def _binary_header(scene: Scene, layout: list, size: int, shared: dict | None = None) -> bytes:
    """The header line of a binary request (pack_draws' layout and payload size); shared: protocol 4's
    shared_memory field, when the payload is in the shared memory instead of after the line."""
    header = scene_to_dict(replace_checked_fields(scene, draws=()))
    header["draws"] = [{"mode": mode, "count": count, **{
        name: None if place is None else {"offset": place[0], "type": PAYLOAD_TYPE, "components": place[1]}
        for (name, _), place in zip(ATTRIBUTES, places)}} for mode, count, places in layout]
    header["payload_bytes"] = size
    if shared is not None:
        header["shared_memory"] = shared
    return json.dumps(header, separators=(",", ":"), allow_nan=False).encode("utf-8") + b"\n"


# ---------------------------------------------------------------------------------------------------- images


def _check_png_chunks(data: bytes) -> str | None:
    """Why a PNG byte string is not a complete PNG (None: every chunk is whole, its CRC right, and IEND present)."""
    pos = len(PNG_SIGNATURE)
    while True:
        if pos + 8 > len(data):
            return f"truncated PNG: ends after {len(data)} bytes without an IEND chunk"
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        end = pos + 8 + length + 4
        if end > len(data):
            return (f"truncated PNG: chunk {kind.decode('latin-1')!r} at byte {pos} needs {end} bytes, "
                    f"got {len(data)}")
        crc = struct.unpack(">I", data[end - 4:end])[0]
        if zlib.crc32(data[pos + 4:end - 4]) != crc:
            return f"corrupt PNG: bad CRC in chunk {kind.decode('latin-1')!r} at byte {pos}"
        pos = end
        if kind == b"IEND":
            return None if pos == len(data) else f"{len(data) - pos} bytes after the PNG's IEND chunk"


def _decode_png(data: bytes) -> np.ndarray:
    from ..imagefile import ImageFileError, read_image  # the one place that reads image files and flips rows
    problem = _check_png_chunks(data)
    if problem:
        raise BackendError(problem)
    fd, name = tempfile.mkstemp(suffix=".png", prefix="glconform-exec-")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        image, _ = read_image(name)
    except ImageFileError as e:
        raise BackendError(f"undecodable PNG ({str(e).split(': ', 1)[-1]})") from None
    finally:
        os.unlink(name)
    return image


def _image_header(data, scene: Scene) -> tuple[int, int]:
    """(width, height) of a GLCR or GLCS header (magic, version, width, height), checked against the scene."""
    magic, version, width, height = RAW_HEADER.unpack_from(bytes(data[:RAW_HEADER.size]))
    if version != RAW_VERSION:
        raise BackendError(f"{magic.decode()} image version {version}; this glconform reads version {RAW_VERSION}")
    if (width, height) != (scene.width, scene.height):
        raise BackendError(f"image of {width}x{height}; the scene is {scene.width}x{scene.height}")
    return width, height


def _decode_raw(data: bytes, scene: Scene) -> np.ndarray:
    if len(data) < RAW_HEADER.size:
        raise BackendError(f"truncated GLCR header: {len(data)} of {RAW_HEADER.size} bytes")
    width, height = _image_header(data, scene)
    want = width * height * 4
    got = len(data) - RAW_HEADER.size
    if got < want:
        raise BackendError(f"truncated GLCR image: {got} of {want} pixel bytes ({width}x{height} RGBA8)")
    if got > want:
        raise BackendError(f"{got - want} bytes after the GLCR image's {want} pixel bytes")
    # Rows are bottom-up on the wire, as in glconform's arrays: no flip. A served reply's buffer is ours: no copy.
    image = np.frombuffer(data, np.uint8, want, RAW_HEADER.size).reshape(height, width, 4)
    return image if image.flags.writeable else image.copy()


def _decode_shared(data, scene: Scene, shared: tuple | None) -> np.ndarray:
    """A GLCS reply: the image's pixels are in the shared memory (buffer, offset) the request offered."""
    if shared is None:
        raise BackendError("a GLCS reply (image in shared memory), but this request offered no shared memory")
    if len(data) != RAW_HEADER.size:
        raise BackendError(f"GLCS reply of {len(data)} bytes; expected its {RAW_HEADER.size}-byte header alone")
    width, height = _image_header(data, scene)
    buffer, offset = shared
    # copied out: the next request reuses the memory, and the program could still write to it
    return np.frombuffer(buffer, np.uint8, width * height * 4, offset).reshape(height, width, 4).copy()


def decode_image(data, scene: Scene, who: str, shared: tuple | None = None) -> np.ndarray:
    """Turn a program's output (bytes, or a served reply's uint8 buffer: PNG, GLCR raw image, GLCE error reply or
    GLCU unsupported reply; GLCS, where shared = (buffer, image offset) is the shared memory the request offered)
    into an image of the scene's size; GLCU raises Unsupported (a skip)."""
    if not len(data):
        raise BackendError(f"{who} wrote no image (0 bytes)")
    head = bytes(data[:24])
    if head.startswith(UNSUPPORTED_MAGIC):
        reason = _text(data, len(UNSUPPORTED_MAGIC)) or "(no reason given)"
        raise Unsupported(f"{who}: {reason}")
    if head.startswith(ERROR_MAGIC):
        raise BackendError(f"{who} reported an error: {_text(data, len(ERROR_MAGIC)) or '(no message)'}")
    try:
        if head.startswith(RAW_MAGIC):
            image = _decode_raw(data, scene)
        elif head.startswith(SHARED_MAGIC):
            image = _decode_shared(data, scene, shared)
        elif head.startswith(PNG_SIGNATURE):
            image = _decode_png(bytes(data))
        else:
            raise BackendError(f"not an image: output starts with {head!r} "
                               f"(expected a PNG, a GLCR raw image or a GLCE error reply)")
    except BackendError as e:
        raise BackendError(f"{who}: {e}") from None
    return check_image(image, scene, who)


def _text(data, start: int) -> str:
    return bytes(data[start:]).decode("utf-8", errors="replace").strip()


def max_reply_bytes(scene: Scene) -> int:
    """A bound no honest reply exceeds (raw size, twice over for PNG worst cases, plus slack)."""
    return 2 * scene.width * scene.height * 4 + (1 << 20)


# ---------------------------------------------------------------------------------------------------- processes


def _kill_group(proc: subprocess.Popen) -> None:
    """Kill the program and anything it started (it runs in its own session, so its pid is its group id)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.kill()
    except ProcessLookupError:
        pass


class ProgramTimeout(Exception):
    """A program ran past its time limit and was killed; args[0] is the stderr it wrote until then."""


class ProgramOutputTooLarge(Exception):
    """A program wrote more than its reply can be; it was killed. args: (stderr, limit)."""


DESCRIBE_LIMIT = 1 << 20  # bytes of --describe output read at most


def run_once(argv: list[str], stdin: bytes, timeout: float,
             limit: int | None = None) -> tuple[int, bytes, bytes]:
    """Run a program to completion; returns (returncode, stdout, stderr). Raises ProgramTimeout after killing it,
    ProgramOutputTooLarge (after killing it) once stdout passes `limit` bytes: memory stays bounded whatever the
    program writes (stderr: only the last STDERR_KEEP bytes are kept)."""
    proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    _enlarge_pipes(proc)
    try:
        out, err = _bounded_exchange(proc, stdin, time.monotonic() + timeout, limit)
        return proc.returncode, out, err
    except (ProgramTimeout, ProgramOutputTooLarge):
        _kill_group(proc)
        proc.wait()
        raise
    finally:
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            try:
                stream.close()
            except OSError:
                pass


def _bounded_exchange(proc: subprocess.Popen, data: bytes, deadline: float,
                      limit: int | None) -> tuple[bytes, bytes]:
    """Feed stdin, read stdout (at most `limit` bytes) and the tail of stderr until both close, then wait."""
    out, err = bytearray(), bytearray()
    pending = memoryview(data)
    fds = {proc.stdout.fileno(): out, proc.stderr.fileno(): err}
    stdin = proc.stdin.fileno()
    os.set_blocking(stdin, False)
    with selectors.DefaultSelector() as sel:
        if pending:
            sel.register(stdin, selectors.EVENT_WRITE)
        else:
            proc.stdin.close()
        for fd in fds:
            sel.register(fd, selectors.EVENT_READ)
        while fds:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ProgramTimeout(bytes(err))
            for key, _ in sel.select(left):
                if key.fd == stdin:
                    try:
                        pending = pending[os.write(stdin, pending):]
                    except OSError:  # EPIPE: it stopped reading; what it wrote still counts
                        pending = pending[:0]
                    if not pending:
                        sel.unregister(stdin)
                        proc.stdin.close()
                    continue
                chunk = os.read(key.fd, 1 << 20)
                if not chunk:
                    sel.unregister(key.fd)
                    del fds[key.fd]
                    continue
                buf = fds[key.fd]
                buf += chunk
                if buf is err:
                    del err[:-STDERR_KEEP]
                elif limit is not None and len(out) > limit:
                    raise ProgramOutputTooLarge(bytes(err), limit)
    try:
        proc.wait(max(deadline - time.monotonic(), 0.01))
    except subprocess.TimeoutExpired:
        raise ProgramTimeout(bytes(err)) from None
    return bytes(out), bytes(err)


class _StderrCollector(threading.Thread):
    """Drains a server's stderr so it can never block on a full pipe; keeps the last STDERR_KEEP bytes."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream = stream
        self.lock = threading.Lock()
        self.data = bytearray()
        self.total = 0  # bytes seen so far, to cut out what one request produced

    def run(self):
        fd = self.stream.fileno()
        while True:
            try:
                chunk = os.read(fd, 65536)
            except OSError:
                return
            if not chunk:
                return
            with self.lock:
                self.data += chunk
                self.total += len(chunk)
                del self.data[:-STDERR_KEEP]

    def since(self, mark: int) -> bytes:
        with self.lock:
            keep = self.total - mark
            return bytes(self.data[-keep:]) if keep > 0 else b""


def _enlarge_pipes(proc: subprocess.Popen) -> None:
    """Grow the request and reply pipes from 64 KiB to PIPE_BYTES (Linux; elsewhere, or past the system's limit,
    they stay as they are): a megabyte image then crosses in a few wake-ups of each side instead of dozens."""
    for stream in (proc.stdin, proc.stdout):
        try:
            fcntl.fcntl(stream.fileno(), getattr(fcntl, "F_SETPIPE_SZ"), PIPE_BYTES)
        except (AttributeError, OSError):
            pass


def _available(fd: int) -> int:
    """How many bytes (up to PIPE_BYTES) could be read from `fd` at once without waiting, 0 at end of file: what a
    server wrote past its reply. They are read and dropped, since the server is restarted for them."""
    return len(os.read(fd, PIPE_BYTES)) if select.select([fd], [], [], 0)[0] else 0


class ServerDied(Exception):
    """The server exited, was killed or desynchronized; it must be restarted for the next scene."""

    def __init__(self, reason: str, quit_cleanly: bool = False):
        super().__init__(reason)
        self.quit_cleanly = quit_cleanly  # it exited with status 0 before replying at all


class SharedMemory:
    """Protocol 4's shared memory of one exec backend: an anonymous file (memfd) each of its servers inherits, the
    request's payload at byte 0 and the image after it (at the payload's end rounded up to SHARED_IMAGE_ALIGN). It
    only grows, between requests; the request's shared_memory field gives its size and the image's offset."""

    def __init__(self):
        self.fd = os.memfd_create("glconform-exec", os.MFD_CLOEXEC)  # pass_fds opens it to the server alone
        self.size = 0
        self.buffer: mmap.mmap | None = None

    @staticmethod
    def available() -> bool:
        return hasattr(os, "memfd_create")

    def place(self, payload_bytes: int, image_bytes: int) -> dict:
        """Make room for a request; returns its shared_memory field ({"bytes", "image_offset"})."""
        offset = -(-payload_bytes // SHARED_IMAGE_ALIGN) * SHARED_IMAGE_ALIGN
        if offset + image_bytes > self.size:
            if self.buffer is not None:
                self.buffer.close()
            self.size = offset + image_bytes
            os.ftruncate(self.fd, self.size)
            self.buffer = mmap.mmap(self.fd, self.size)
        return {"bytes": self.size, "image_offset": offset}

    def close(self) -> None:
        if self.buffer is not None:
            self.buffer.close()
        os.close(self.fd)


@dataclass
class _Server:
    """One `PROGRAM --serve` process and the exchange of one request for one reply; shared: the shared memory
    (protocol 4) it inherits, whose descriptor SHARED_MEMORY_FD names in its environment."""

    argv: list[str]
    shared: SharedMemory | None = None
    proc: subprocess.Popen = field(init=False)
    stderr: _StderrCollector = field(init=False)
    exchanges: int = 0  # replies received so far

    def __post_init__(self):
        inherit = {} if self.shared is None else {
            "pass_fds": (self.shared.fd,), "env": {**os.environ, SHARED_MEMORY_FD: str(self.shared.fd)}}
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, start_new_session=True, bufsize=0, **inherit)
        self.stderr = _StderrCollector(self.proc.stderr)
        self.stderr.start()
        os.set_blocking(self.proc.stdin.fileno(), False)
        _enlarge_pipes(self.proc)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def exchange(self, request: bytes, timeout: float, limit: int) -> np.ndarray:
        """Send one request, return the reply payload (uint8). Raises ProgramTimeout or ServerDied(reason). The
        payload is read straight into a new buffer of the announced size, which a raw image then keeps as its
        pixels: no re-copying of a growing buffer, no zero-filling, no copy of the image."""
        deadline = time.monotonic() + timeout
        stdin, stdout = self.proc.stdin.fileno(), self.proc.stdout.fileno()
        pending = memoryview(request)
        head = bytearray()  # the reply's first bytes, until the length prefix is in
        payload: np.ndarray | None = None
        got = 0  # payload bytes received
        with selectors.DefaultSelector() as sel:
            sel.register(stdin, selectors.EVENT_WRITE)
            sel.register(stdout, selectors.EVENT_READ)
            while pending or payload is None or got < len(payload):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ProgramTimeout(b"")
                for key, _ in sel.select(left):
                    if key.fd == stdin:
                        try:
                            pending = pending[os.write(stdin, pending):]
                        except OSError:  # EPIPE: it closed stdin or exited
                            raise self._died("closed its stdin before reading the request", not head) from None
                        if not pending:
                            sel.unregister(stdin)
                        continue
                    if payload is None:
                        chunk = os.read(stdout, PIPE_BYTES)
                        if not chunk:
                            raise self._died(f"closed its stdout after {len(head)} reply bytes", not head)
                        head += chunk
                        if len(head) < REPLY_LENGTH.size:
                            continue
                        payload = self._payload_buffer(head, limit)
                        got = len(head) - REPLY_LENGTH.size
                    else:
                        n = os.readv(stdout, [payload[got:]])
                        if not n:
                            raise self._died(f"closed its stdout after {REPLY_LENGTH.size + got} of "
                                             f"{REPLY_LENGTH.size + len(payload)} reply bytes", False)
                        got += n
                    if got >= len(payload):
                        sel.unregister(stdout)
        self.exchanges += 1
        extra = _available(stdout)
        if extra:
            raise ServerDied(f"wrote {extra} bytes more than its {len(payload)}-byte reply announced")
        return payload

    @staticmethod
    def _payload_buffer(head: bytearray, limit: int) -> np.ndarray:
        """A buffer of the announced length holding the payload bytes that came with the prefix."""
        length = REPLY_LENGTH.unpack_from(head)[0]
        if length > limit:
            raise ServerDied(f"sent a length prefix of {length} bytes, more than any image of this scene "
                             f"({limit}): not a length-prefixed reply (it starts with {bytes(head[:16])!r})")
        early = len(head) - REPLY_LENGTH.size
        if early > length:
            raise ServerDied(f"wrote {early - length} bytes more than its {length}-byte reply announced")
        payload = np.empty(length, np.uint8)
        payload[:early] = np.frombuffer(head, np.uint8, offset=REPLY_LENGTH.size)
        return payload

    def _died(self, what: str, nothing_received: bool) -> ServerDied:
        try:
            rc = self.proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            return ServerDied(what)
        return ServerDied(f"{what}; it {exit_reason(rc)}", quit_cleanly=nothing_received and rc == 0)

    def stop(self, grace: float = 2.0) -> None:
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            _kill_group(self.proc)
            self.proc.wait()
        self.stderr.join(timeout=1)
        self.proc.stdout.close()
        if not self.stderr.is_alive():  # else a descendant still holds the pipe; the daemon thread ends with it
            self.proc.stderr.close()

    def kill(self) -> None:
        _kill_group(self.proc)
        self.stop(grace=1.0)


# ---------------------------------------------------------------------------------------------------- describe


def parse_describe(data: dict, who: str) -> tuple[dict, bool, int, bool]:
    """Validate `--describe` output; returns (BackendInfo fields, serve, protocol, shared_memory). Errors name the
    field and the allowed values."""
    if not isinstance(data, dict):
        raise BackendUnavailable(f"{who} --describe printed {type(data).__name__}; expected a JSON object")
    protocol = data.get("protocol", 1)
    if isinstance(protocol, bool) or protocol not in PROTOCOLS:
        raise BackendUnavailable(f"{who} --describe: protocol {protocol!r}; this glconform speaks "
                                 f"protocol {', '.join(map(str, PROTOCOLS[:-1]))} or {PROTOCOLS[-1]}")
    unknown = sorted(set(data) - set(DESCRIBE_FIELDS[protocol]))
    if unknown:
        raise BackendUnavailable(f"{who} --describe: unknown field(s) {', '.join(unknown)} for protocol {protocol}; "
                                 f"allowed: {', '.join(DESCRIBE_FIELDS[protocol])}")
    info: dict = {}
    for key in ("name", "vendor", "renderer", "version", "notes"):
        if key in data:
            if not isinstance(data[key], str):
                raise BackendUnavailable(f"{who} --describe: field {key} must be a string, got {data[key]!r}")
            info[key] = data[key]
    if "subpixel_bits" in data:
        info["subpixel_bits"] = _subpixel_bits(data["subpixel_bits"], protocol, who)
    if "alpha_bits" in data:
        info["alpha_bits"] = _integer(data["alpha_bits"], "alpha_bits", 0, 16, who)
    if "features" in data:
        features = data["features"]
        if not isinstance(features, list) or not all(isinstance(f, str) for f in features):
            raise BackendUnavailable(f"{who} --describe: field features must be a list of strings, got {features!r}")
        bad = sorted(set(features) - set(FEATURES))
        if bad:
            raise BackendUnavailable(f"{who} --describe: unknown feature(s) {', '.join(bad)}; "
                                     f"allowed: {', '.join(FEATURES)}")
        if protocol == 1:  # version 1 had no words for these: what it declared covered them
            features = features + [f for key in features for f in IMPLIED_BY_V1.get(key, ())]
        info["features"] = frozenset(features)
    flags = []
    for key in ("serve", "shared_memory"):
        flags.append(data.get(key, False))
        if not isinstance(flags[-1], bool):
            raise BackendUnavailable(f"{who} --describe: field {key} must be true or false, got {flags[-1]!r}")
    return info, flags[0], protocol, flags[1]


def _integer(value, name: str, low: int, high: int, who: str, also: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise BackendUnavailable(f"{who} --describe: field {name} must be an integer {low} to {high}{also}, "
                                 f"got {value!r}")
    return value


def _subpixel_bits(value, protocol: int, who: str) -> int | None:
    """Protocol 1: an integer 0-24. Protocol 2 on: 0-16 (GL_SUBPIXEL_BITS), or "float" for unsnapped positions."""
    if protocol == 1:
        return _integer(value, "subpixel_bits", 0, 24, who)
    if value == SUBPIXEL_FLOAT:
        return None
    return _integer(value, "subpixel_bits", 0, 16, who, f' or "{SUBPIXEL_FLOAT}"')


# ---------------------------------------------------------------------------------------------------- backend


class ExecBackend:
    """A backend that runs an external program per the adapter protocol (one process per scene, or a server)."""

    def __init__(self, argv: list[str], *, timeout: float = DEFAULT_TIMEOUT_S,
                 describe_timeout: float = DESCRIBE_TIMEOUT_S, serve: bool | None = None, shared_memory: bool = True):
        """argv: the program and its arguments (no shell). serve: None follows --describe; True/False forces.
        shared_memory: give a server that asks for it (protocol 4) its requests and images through shared memory,
        where this system has memfd_create; False: through its pipes, as version 3 does."""
        if not argv:
            raise BackendUnavailable("exec backend: no program given; expected exec:PATH [ARGS]")
        if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
            raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
        self.argv = list(argv)
        self.timeout = float(timeout)
        self.who = Path(self.argv[0]).name
        self._info, described_serve, self.protocol, asks_shared = self._describe(describe_timeout)
        self.serve = described_serve if serve is None else serve
        self.shared_memory = self.serve and asks_shared and shared_memory and SharedMemory.available()
        self.name = self.who = self._info.name
        self._server: _Server | None = None
        self._shared: SharedMemory | None = None
        self._closed = False

    # -- describe

    def _describe(self, timeout: float) -> tuple[BackendInfo, bool, int, bool]:
        command = self.argv + ["--describe"]
        try:
            rc, out, err = run_once(command, b"", timeout, DESCRIBE_LIMIT)
        except ProgramOutputTooLarge as e:
            raise BackendUnavailable(f"{self.who} --describe printed more than {DESCRIBE_LIMIT} bytes; "
                                     f"{stderr_tail(e.args[0])}") from None
        except FileNotFoundError:
            raise BackendUnavailable(f"exec backend: no such program {self.argv[0]!r}") from None
        except PermissionError:
            raise BackendUnavailable(f"exec backend: {self.argv[0]!r} is not executable",
                                     f"chmod +x {self.argv[0]}") from None
        except OSError as e:
            raise BackendUnavailable(f"exec backend: cannot start {self.argv[0]!r}: {e.strerror}") from None
        except ProgramTimeout as e:
            raise BackendUnavailable(f"{self.who} --describe did not finish within {timeout:g} s; "
                                     f"{stderr_tail(e.args[0] if e.args else b'')}") from None
        fields: dict = {"name": self.who}
        serve, protocol, shared = False, 1, False
        notes = [f"command: {' '.join(self.argv)}"]
        if rc != 0:
            # --describe is optional: without it the program is tried on every feature, one process per scene.
            notes.append(f"--describe {exit_reason(rc)}; defaults used")
        else:
            try:
                data = json.loads(out.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                raise BackendUnavailable(f"{self.who} --describe printed no JSON object ({e}); output starts "
                                         f"with {out[:40]!r}; {stderr_tail(err)}") from None
            described, serve, protocol, shared = parse_describe(data, self.who)
            fields.update(described)
        fields.setdefault("features", frozenset(FEATURES))
        if fields.get("notes"):
            notes.insert(0, fields.pop("notes"))
        fields["notes"] = "; ".join(notes)
        return BackendInfo(kind="exec", **fields), serve, protocol, shared

    def describe(self) -> BackendInfo:
        mode = f"{'serve' if self.serve else 'one process per scene'}, protocol {self.protocol}"
        if self.shared_memory:
            mode += ", shared memory"
        return BackendInfo.from_dict({**self._info.to_dict(), "notes": f"{self._info.notes}; mode: {mode}"})

    # -- render

    def render(self, scene: Scene) -> np.ndarray:
        if self._closed:
            raise BackendError(f"{self.who}: backend is closed")
        if scene.width > MAX_VIEWPORT or scene.height > MAX_VIEWPORT:  # pragma: no cover - the scene model checks
            raise BackendError(f"{self.who}: scene too large")
        if self.serve:
            return self._render_served(scene)
        return self._render_once(scene, self._pipe_request(scene))

    def _pipe_request(self, scene: Scene) -> bytes:
        return binary_request(scene) if self.protocol >= BINARY_PROTOCOL else scene_request(scene)

    def _served_request(self, server: _Server, scene: Scene) -> tuple[bytes, tuple | None]:
        """The request for `server`, and where a GLCS reply's image would lie (None: no shared memory, the
        whole request goes through the pipe)."""
        shared = server.shared
        if shared is None:
            return self._pipe_request(scene), None
        layout, arrays, size = pack_draws(scene.draws)
        try:
            place = shared.place(size, scene.width * scene.height * 4)
        except OSError as e:
            raise BackendError(f"{self.who}: cannot make {size + scene.width * scene.height * 4} bytes of shared "
                               f"memory for scene {scene.id}: {e.strerror or e}") from None
        write_payload(arrays, shared.buffer, 0, np.dtype("<f8"))
        return _binary_header(scene, layout, size, place), (shared.buffer, place["image_offset"])

    def _render_once(self, scene: Scene, request: bytes) -> np.ndarray:
        try:
            rc, out, err = run_once(self.argv, request, self.timeout, max_reply_bytes(scene))
        except ProgramOutputTooLarge as e:
            raise BackendError(f"{self.who} wrote more than {e.args[1]} bytes on stdout for scene {scene.id} "
                               f"(no {scene.width}x{scene.height} image is that large); it was stopped; "
                               f"{stderr_tail(e.args[0])}") from None
        except ProgramTimeout as e:
            raise BackendError(f"{self.who} timed out after {self.timeout:g} s on scene {scene.id}; "
                               f"{stderr_tail(e.args[0] if e.args else b'')}") from None
        except OSError as e:
            raise BackendError(f"{self.who}: cannot start: {e.strerror or e}") from None
        if rc != 0:
            raise BackendError(f"{self.who} {exit_reason(rc)} on scene {scene.id}; {stderr_tail(err)}")
        try:
            return decode_image(out, scene, self.who)
        except BackendError as e:
            raise BackendError(f"{e} (scene {scene.id}); {stderr_tail(err)}") from None

    def _start_server(self) -> _Server:
        if self._server is not None and not self._server.alive():
            self._drop_server(kill=False)  # it exited after its last reply: restart it
        if self._server is None:
            if self.shared_memory and self._shared is None:
                try:
                    self._shared = SharedMemory()
                except OSError:  # memfd refused (a sandbox): the pipes, as protocol 3
                    self.shared_memory = False
            try:
                self._server = _Server(self.argv + ["--serve"], self._shared)
            except OSError as e:
                raise BackendError(f"{self.who} --serve: cannot start: {e.strerror or e}") from None
        return self._server

    def _render_served(self, scene: Scene) -> np.ndarray:
        server = self._start_server()
        fresh = server.exchanges == 0
        mark = server.stderr.total
        try:
            try:
                request, shared = self._served_request(server, scene)
                payload = server.exchange(request, self.timeout, max_reply_bytes(scene))
            except ServerDied as e:
                if fresh or not e.quit_cleanly:
                    raise
                # A reused server that quit with status 0 without a word (e.g. it serves a fixed number of scenes
                # and exited just as this request came): not this scene's fault, so one fresh server gets it.
                self._drop_server(kill=False)
                server = self._start_server()
                mark = server.stderr.total
                request, shared = self._served_request(server, scene)  # the payload again: it had the memory
                payload = server.exchange(request, self.timeout, max_reply_bytes(scene))
        except ProgramTimeout:
            self._drop_server(kill=True)
            raise BackendError(f"{self.who} --serve timed out after {self.timeout:g} s on scene {scene.id} "
                               f"(server killed; it is restarted for the next scene); "
                               f"{stderr_tail(server.stderr.since(mark))}") from None
        except ServerDied as e:
            self._drop_server(kill=True)
            raise BackendError(f"{self.who} --serve {e} on scene {scene.id} (the server is restarted for the next scene); "
                               f"{stderr_tail(server.stderr.since(mark))}") from None
        try:
            return decode_image(payload, scene, self.who, shared)
        except BackendError as e:
            time.sleep(0.05)  # let the collector catch what the server logged with its error reply
            raise BackendError(f"{e} (scene {scene.id}); {stderr_tail(server.stderr.since(mark))}") from None

    def _drop_server(self, kill: bool) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.kill() if kill else server.stop(grace=1.0)

    def close(self) -> None:
        self._closed = True
        self._drop_server(kill=False)
        if self._shared is not None:
            self._shared.close()
            self._shared = None

    def __enter__(self) -> "ExecBackend":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ExecBackend({self.argv!r}, serve={self.serve})"
