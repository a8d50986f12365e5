"""A run directory's own records, kept so that a run that stops early loses nothing it finished.

- run.json: what was asked for (families, backend specs, references, expectations, tolerance, timeout) and the
  state ("running", "interrupted", "complete"), so `glconform run --resume RUN` can finish it.
- results.jsonl: one JSON line per event, appended and flushed as it happens (a backend opened, a scene started,
  scenes' results: a few at a time, once their images are in place),
  each under an exclusive lock so processes writing side by side never interleave; a line cut short by a kill is
  skipped on reading (its scene runs again on resume). results.json is summarized from it when the run ends, is interrupted or is resumed.

Run directories are exclusive: a new run gets a fresh, unique directory; an existing one is refused unless forced.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import math
import os
import secrets
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from ..atomic import atomic_write_text
from ..strictjson import JSONFileError, loads
from .ids import check_run_id, contained
from .result import SceneResult

SETTINGS = "run.json"
RESULTS_LOG = "results.jsonl"
RUNNING, INTERRUPTED, COMPLETE = "running", "interrupted", "complete"


class RunDirError(ValueError):
    """A run directory that cannot be used (exists, unreadable, not a run); one line with the fix."""


def new_run_id() -> str:
    """Date and time plus a random suffix: two runs started in the same second still get two directories."""
    return f"{datetime.now().strftime('%Y%m%d-%H%M%S')}-{secrets.token_hex(3)}"


def create_run_dir(out: Path, run_id: str | None = None, force: bool = False) -> Path:
    """A new run directory under `out` (created here, exclusively). A given run id that exists is refused unless
    `force`, which clears its records (its images are overwritten as the run goes)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"{out}: --out names a file; give a directory for run directories")
    out.mkdir(parents=True, exist_ok=True)
    if run_id is None:
        for _ in range(10):
            path = contained(out, new_run_id())
            try:
                path.mkdir()
                return path
            except FileExistsError:
                continue
        raise RunDirError(f"{out}: could not create a unique run directory")  # pragma: no cover
    path = contained(out, check_run_id(run_id))
    try:
        path.mkdir()
    except FileExistsError:
        if not force:
            raise RunDirError(f"{path}: run directory exists; choose another --run-id, finish it with "
                              f"--resume {path}, or overwrite it with --force") from None
        if not path.is_dir():
            raise RunDirError(f"{path}: exists and is not a directory") from None
        for name in (SETTINGS, RESULTS_LOG, "results.json"):
            (path / name).unlink(missing_ok=True)
    return path


@dataclass
class RunSettings:
    """What a run was asked to do, enough to resume it."""

    families: list[str]
    backends: list[str]
    references: str | None = None
    expectations: str | None = None
    tolerance: dict = field(default_factory=dict)
    timeout: float | None = None
    shard: str | None = None  # K/N: the run is one shard of a fleet (run.shard)
    state: str = RUNNING

    def write(self, run_dir: Path) -> None:
        atomic_write_text(Path(run_dir) / SETTINGS, json.dumps(dataclasses.asdict(self), indent=1) + "\n")

    @classmethod
    def read(cls, run_dir: Path) -> "RunSettings":
        path = Path(run_dir) / SETTINGS
        if not path.is_file():
            raise RunDirError(f"{path}: not found; --resume takes a run directory written by glconform run")
        try:
            data = loads(path.read_bytes())
            if not isinstance(data, dict):
                raise JSONFileError("expected an object")
            return cls(**data)
        except (JSONFileError, TypeError) as e:
            raise RunDirError(f"{path}: not a run's settings ({e})") from None
        except OSError as e:
            raise RunDirError(f"{path}: cannot read: {e.strerror or e}") from None

    @staticmethod
    def set_state(run_dir: Path, state: str) -> None:
        path = Path(run_dir) / SETTINGS
        if path.is_file():
            settings = RunSettings.read(run_dir)
            settings.state = state
            settings.write(run_dir)


@dataclass
class LoggedRun:
    """What results.jsonl holds: per backend spec, its last "opened" record, its results in arrival order and the
    scene it started last."""

    backends: dict[str, dict] = field(default_factory=dict)
    results: dict[str, list[SceneResult]] = field(default_factory=dict)
    started: dict[str, str] = field(default_factory=dict)  # spec -> the scene id it last started
    read_to: int = 0  # the bytes of the file read so far (whole lines): ResultLog.read(logged) goes on from there

    def done(self, spec: str) -> set[str]:
        return {r.scene_id for r in self.results.get(spec, [])}


class ResultLog:
    """Appends to and reads a run's results.jsonl."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / RESULTS_LOG

    def clear(self) -> None:
        self.path.unlink(missing_ok=True)

    def append(self, item: dict) -> None:
        """One line, written by one write() under an exclusive lock (other processes append to the same file)."""
        data = (json.dumps(item, separators=(",", ":"), allow_nan=False) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)  # closing releases the lock

    def opened(self, spec: str, name: str, info: dict | None, error: str, tie_rule: str) -> None:
        self.append({"spec": spec, "backend": {"name": name, "info": info, "error": error, "tie_rule": tie_rule}})

    def result(self, spec: str, result: SceneResult) -> None:
        self.append({"spec": spec, "result": result.to_dict()})

    def started(self, spec: str, scene_id: str) -> None:
        """The scene a backend is about to be checked on (results are logged a few at a time, after it)."""
        self.append({"spec": spec, "started": scene_id})

    def read(self, logged: LoggedRun | None = None) -> LoggedRun:
        """The log's records; with `logged` (an earlier read of this log, updated and returned), only those
        appended since are parsed."""
        logged = LoggedRun() if logged is None else logged
        try:
            with open(self.path, "rb") as f:
                f.seek(logged.read_to)
                data = f.read()
        except (FileNotFoundError, NotADirectoryError, IsADirectoryError):  # no log (yet): nothing logged
            return logged
        whole = data.rfind(b"\n") + 1  # a line being written goes to the next read (a kill's cut line never ends)
        logged.read_to += whole
        for line in data[:whole].split(b"\n"):
            try:
                item = json.loads(line)
                spec = item["spec"]
                if "result" in item:
                    logged.results.setdefault(spec, []).append(SceneResult.from_dict(item["result"]))
                elif "started" in item:
                    logged.started[spec] = item["started"]
                else:
                    logged.backends[spec] = item["backend"]
            except (ValueError, KeyError, TypeError):
                # an empty line, or one cut short by a kill mid-write: that scene is simply run again on resume
                continue
        return logged


def parse_timeout(text: str) -> float:
    """A per-scene time limit as the front ends accept it: a finite number of seconds above zero."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a number of seconds") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{text!r}: allowed: a finite number of seconds above 0")
    return value


def resume_dir(out: Path, run: str) -> Path:
    """The run directory `--resume RUN` names: a path to one, or a run id under --out."""
    path = Path(run)
    if "/" not in run and not path.is_dir():
        path = contained(Path(out), check_run_id(run))
    if not (path / SETTINGS).is_file():
        raise RunDirError(f"{path}: not a run directory of glconform run (it has no {SETTINGS}); "
                          f"--resume takes the directory an interrupted run printed")
    return path
