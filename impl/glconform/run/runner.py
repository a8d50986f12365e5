"""The run API shared by `glconform run` and the pytest plugin: evaluate scenes on backends, write results.

One scene on one backend becomes one SceneResult; a backend that cannot open, crashes or returns garbage becomes
`error` results with the message, and the run goes on.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import signal
import sys
import time
import weakref
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from ..atomic import AtomicBatch, atomic_write_text, sync_directories
from ..backends.base import Backend, BackendError, BackendInfo, Unsupported, check_image, missing_features
from ..compare import Comparison, compare, default_tolerance
from ..compare.verdict import ERROR, FAIL, PASS, PASS_ALLOWED, SKIP, Tolerance
from .ids import check_unique_ids, contained
from .result import SceneResult
from .admissible import judge_admissible, reading_rule
from .convention import (LineInterpolation, SubpixelPrecision, describe_reading, detect_line_interpolation,
                         detect_reading, detect_subpixel, judged_bits, line_tolerance, probe_scene, tie_rule_of)
from .lighting_probe import judge_lighting
from .selection import EXAMPLES, SelectionError, check_family_names, known_families
from .store import COMPLETE, INTERRUPTED, LoggedRun, ResultLog, RunSettings, new_run_id as store_new_run_id
from .workers import LostWorker, StartedWorkers, run_parallel
from .expectations import NEW_FAILURE, Expectations, load_expectations
from ..objectmemo import BoundedMemo
from .golden import TIE_RULE, GoldenError, GoldenStore, expected_image, golden_file_bytes, golden_key
from ..imagefile import FAST_COMPRESSION, write_image
from ..reference import DEFAULT_READING, Reading
from ..scene import Scene, scene_hash, scene_to_dict

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


def safe_name(text: str) -> str:
    return _UNSAFE.sub("_", text.replace("/", "__"))


def reference_bits(info: BackendInfo) -> int:
    """The subpixel bits to render the reference with: the backend's own (14.6: at least 4), 8 when it has none or
    declares floating-point positions (subpixel_bits None)."""
    bits = info.subpixel_bits
    return bits if bits is not None and bits >= 4 else 8


def tolerance_for(scene: Scene, overrides: dict | None) -> Tolerance:
    return default_tolerance(scene, **(overrides or {}))


def backend_tolerance(scene: Scene, opened: "OpenedBackend", overrides: dict | None) -> Tolerance:
    """The scene's tolerance for one backend: the family default with the overrides, the line-gradient allowance
    from the backend's detected line interpolation (run.convention.line_tolerance)."""
    return line_tolerance(tolerance_for(scene, overrides), opened.line_interpolation, overrides)


@dataclass
class OpenedBackend:
    name: str
    backend: Backend | None
    info: BackendInfo | None
    error: str = ""
    expectations: Expectations | None = None
    tie_rule: str = TIE_RULE  # the fill convention its reference images are drawn with
    reading: Reading = DEFAULT_READING  # how it reads the lighting equation where GL 2.1 admits two readings
    reading_neither: tuple[str, ...] = ()  # Reading fields it follows neither way (judged against the default)
    subpixel: SubpixelPrecision | None = None  # what the subpixel probe measured (None: not probed)
    line_interpolation: LineInterpolation | None = None  # the t its line colours follow (None: not probed)


def detect_tie_rule(opened: OpenedBackend) -> str:
    """Render the fill-convention probe on the backend; its convention if it is one the reference knows, else the
    default (a backend that cannot draw the probe is judged against the default; its scenes will say why)."""
    if opened.backend is None or "triangles" not in opened.info.features:
        return TIE_RULE
    probe = probe_scene()
    try:
        image = check_image(opened.backend.render(probe), probe, opened.name)
    except Exception:
        return TIE_RULE
    return tie_rule_of(image, reference_bits(opened.info)) or TIE_RULE


