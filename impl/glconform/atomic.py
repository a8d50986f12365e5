"""Atomic, checked file writes: a file is either its old content or its complete new content, never half of it.

The data goes to a temporary file in the destination's directory (so the rename stays on one file system), is
flushed and fsync'd, and is renamed over the destination. A failed write, flush, fsync or close (a full disk, a
read-only file system) raises OSError and removes the temporary file: nothing empty or truncated is renamed into place.

AtomicBatch does the same for many files at once, in three passes: every temporary file is written, then all are
fsync'd side by side (threads, so the file system commits its journal once for many files instead of once per file),
then renamed, then each directory is fsync'd once. Same guarantees per file, a fraction of the waiting.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable


def temporary_beside(path: Path) -> Path:
    """A fresh, unused temporary name in the directory of `path` (created empty, 0600)."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(name)


def fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: Path) -> None:
    """Make the rename itself durable (best effort: some file systems refuse to fsync a directory)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` atomically; raises OSError (naming the file) when it cannot be written whole."""
    with AtomicBatch() as batch:
        return batch.write_bytes(path, data)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    return atomic_write_bytes(path, text.encode(encoding))


def atomic_write_with(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Let `write(tmp)` produce the file (a library that writes by name, as OpenImageIO does), then rename it."""
    with AtomicBatch() as batch:
        return batch.write_with(path, write)


SYNC_THREADS = 32  # fsyncs in flight at once: enough for the journal to commit them in groups
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _sync_pool() -> ThreadPoolExecutor:
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(SYNC_THREADS, thread_name_prefix="glconform-fsync")
        return _pool


def _each(function: Callable[[Path], None], paths: list[Path]) -> None:
    """function(path) for every path, side by side; the first error is raised after all have finished."""
    if len(paths) <= 1:
        for p in paths:
            function(p)
        return
    errors = [f.exception() for f in [_sync_pool().submit(function, p) for p in paths]]
    first = next((e for e in errors if e is not None), None)
    if first is not None:
        raise first


def sync_directories(directories) -> None:
    """fsync each directory (side by side), so the renames in them survive a crash of the machine."""
    _each(_fsync_dir, list(directories))


def _synced(dest: Path, tmp: Path) -> None:
    try:
        fsync_file(tmp)
    except OSError as e:
        raise _named(e, dest) from None


class AtomicBatch:
    """Files written atomically and durably together: each write goes to a temporary file beside its destination;
    commit() fsyncs them all, renames each over its destination and fsyncs every directory once. No destination
    changes before commit(); an error in a write or in commit() (or leaving the `with` block by an exception, Ctrl-C
    included) removes the temporary files not yet renamed, and the error names the destination.

    The destinations are renamed in the order they were first written: write the file that makes the rest
    reachable (a page, an index) last."""

    def __init__(self, deferred_dirs: set[Path] | None = None) -> None:
        """deferred_dirs: collect the directories here instead of fsyncing them at commit, for a caller that
        makes many small batches durable together later (sync_directories)."""
        self._pending: dict[Path, Path] = {}  # destination -> its temporary file, in writing order
        self._deferred = deferred_dirs
        self._made: set[Path] = set()  # directories this batch made or found (a run writes thousands of files)

    def __len__(self) -> int:
        return len(self._pending)

    def __enter__(self) -> "AtomicBatch":
        return self

    def __exit__(self, kind, error, tb) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()

    def write_with(self, path: str | Path, write: Callable[[Path], None], allow_empty: bool = False) -> Path:
        """Let `write(tmp)` produce the file's temporary copy (a library that writes by name); renamed at commit."""
        path = Path(path)
        tmp = self._temporary(path)
        try:
            write(tmp)
            if tmp.stat().st_size == 0 and not allow_empty:
                raise WriteError(errno.EIO, f"cannot write {path}: nothing was written (an empty file)")
        except BaseException as e:
            with contextlib.suppress(OSError):
                tmp.unlink()
            if isinstance(e, OSError):
                raise _named(e, path) from None
            raise
        old = self._pending.pop(path, None)
        if old is not None:  # written twice: the later content wins
            with contextlib.suppress(OSError):
                old.unlink()
        self._pending[path] = tmp
        return path

    def _temporary(self, path: Path) -> Path:
        """temporary_beside(path), making its directory first unless this batch has already seen it."""
        if path.parent not in self._made:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._made.add(path.parent)
        try:
            return temporary_beside(path)
        except FileNotFoundError:  # removed since: make it again
            path.parent.mkdir(parents=True, exist_ok=True)
            return temporary_beside(path)

    def write_bytes(self, path: str | Path, data: bytes) -> Path:
        def write(tmp: Path) -> None:
            with open(tmp, "wb") as f:  # close() raises if the final flush fails (ENOSPC)
                f.write(data)
        return self.write_with(path, write, allow_empty=not data)

    def write_text(self, path: str | Path, text: str, encoding: str = "utf-8") -> Path:
        return self.write_bytes(path, text.encode(encoding))

    def commit(self) -> list[Path]:
        """fsync every temporary file, rename each into place, fsync each directory; returns the destinations
        written. The batch is empty after."""
        pending, self._pending = self._pending, {}
        renamed: list[Path] = []
        try:
            _each(lambda dest: _synced(dest, pending[dest]), list(pending))
            for dest, tmp in pending.items():
                os.chmod(tmp, 0o644)
                try:
                    os.replace(tmp, dest)
                except OSError as e:
                    raise _named(e, dest) from None
                renamed.append(dest)
        finally:
            for dest in pending.keys() - set(renamed):  # not renamed: an error or an interrupt
                with contextlib.suppress(OSError):
                    pending[dest].unlink()
        directories = dict.fromkeys(d.parent for d in renamed)
        if self._deferred is not None:
            self._deferred.update(directories)
        else:
            sync_directories(directories)  # the renames made durable
        return renamed

    def detach(self) -> dict[Path, Path]:
        """Hand the written, not yet committed files (destination -> temporary file) to another batch, which
        adopt()s them (a worker process writes, the batch of the process that started it commits); this batch is
        empty after."""
        pending, self._pending = self._pending, {}
        return pending

    def adopt(self, pending: dict[Path, Path]) -> None:
        """Take over the files another batch detach()ed, as if written here (in their order, after ours)."""
        for dest, tmp in pending.items():
            old = self._pending.pop(dest, None)
            if old is not None and old != tmp:
                with contextlib.suppress(OSError):
                    old.unlink()
            self._pending[Path(dest)] = Path(tmp)

    def discard(self) -> None:
        """Remove every temporary file; no destination is touched."""
        pending, self._pending = self._pending, {}
        for tmp in pending.values():
            with contextlib.suppress(OSError):
                tmp.unlink()


class WriteError(OSError):
    """A file that could not be written whole; str() is one line naming the destination and the reason."""

    def __str__(self) -> str:
        return self.strerror or super().__str__()


def _named(error: OSError, path: Path) -> OSError:
    """The error with the destination's name in it (the temporary name means nothing to a user)."""
    if isinstance(error, WriteError):
        return error
    reason = error.strerror or str(error)
    text = reason if str(path) in reason else f"cannot write {path}: {reason}"
    return WriteError(error.errno, text)
