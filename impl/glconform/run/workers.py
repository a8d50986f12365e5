"""Backends checked side by side: up to `jobs` spawned worker processes, each checking one backend at a time.

Not a concurrent.futures pool, which breaks as a whole when one worker dies: here a worker that dies (killed, crashed
in a driver) costs only its backend's scene in flight. `lost(spec, reason)` records that scene and says how to go on
(the remaining scenes in a fresh worker, or nothing), and the other workers carry on. The workers ignore SIGINT:
Ctrl-C reaches the parent, which stops them and keeps what they had written.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import signal
import sys
import threading
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..backends.worker import describe_exit, keep_heap_memory
from ..compare.verdict import ERROR
from ..scene import Scene
from .expectations import load_expectations
from .result import SceneResult
from .store import ResultLog

POLL_S = 0.1


class WorkerFailed(ValueError):
    """A backend task raised (a bad expectations file, an unwritable run directory): the run stops with its line."""


def _child(target: Callable, conn) -> None:
    """A worker: runs the backend tasks it is sent, one at a time, until it is sent None. Each task ends with
    ("done", spec); progress labels are plain strings; an error is ("failed", message) and the worker exits."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # inherited by the GL workers it starts: Ctrl-C is the parent's
    signal.signal(signal.SIGTERM, _stop)  # the parent stopping the run: commit and log what is finished, then exit
    keep_heap_memory()  # the reference's images and the comparator's arrays from kept heap pages, as in GL workers
    while (task := conn.recv()) is not None:
        spec, args = task
        try:
            target(*args, progress=conn.send)
        except Exception as e:  # told to the parent as one line, not a traceback on the terminal
            conn.send(("failed", f"{type(e).__name__}: {e}" if isinstance(e, (MemoryError, RecursionError))
                       else str(e)))
            sys.exit(3)
        conn.send(("done", spec))


def _stop(signum, frame) -> None:
    raise SystemExit(128 + signum)


@dataclass
class _Worker:
    proc: mp.Process
    conn: object  # the parent's end of the worker's own pipe (a killed worker can garble only its own pipe)
    spec: str | None = None  # the backend task in flight


class StartedWorkers:
    """Worker processes started ahead of their tasks (a run starts them before it builds its scenes, so that their
    start, mostly imports, overlaps that work), handed to run_parallel; stop() ends those it did not take."""

    def __init__(self, target: Callable, count: int):
        self.target = target
        self.workers = [_start_worker(target) for _ in range(count)]

    def take(self, target: Callable) -> list[_Worker]:
        taken, self.workers = (self.workers, []) if target is self.target else ([], self.workers)
        return taken

    def stop(self) -> None:
        _stop_workers(self.workers)
        self.workers = []


def _start_worker(target: Callable) -> _Worker:
    ctx = mp.get_context("spawn")
    conn, child_conn = ctx.Pipe(duplex=True)
    proc = ctx.Process(target=_child, args=(target, child_conn), name="glconform-run-worker")
    _start_ignoring_sigint(proc)
    child_conn.close()  # the worker holds the only other end: its death reads as end of file
    return _Worker(proc, conn)


def run_parallel(target: Callable, tasks: dict[str, tuple], jobs: int, progress: Callable[[str], None] | None,
                 lost: Callable[[str, str], tuple | None], started: StartedWorkers | None = None,
                 meanwhile: Callable[[], None] | None = None) -> None:
    """Run target(*tasks[spec], progress=...) for every spec in up to `jobs` worker processes, each taking the next
    task when it finishes one. When a worker dies, call lost(spec in flight, why) and, if it returns new arguments,
    queue the spec again with them; the worker is replaced and the other workers go on. started: workers already
    started for `target`, used first. meanwhile: called once, here, when a worker has no task left to take while
    another still works (the caller's own work for after the tasks, done on the CPU that would idle)."""
    pending = deque(tasks.items())
    workers: list[_Worker] = started.take(target) if started is not None else []
    _stop_workers(workers[max(jobs, 1):])
    del workers[max(jobs, 1):]
    try:
        while pending or any(w.spec is not None for w in workers):
            while pending and sum(w.spec is None for w in workers) == 0 and len(workers) < max(jobs, 1):
                workers.append(_start_worker(target))
            for w in workers:
                if w.spec is None and pending and w.proc.is_alive():
                    w.spec, args = pending.popleft()
                    _send(w, (w.spec, args))
            if meanwhile is not None and not pending and any(w.spec is None for w in workers) \
                    and any(w.spec is not None for w in workers):
                meanwhile, call = None, meanwhile
                call()
            for conn in mp_connection.wait([w.conn for w in workers], POLL_S):
                _receive(next(w for w in workers if w.conn is conn), progress)
            for w in [w for w in workers if not w.proc.is_alive()]:
                w.proc.join()
                while _receive(w, progress):
                    pass
                if w.spec is not None:  # it stays listed until its loss is recorded (a Ctrl-C may come first)
                    again = lost(w.spec, describe_exit(w.proc.exitcode))
                    if again is not None:
                        pending.appendleft((w.spec, again))
                    w.spec = None
                w.conn.close()
                workers.remove(w)
    except KeyboardInterrupt:  # a worker that died just before the Ctrl-C (or is dying) still gets its scene recorded
        for w in workers:
            if w.spec is not None:
                w.proc.join(0.05)
            if w.spec is not None and not w.proc.is_alive():
                lost(w.spec, describe_exit(w.proc.exitcode))
                w.spec = None
        raise
    finally:  # done, Ctrl-C or an error here: stop the workers; what they logged stays
        _stop_workers(workers)