def open_backends(names: Iterable[str], expectations_dir: Path | None = None,
                  timeout: float | None = None) -> list[OpenedBackend]:
    """Open each backend (timeout: seconds one scene may take; None: the backend's default)."""
    from ..backends.registry import open_backend
    opened = []
    for name in names:
        try:
            backend = open_backend(name, timeout=timeout)
            info = backend.describe()
            opened.append(OpenedBackend(info.name or name, backend, info))
            rule = opened[-1].tie_rule = detect_tie_rule(opened[-1])
            reading, neither = detect_reading(backend, info, opened[-1].name, reference_bits(info))
            opened[-1].reading, opened[-1].reading_neither = reading, tuple(neither)
            lit = "lighting" in info.features
            precision = opened[-1].subpixel = detect_subpixel(backend, info.subpixel_bits)
            line = opened[-1].line_interpolation = detect_line_interpolation(backend)
            # the report shows backend notes: say which conventions and precision the backend was found to use
            opened[-1].info = dataclasses.replace(info, notes="; ".join(filter(None, [
                info.notes, f"fill convention: {rule}", describe_reading(reading, neither) if lit else "",
                line.describe() if line else "", precision.describe() if precision else ""])))
        except Exception as e:  # unavailable, a driver failing to start, or any error of a third-party factory
            opened.append(OpenedBackend(name, None, None, f"{type(e).__name__}: {e}"))
        if expectations_dir is not None:
            opened[-1].expectations = load_expectations(expectations_dir, opened[-1].name)
    return opened


def default_backend_names() -> list[str]:
    """The embedded defaults: the reference, the classic algorithms and every GL backend available here."""
    from ..backends.registry import available_backends
    return [e.name for e in available_backends(kinds=("reference", "classic", "gl"))]


class RunWriter:
    """Writes one run directory: images/ (the reference images once per scene, subpixel bits and tie rule; each
    backend's image, and where they differ the category map) and results.json. The difference map is not written:
    it follows from the two images (the report draws it from them).

    A reference image is named by its pixels' digest (images/expected/<key>/<scene>-<digest>.png): the first
    process to need it writes it and every other backend drawn against the same image, in any worker, links to
    that file; a resumed or forced run can never pick up a different image under the same name. A result's images
    are written through glconform.atomic.AtomicBatch, each file fsync'd before it is renamed: at once, or with
    `batched` when commit() is called (a backend's run commits every few results, then logs them, so a logged
    result's images are in place). The directories that received them are fsync'd together by sync() (when a
    backend's scenes are done), not once per result."""

    def __init__(self, run_dir: Path, batched: bool = False):
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._expected_written: set[Path] = set()
        self._directories: set[Path] = set()
        self._batch = AtomicBatch(deferred_dirs=self._directories) if batched else None
        self.recorded: dict | None = None  # the content of results.json once finish() wrote it
        self.scene_json: dict[str, str] | None = None  # and each of its scenes as it is encoded there

    def write_images(self, result: SceneResult, scene: Scene, bits: int, tie_rule: str, expected: np.ndarray | None,
                     actual: np.ndarray | None, categories: np.ndarray | None) -> None:
        if self._batch is not None:
            self._write_images(self._batch, result, scene, bits, tie_rule, expected, actual, categories)
            return
        with AtomicBatch(deferred_dirs=self._directories) as batch:
            self._write_images(batch, result, scene, bits, tie_rule, expected, actual, categories)

    def commit(self) -> None:
        """Put the images written since the last commit in place (batched writers)."""
        if self._batch is not None:
            self._batch.commit()

    def discard(self) -> None:
        if self._batch is not None:
            self._batch.discard()

    def sync(self) -> None:
        """Make the renames of every image written so far durable (one fsync per directory)."""
        directories, self._directories = self._directories, set()
        sync_directories(directories | {d.parent for d in directories})  # new folders' entries too

    def _write_images(self, batch: AtomicBatch, result: SceneResult, scene: Scene, bits: int, tie_rule: str,
                      expected: np.ndarray | None, actual: np.ndarray | None, categories: np.ndarray | None) -> None:
        base = Path("images")
        scene_dir = safe_name(scene.id)
        if expected is not None:
            digest = hashlib.sha1(expected.tobytes()).hexdigest()[:16]
            rel = base / "expected" / golden_key(bits, tie_rule) / f"{scene_dir}-{digest}.png"
            if rel not in self._expected_written:
                path = contained(self.run_dir, rel)
                if not path.is_file():  # written by this process, another worker or the run this one resumes
                    golden = golden_file_bytes(expected)  # the golden file itself, when the image is one
                    if golden is not None:
                        batch.write_bytes(path, golden)
                    else:
                        write_image(path, expected, batch=batch, compression=FAST_COMPRESSION)
                self._expected_written.add(rel)
            result.images["expected"] = str(rel)
        if actual is None:
            return
        folder = base / safe_name(result.backend) / scene_dir
        result.stats["actual_sha"] = hashlib.sha1(actual.tobytes()).hexdigest()[:16]
        if expected is not None and np.array_equal(expected, actual):
            result.images["actual"] = result.images["expected"]  # identical: one file serves both
            return
        out = contained(self.run_dir, folder)
        write_image(out / "actual.png", actual, batch=batch, compression=FAST_COMPRESSION)
        result.images["actual"] = str(folder / "actual.png")
        if expected is not None and categories is not None and result.verdict != PASS \
                and expected.shape == actual.shape:
            write_image(out / "categories.png", categories.astype(np.uint8), batch=batch, compression=FAST_COMPRESSION)
            result.images["categories"] = str(folder / "categories.png")

    def finish(self, run_id: str, backends: list[OpenedBackend], results: list[SceneResult],
               scenes: dict[str, Scene], encoded: tuple[dict, dict] | None = None) -> Path:
        """Write results.json; what it holds stays in self.recorded and each scene's JSON text in self.scene_json
        (for the report of the run that wrote it: the scenes are most of the file, encoded once). encoded:
        encoded_scenes(scenes), when the caller made it already."""
        data = {"run_id": run_id, "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "backends": [b.info.to_dict() if b.info else {"name": b.name, "kind": "unavailable",
                                                               "notes": b.error} for b in backends],
                "results": [r.to_dict() for r in results]}
        dicts, self.scene_json = encoded if encoded is not None else encoded_scenes(scenes)
        # json.dumps(data | {"scenes": dicts}), put together from the scenes' texts
        text = _json(data)[:-1] + ',"scenes":{' + ",".join(f"{_json(sid)}:{t}" for sid, t in self.scene_json.items()) \
            + "}}"
        self.recorded = {**data, "scenes": dicts}
        return atomic_write_text(self.run_dir / "results.json", text)


def encoded_scenes(scenes: dict[str, Scene]) -> tuple[dict, dict]:
    """(scene id -> its dict, scene id -> its JSON text) as results.json records them."""
    dicts = {sid: scene_to_dict(s) for sid, s in scenes.items()}
    return dicts, {sid: _json(d) for sid, d in dicts.items()}