def _stop_workers(workers: list[_Worker]) -> None:
    for w in workers:
        _send(w, None)
    for w in workers:
        w.proc.join(2 if w.spec is None else 0)
        if w.proc.is_alive():
            w.proc.terminate()
            w.proc.join(10)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join()
        w.conn.close()


@contextlib.contextmanager
def sigint_ignored():
    """SIGINT ignored in this process meanwhile (from the main thread; elsewhere nothing changes): a process
    spawned meanwhile ignores it from its first instruction (a spawned interpreter keeps an ignored SIGINT), so a
    Ctrl-C is the parent's alone, never a traceback of the child's (one within the start itself is ignored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _start_ignoring_sigint(proc: mp.Process) -> None:
    with sigint_ignored():
        proc.start()


def _send(w: _Worker, message) -> None:
    try:
        w.conn.send(message)
    except OSError:  # it died: the loop finds it dead and calls lost() for its task
        pass


def _receive(w: _Worker, progress) -> bool:
    """Handle one waiting message of a worker; False when none is waiting or its pipe has closed."""
    try:
        if not w.conn.poll():
            return False
        message = w.conn.recv()
    except (EOFError, OSError):
        return False
    if isinstance(message, tuple):
        if message[0] == "failed":
            raise WorkerFailed(message[1])
        w.spec = None  # ("done", spec): free for the next task
    elif progress is not None:
        progress(message)
    return True


@dataclass
class LostWorker:
    """What a run does when a backend's worker process dies: the scene it was on (the last one the log says it
    started) becomes an `error` result, and the rest, those it finished but had not logged yet included, go on in
    a fresh process (up to MAX_RESTARTS times, then they are errors too)."""

    scenes: list[Scene]
    hashes: list[str]
    run_dir: Path
    expectations_dir: Path | None
    progress: Callable[[str], None] | None
    task: Callable[[str, list[int]], tuple]
    restarts: dict[str, int] = field(default_factory=dict)
    MAX_RESTARTS = 3

    def __call__(self, spec: str, why: str) -> tuple | None:
        logged = ResultLog(self.run_dir).read()
        done = logged.done(spec)
        left = [i for i, s in enumerate(self.scenes) if s.id not in done]
        if not left:
            return None
        name = (logged.backends.get(spec) or {}).get("name") or spec
        self.restarts[spec] = self.restarts.get(spec, 0) + 1
        give_up = self.restarts[spec] > self.MAX_RESTARTS
        died = next((i for i in left if self.scenes[i].id == logged.started.get(spec)), left[0])
        rest = [i for i in left if i != died]
        self._record(spec, name, died, f"the worker process checking {spec} died on this scene ({why})")
        for i in (rest if give_up else []):
            self._record(spec, name, i, f"the worker process checking {spec} died {self.MAX_RESTARTS + 1} times; "
                                        f"not evaluated ({why})")
        return None if give_up or not rest else self.task(spec, rest)

    def _record(self, spec: str, name: str, i: int, message: str) -> None:
        scene = self.scenes[i]
        result = SceneResult(scene_id=scene.id, scene_hash=self.hashes[i], family=scene.family, backend=name,
                             verdict=ERROR, message=f"error: {message}", parameters=dict(scene.parameters),
                             error=message)
        if self.expectations_dir is not None:
            result.expectation = load_expectations(self.expectations_dir, name).classify(scene.id, ERROR)
        ResultLog(self.run_dir).result(spec, result)
        if self.progress is not None:
            self.progress(f"{name} {scene.id}")