def _json(value) -> str:
    """results.json's encoding: compact ASCII, finite numbers only."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


JUDGED_MEMO_BYTES = 64 << 20
# (scene, the two images' digests, how they are judged) -> their comparison: the comparator is a pure function of
# these, and backends that share a rasterizer (OSMesa and EGL llvmpipe, the classic line algorithms) often draw a
# scene's image identically; the lighting probe, which asks the backend itself, is never memoized
_judged = BoundedMemo(JUDGED_MEMO_BYTES)


def _digest(image: np.ndarray) -> tuple:
    return image.shape, str(image.dtype), hashlib.sha1(np.ascontiguousarray(image).data).digest()


def judge_scene(scene: Scene, opened: OpenedBackend, expected: np.ndarray, actual: np.ndarray, tolerance: Tolerance,
                bits: int, backend_bits: int, content_hash: str | None = None) -> Comparison:
    """A backend's image of a scene judged as a run judges it: the comparator against the reference drawn by the
    backend's conventions (bits: the reference's subpixel bits, backend_bits: the backend's as judged), then the
    renderings GL also admits where vertices lie within float32 rounding of a spot cone (run.admissible), then the
    lighting equation per vertex (run.lighting_probe; content_hash: the scene's, to reuse its probe scenes).
    `glconform compare` and runs share it."""
    alpha_bits = opened.info.alpha_bits
    key = None if content_hash is None else (
        scene.id, content_hash, _digest(expected), _digest(actual), tolerance, bits, backend_bits, alpha_bits,
        opened.tie_rule, opened.reading)
    comparison = _judged.get(key) if key is not None else None
    if comparison is None:
        comparison = compare(scene, expected, actual, tolerance, backend_bits, bits, alpha_bits=alpha_bits)
        comparison = judge_admissible(scene, expected, actual, tolerance, bits, opened.tie_rule, opened.reading,
                                      comparison, alpha_bits=alpha_bits, backend_bits=backend_bits)
        if key is not None:
            comparison.category_map.flags.writeable = comparison.difference.flags.writeable = False
            _judged.put(key, comparison, comparison.category_map.nbytes + comparison.difference.nbytes)
    v = judge_lighting(scene, opened.backend, comparison.verdict, opened.name, opened.reading, alpha_bits,
                       content_hash)
    if v.verdict == FAIL and scene.lighting is not None and opened.reading_neither:
        v = dataclasses.replace(v, message=f"{v.message} ({opened.name} follows neither reading of "
                                           f"{' and '.join(opened.reading_neither)}; judged against the default)")
    return dataclasses.replace(comparison, verdict=v)


def evaluate(scene: Scene, opened: OpenedBackend, store: GoldenStore | None, writer: RunWriter | None,
             tolerance_overrides: dict | None = None, content_hash: str | None = None) -> SceneResult:
    """One scene on one backend -> a result (never raises for backend or golden problems)."""
    start = time.perf_counter()
    result = SceneResult(scene_id=scene.id, scene_hash=content_hash or scene_hash(scene), family=scene.family,
                         backend=opened.name, verdict=ERROR, message="", parameters=dict(scene.parameters))
    expected = actual = categories = None
    bits = 8
    try:
        tolerance = backend_tolerance(scene, opened, tolerance_overrides)
        result.tolerance = tolerance.to_dict()
        if opened.backend is None:
            result.message = f"backend unavailable: {opened.error}"
            result.error = opened.error
        elif missing := missing_features(opened.info, scene):
            result.verdict = SKIP
            result.message = f"skip: {opened.name} lacks {', '.join(missing)}"
        else:
            bits, backend_bits = judged_bits(opened.subpixel, reference_bits(opened.info))
            expected = expected_image(scene, bits, store, opened.tie_rule, opened.reading, result.scene_hash)
            result.tie_rule = opened.tie_rule
            try:
                actual = check_image(opened.backend.render(scene), scene, opened.name)
            except Unsupported as e:  # the backend says it cannot draw this scene: a skip with its reason
                result.verdict, result.message = SKIP, f"skip: {opened.name} does not support this scene: {e.reason}"
            except BackendError as e:
                result.message = f"error: {e}"
                result.error = str(e)
            except Exception as e:  # third-party Python backends
                result.message = f"error: {type(e).__name__}: {e}"
                result.error = result.message
            else:
                comparison = judge_scene(scene, opened, expected, actual, tolerance, bits, backend_bits,
                                         result.scene_hash)
                v = comparison.verdict
                categories = comparison.category_map
                result.verdict, result.message = v.verdict, v.message
                result.counts = dict(v.counts)
                result.worst = dataclasses.asdict(v.worst) if v.worst else None
                result.tolerance = v.tolerance.to_dict()
                result.findings = [{k.name: getattr(f, k.name) for k in dataclasses.fields(f)} for f in v.findings]
                result.stats = dict(v.stats)
    except GoldenError as e:
        result.verdict, result.message, result.error = ERROR, f"error: {e}", str(e)
    except Exception as e:  # a comparator bug on one scene is reported with that scene, and the run goes on
        import traceback
        result.verdict, result.message = ERROR, f"error: glconform failed on this scene: {type(e).__name__}: {e}"
        result.error = traceback.format_exc()
    if opened.expectations is not None:
        result.expectation = opened.expectations.classify(scene.id, result.verdict)
        result.expectation_reason = opened.expectations.reason(scene.id) or ""
    if writer is not None:
        writer.write_images(result, scene, bits, reading_rule(opened.tie_rule, opened.reading, scene), expected,
                            actual, categories)
    result.duration_s = round(time.perf_counter() - start, 4)
    return result


@dataclass
class RunSummary:
    run_dir: Path
    results: list[SceneResult]
    backends: list[OpenedBackend]
    counts: dict[tuple[str, str], dict[str, int]] = field(default_factory=dict)  # (family, backend) -> verdicts
    recorded: dict | None = None  # what results.json holds, as written (build_report takes it instead of reading)
    scene_json: dict[str, str] | None = None  # its scenes' JSON texts, by id (build_report writes them as they are)

    @property
    def new_failures(self) -> list[SceneResult]:
        return [r for r in self.results if r.expectation == NEW_FAILURE]


def summarize(results: list[SceneResult]) -> dict[tuple[str, str], dict[str, int]]:
    table: dict[tuple[str, str], dict[str, int]] = {}
    for r in results:
        cell = table.setdefault((r.family, r.backend), {v: 0 for v in (PASS, PASS_ALLOWED, FAIL, ERROR, SKIP)})
        cell[r.verdict] = cell.get(r.verdict, 0) + 1
    return table


def format_summary(summary: RunSummary) -> str:
    headers = ("family", "backend", "pass", "allowed", "fail", "error", "skip", "new fail", "expected fail")
    rows = []
    for (family, backend), c in sorted(summary.counts.items()):
        rs = [r for r in summary.results if r.family == family and r.backend == backend]
        rows.append((family, backend, c[PASS], c[PASS_ALLOWED], c[FAIL], c[ERROR], c[SKIP],
                     sum(r.expectation == NEW_FAILURE for r in rs),
                     sum(r.expectation == "expected failure" for r in rs)))
    widths = [max(len(str(x)) for x in col) for col in zip(headers, *rows)]
    fmt = "  ".join(f"{{:{'<' if i < 2 else '>'}{w}}}" for i, w in enumerate(widths))
    return "\n".join([fmt.format(*headers)] + [fmt.format(*r) for r in rows])


class Progress:
    """A one-line progress bar on a terminal, a line every 10% otherwise."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.stream = max(total, 1), 0, stream
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.start = time.perf_counter()
        self._last_decile = -1

    def step(self, label: str) -> None:
        self.done += 1
        frac = self.done / self.total
        if self.tty:
            bar = "#" * int(frac * 30)
            self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} {label[:50]:<50}")
            if self.done == self.total:
                self.stream.write("\n")
            self.stream.flush()
        elif int(frac * 10) != self._last_decile:
            self._last_decile = int(frac * 10)
            self.stream.write(f"{self.done}/{self.total} ({time.perf_counter() - self.start:.1f} s)\n")


COMMIT_EVERY_S = 0.5  # a backend's results are committed and logged at least this often

# One Scene object per scene in a process: each backend task a worker is sent brings its own unpickled copies of
# the scenes, and the per-process memos (glconform.objectmemo: window primitives) keep a value while its Scene
# object lives. The last task's scenes are held until the next task has taken them over.
_shared_scenes: weakref.WeakValueDictionary = weakref.WeakValueDictionary()
_last_task_scenes: list[Scene] = []


def shared_scenes(scenes: list[Scene], hashes: list[str]) -> list[Scene]:
    """For each scene, the Scene object this process already holds for that id and content hash, else itself."""
    global _last_task_scenes
    _last_task_scenes = [_shared_scenes.setdefault((s.id, h), s) for s, h in zip(scenes, hashes)]
    return _last_task_scenes


def _run_backend(name: str, scenes: list[Scene], hashes: list[str], run_dir: Path, references: Path | None,
                 expectations_dir: Path | None, tolerance_overrides: dict | None, timeout: float | None,
                 progress=None) -> tuple[OpenedBackend, list[SceneResult]]:
    """Every scene on one backend, in this process (the unit of work of a run's worker processes). Results are
    appended to the run's results.jsonl (run/store.py) a few at a time, after their images are committed (one
    flush for many results); before each scene the log notes that it started, so a worker that dies is known to
    have died on that scene. Leaving early (Ctrl-C, SIGTERM) still commits and logs what was finished."""
    writer = RunWriter(run_dir, batched=True)
    log = ResultLog(run_dir)
    store = GoldenStore(references) if references is not None else None
    opened = open_backends([name], expectations_dir, timeout)[0]
    log.opened(name, opened.name, opened.info.to_dict() if opened.info else None, opened.error, opened.tie_rule)
    results: list[SceneResult] = []
    pending: list[SceneResult] = []

    def commit() -> None:
        done = pending[:]
        pending.clear()
        writer.commit()  # if this fails or is cut short, these results are not logged: they run again on resume
        for r in done:
            log.result(name, r)
            if progress is not None:
                progress(f"{opened.name} {r.scene_id}")

    try:
        since = time.perf_counter()
        for scene, content_hash in zip(shared_scenes(scenes, hashes), hashes):
            log.started(name, scene.id)
            results.append(evaluate(scene, opened, store, writer, tolerance_overrides, content_hash))
            pending.append(results[-1])
            if time.perf_counter() - since >= COMMIT_EVERY_S:
                commit()
                since = time.perf_counter()
    finally:
        try:
            commit()
        except BaseException:
            writer.discard()
            raise
        finally:
            writer.sync()
            if opened.backend is not None:
                try:
                    opened.backend.close()
                except Exception:
                    pass
    return OpenedBackend(opened.name, None, opened.info, opened.error, opened.expectations, opened.tie_rule), results


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: results.json holds what was finished (summary), the run can be resumed."""

    def __init__(self, summary: "RunSummary"):
        super().__init__()
        self.summary = summary


def run_suite(scenes: list[Scene], backend_names: list[str], run_dir: Path, references: Path | None = None,
              expectations_dir: Path | None = None, tolerance_overrides: dict | None = None,
              progress: Callable[[str], None] | None = None, jobs: int = 1,
              timeout: float | None = None, resume: bool = False, started: StartedWorkers | None = None,
              meanwhile: Callable[[], None] | None = None) -> RunSummary:
    """Run every scene on every backend; write images, results.jsonl (as results arrive) and results.json.

    With jobs > 1, backends run side by side in spawned worker processes (one process per backend), so the
    comparator's work on one backend overlaps the rendering of another. With resume, the (scene, backend) pairs
    already in run_dir's results.jsonl are kept and not run again. Ctrl-C raises RunInterrupted after writing
    results.json from what was finished. started: worker processes start_run_workers started, which the run uses
    (or stops, when it runs in this process). meanwhile: the caller's work for after the run, called once while a
    worker has no task left and another still works (never, when the run is not parallel)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    check_unique_ids(scenes)
    log = ResultLog(run_dir)
    if not resume:
        log.clear()
    before = log.read()
    hashes = [scene_hash(s) for s in scenes]
    todo = {n: [i for i, s in enumerate(scenes) if s.id not in before.done(n)] for n in backend_names}
    todo = {n: idx for n, idx in todo.items() if idx or n not in before.backends}

    encoded: list[tuple[dict, dict]] = []  # encoded_scenes, made while a worker has nothing left to do
    logged: list[LoggedRun] = []  # and the log read so far

    def task(name: str, idx: list[int]) -> tuple:
        return (name, [scenes[i] for i in idx], [hashes[i] for i in idx], run_dir, references, expectations_dir,
                tolerance_overrides, timeout)

    try:
        if jobs <= 1 or len(todo) <= 1:
            if started is not None:
                started.stop()
            for name, idx in todo.items():
                _run_backend(*task(name, idx), progress=progress)
        else:
            lost = LostWorker(scenes, hashes, run_dir, expectations_dir, progress, task)

            def while_idle() -> None:  # a CPU no task is left for: what results.json needs that is known now
                encoded.append(encoded_scenes({s.id: s for s in scenes}))
                logged.append(ResultLog(run_dir).read())
                if meanwhile is not None:
                    meanwhile()
            run_parallel(_run_backend, {n: task(n, idx) for n, idx in todo.items()}, jobs, progress, lost, started,
                         while_idle)
    except KeyboardInterrupt:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the summary short
        try:
            summary = _summarize_log(scenes, backend_names, run_dir, expectations_dir)
            RunSettings.set_state(run_dir, INTERRUPTED)
        finally:
            signal.signal(signal.SIGINT, previous)
        raise RunInterrupted(summary) from None
    summary = _summarize_log(scenes, backend_names, run_dir, expectations_dir, encoded[0] if encoded else None,
                             logged[0] if logged else None)
    RunSettings.set_state(run_dir, COMPLETE)
    return summary


def start_run_workers(jobs: int, backends: int) -> StartedWorkers | None:
    """The worker processes a run of `backends` backends with `jobs` jobs will use, started now (their imports
    overlap the caller's building of the scenes); None where the run will not use any."""
    count = min(jobs, backends)
    return StartedWorkers(_run_backend, count) if count > 1 else None


def _summarize_log(scenes: list[Scene], backend_names: list[str], run_dir: Path,
                   expectations_dir: Path | None, encoded: tuple[dict, dict] | None = None,
                   logged: LoggedRun | None = None) -> RunSummary:
    """results.json and the summary from results.jsonl: per backend spec, its results in scene order (a scene
    logged twice, by a resumed or restarted worker, counts once: the last record). encoded: encoded_scenes(scenes)
    and logged: the log read so far, where the caller made them already."""
    logged = ResultLog(run_dir).read(logged)  # `logged`: read earlier, so only the lines since are parsed
    order = {s.id: i for i, s in enumerate(scenes)}
    backends, per_spec = [], {}
    for spec in backend_names:
        b = logged.backends.get(spec)
        if b is None:
            backends.append(OpenedBackend(spec, None, None, "not opened: the run stopped before it"))
        else:
            info = BackendInfo.from_dict(b["info"]) if b["info"] else None
            backends.append(OpenedBackend(b["name"], None, info, b["error"], tie_rule=b["tie_rule"]))
            if expectations_dir is not None:
                backends[-1].expectations = load_expectations(expectations_dir, b["name"])
        latest = {r.scene_id: r for r in logged.results.get(spec, []) if r.scene_id in order}
        per_spec[spec] = sorted(latest.values(), key=lambda r: order[r.scene_id])
    taken = [b.name for b in backends]
    for spec, opened in zip(backend_names, backends):
        if taken.count(opened.name) > 1:  # two specs describing themselves alike: tell them apart by the spec
            opened.name = spec
            for r in per_spec[spec]:
                r.backend = spec
    results = [r for n in backend_names for r in per_spec[n]]
    writer = RunWriter(run_dir)
    writer.finish(run_dir.name, backends, results, {s.id: s for s in scenes}, encoded)
    return RunSummary(run_dir, results, backends, summarize(results), writer.recorded, writer.scene_json)


def example_scenes() -> list[Scene]:
    """The hand-written scenes shipped with the package (family "examples", run.paths.EXAMPLES_DIR)."""
    from ..scene import load_scene
    from .paths import EXAMPLES_DIR
    return [load_scene(p) for p in sorted(EXAMPLES_DIR.glob("*.json"))]


def suite_scenes(families: Iterable[str] | None = None) -> list[Scene]:
    """The scenes of the named families (all of them, examples included, when none are named)."""
    from ..scene.families import scenes_for
    names = list(dict.fromkeys(families)) if families else known_families()  # each family once
    check_family_names(names)
    scenes = [s for f in names for s in (example_scenes() if f == EXAMPLES else scenes_for(f))]
    if not scenes:
        raise SelectionError(f"the selection (families: {', '.join(names)}) matches no scene")
    return scenes


def new_run_id() -> str:
    return store_new_run_id()
