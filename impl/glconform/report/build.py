"""Write a report: index.html (Jinja2, autoescaped), one compact JSON index for the page's list, and per scene a
data file with each of its results' details (packed pixels for the inspector and the loupe, the scene's geometry for
the overlays; loaded only when the scene is opened), per result heat-map and category-overlay PNGs, each scene's
JSON once, and a repro C program for the failing results of Mesa backends (for their other differing results, the
`glconform repro` command that writes one). Several runs: one page with a column per run and what changed between
consecutive runs. Everything is static files that work from file:// with no network.

A report's files are written as one batch (glconform.atomic.AtomicBatch): all of them to temporary names, flushed
together, then renamed into place with index.html last, then what an earlier build left that this one did not write
is removed. A build that fails or is interrupted changes nothing: the previous report, if any, stays whole."""

from __future__ import annotations

import collections
import contextlib
import functools
import json
import math
import os
import shlex
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from urllib.parse import quote, urlencode

import jinja2
import numpy as np

from ..atomic import AtomicBatch
from ..compare.verdict import CATEGORIES, CATEGORY_INDEX, FAIL, PASS
from ..imagefile import ImageFileError, read_image, write_image
from ..run.result import SceneResult
from ..scene.io import scene_from_dict
from . import changes as ch
from .images import (CATEGORY_COLOURS, HEAT_FLOOR, HEAT_STOPS, LUMA_WEIGHTS, OVERLAY_GAIN, OVERLAY_GREY,
                     category_counts, category_overlay, difference_magnitude, hex_colour, pack_plane)
from .geometry import scene_geometry
from .model import (EXPECTATIONS, VERDICT_KEYS, ReportError, Run, add_to_cell, backend_names, backends_table,
                    category_totals, detail_files, empty_cell, conformance_matrix, load_run, report_index,
                    results_path, run_from_record)
from .repro import ReproError, repro_program, repro_target

FILES_DIR = "_report"  # everything the report adds, kept apart from the run's own files
STATIC_FILES = ("report.css", "report.js", "compare.js")
CHANGE_COLOUR = (255, 23, 68)


def js_json(value) -> str:
    """JSON that is safe inside a <script> element or a .js file: no '</script>', no HTML-significant
    characters and no line separators that end a JavaScript string (all become \\u escapes, still valid JSON)."""
    try:  # most values hold only finite numbers: walking them for infinities first would double the cost
        text = json.dumps(value, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    except (ValueError, TypeError):
        text = json.dumps(_finite(value), ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    return script_safe(text)


def script_safe(text: str) -> str:
    """JSON text made safe inside a <script> element or a .js file (see js_json)."""
    for char, escape in (("<", "\\u003c"), (">", "\\u003e"), ("&", "\\u0026"),
                         ("\u2028", "\\u2028"), ("\u2029", "\\u2029")):
        text = text.replace(char, escape)
    return text


def _finite(value):
    """Non-finite numbers (a PSNR of inf for identical images) become strings; JSON has no Infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def url_to(target: Path, start: Path) -> str:
    """A relative URL from the directory `start` to the file `target` (quoted: ids may hold '#', '?' or '%')."""
    target, start = os.path.abspath(target), _absolute(start)
    inside = target.startswith(start.rstrip(os.sep) + os.sep)  # most of a report's links: no walk up needed
    rel = target[len(start.rstrip(os.sep)) + 1:] if inside else os.path.relpath(target, start)
    return quote(rel.replace(os.sep, "/"), safe="/")


_absolute = functools.lru_cache(maxsize=64)(os.path.abspath)  # a report links from a few folders, thousands of times


def heat_gradient() -> str:
    """The CSS gradient of the heat-map scale, from the same stops as the PNGs."""
    stops = ", ".join(f"{hex_colour(rgb)} {p * 100:.1f}%" for p, rgb in HEAT_STOPS)
    return f"linear-gradient(to right, {stops})"


def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.PackageLoader("glconform.report", "templates"),
                              autoescape=True, undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True)


def _write(batch: AtomicBatch, path: Path, data: str | bytes) -> None:
    """Every file the report writes goes through its batch: atomic and durable when the batch commits, so a
    report that failed midway leaves no half-written file."""
    if isinstance(data, str):
        batch.write_text(path, data)
    else:
        batch.write_bytes(path, data)


def _copy_static(dest: Path, batch: AtomicBatch) -> None:
    static = resources.files("glconform.report") / "static"
    for name in STATIC_FILES:
        _write(batch, dest / name, (static / name).read_bytes())


def _publish(batch: AtomicBatch, files: Path) -> None:
    """Commit the batch, then remove what an earlier build left in our own folder `files` that this one did not
    write (another run's extra results, temporary files of a build that was killed)."""
    keep = set(batch.commit())
    for path in sorted(files.rglob("*"), reverse=True):  # files before the folders that hold them
        if path.is_dir():
            if not any(path.iterdir()):
                path.rmdir()
        elif path not in keep:
            path.unlink()


class RunImages:
    """The run's images as a report reads them: each file read and packed once while its scene is being
    reported (every backend's result of a scene shares the reference image, and an identical result shares it as
    its actual image). Results are reported scene by scene, so only one scene's images are held."""

    def __init__(self, run: Run):
        self.run, self.scene_id = run, None
        self.images: dict[tuple[str, str], tuple[np.ndarray | None, str | None]] = {}
        self.planes: dict[tuple[str, str], dict | None] = {}
        self.urls: dict[str, str] = {}  # run-relative image path -> its URL (a reference image serves many results)

    def start_scene(self, scene_id: str) -> None:
        if scene_id != self.scene_id:
            self.scene_id, self.images, self.planes = scene_id, {}, {}

    def read(self, r: SceneResult, kind: str, warnings: list[str]) -> np.ndarray | None:
        rel = r.images.get(kind)
        if not rel:
            return None
        key = (rel, "categories" if kind == "categories" else "rgba")
        if key not in self.images:
            try:
                image, _ = read_image(self.run.run_dir / rel, channels=None if kind == "categories" else 4)
                self.images[key] = (image[..., 0] if kind == "categories" else image), None
            except ImageFileError as e:
                self.images[key] = None, str(e)
        image, error = self.images[key]
        if error is not None:
            warnings.append(f"{kind} image: {error}")
        return image

    def url(self, rel: str, out_dir: Path) -> str:
        if rel not in self.urls:
            self.urls[rel] = url_to(os.path.join(self.run.run_dir, rel), out_dir)
        return self.urls[rel]

    def plane(self, r: SceneResult, kind: str, image: np.ndarray | None) -> dict | None:
        key = (r.images.get(kind), kind == "categories")
        if image is None:
            return None
        if key not in self.planes:
            self.planes[key] = _plane(image)
        return self.planes[key]


def _plane(image: np.ndarray | None) -> dict | None:
    if image is None:
        return None
    return {"width": int(image.shape[1]), "height": int(image.shape[0]), "data": pack_plane(image)}


def scene_detail(run: Run, n: int, r: SceneResult, out_dir: Path, run_images: RunImages,
                 scene_files: dict[str, str] | None = None) -> dict:
    """Everything the scene panel shows for result n (the page draws its heat map and category overlay from the
    planes, as images.heat_map and images.category_overlay do).
    scene_files: scene id -> URL of the scene's JSON, written once per scene and linked from every result of it
    (lit scenes carry thousands of vertices: embedding them per result would repeat them per backend)."""
    warnings: list[str] = []
    run_images.start_scene(r.scene_id)
    expected = run_images.read(r, "expected", warnings)
    actual = run_images.read(r, "actual", warnings)
    categories = run_images.read(r, "categories", warnings)
    images: dict[str, str] = {}
    for kind, image in (("expected", expected), ("actual", actual)):
        if image is not None:
            images[kind] = run_images.url(r.images[kind], out_dir)
    heat_max = None  # the page draws the heat map (and the category overlay) from the planes, as heat_map does
    if expected is not None and actual is not None:
        if r.images["expected"] == r.images["actual"]:
            heat_max = 0  # the run wrote one file for both: identical pixels, no heat map
        elif expected.shape == actual.shape:
            heat_max = int(difference_magnitude(expected, actual).max(initial=0))
        else:
            warnings.append(f"reference is {expected.shape[1]}x{expected.shape[0]}, actual is "
                            f"{actual.shape[1]}x{actual.shape[0]}: no difference map")
    elif r.images.get("difference") and (run.run_dir / r.images["difference"]).is_file():  # older runs wrote one
        images["difference"] = url_to(run.run_dir / r.images["difference"], out_dir)
    map_counts = category_counts(categories) if categories is not None else {}
    linked = scene_files is not None and r.scene_id in scene_files
    scene = run.scenes.get(r.scene_id) or {}
    planes = {kind: run_images.plane(r, kind, image)
              for kind, image in (("expected", expected), ("actual", actual), ("categories", categories))}
    return {"n": n, "result": r.to_dict(), "scene": None if linked else run.scenes.get(r.scene_id),
            "scene_file": scene_files.get(r.scene_id) if linked else None, "images": images,
            "heat_max": heat_max, "map_counts": map_counts, "warnings": warnings,
            "description": scene.get("description", ""), "bits": subpixel_bits(run, r), "planes": planes}


def subpixel_bits(run: Run, r: SceneResult) -> dict:
    """The reference's subpixel bits (what the expected image was rendered with) and the backend's own declared
    GL_SUBPIXEL_BITS, kept apart: a backend without subpixel precision is compared against an 8-bit reference."""
    declared = next((b.get("subpixel_bits") for b in run.backends if b["name"] == r.backend), None)
    ref = r.stats.get("reference_bits") if isinstance(r.stats, dict) else None
    return {"reference": int(ref) if isinstance(ref, (int, float)) else None,
            "backend": int(declared) if isinstance(declared, (int, float)) else None}


class Extras:
    """The per-scene parts of a result's detail that need the scene itself: the geometry overlay (one per scene,
    reference bits and tie band) and the repro program (for results of Mesa backends that differ)."""

    def __init__(self, run: Run, out_dir: Path, files: Path, batch: AtomicBatch, scenes: dict | None,
                 scene_numbers: dict[str, int]):
        """scene_numbers: scene id -> its number in the report, which names its geometry files (the same files
        whichever process writes them)."""
        self.run, self.out_dir, self.files, self.batch = run, out_dir, files, batch
        self.scenes: dict[str, object] = dict(scenes or {})
        self.scene_numbers = scene_numbers
        self.geometry: dict[tuple, str | None] = {}
        self._per_scene: dict[str, int] = {}  # geometry files written per scene

    def scene(self, scene_id: str):
        if scene_id not in self.scenes:
            data = self.run.scenes.get(scene_id)
            try:
                self.scenes[scene_id] = scene_from_dict(data) if data else None
            except (ValueError, TypeError, KeyError):
                self.scenes[scene_id] = None
        return self.scenes[scene_id]

    def overlay(self, r: SceneResult, bits: int | None) -> str | None:
        """The URL of the geometry file of the result's scene, reference bits and tie band, written once per
        such triple (every backend at those bits shares it); None for identical passes, which have nothing to
        look at, for results without an image (skips, errors) and for scenes the run did not record."""
        if (r.verdict == PASS and not r.counts) or not (r.images.get("expected") or r.images.get("actual")):
            return None  # an identical pass, or a skip or error with no image to draw the geometry over
        band = r.tolerance.get("tie_band_px") if isinstance(r.tolerance, dict) else None
        key = (r.scene_id, bits or 8, band)
        if key not in self.geometry:
            scene = self.scene(r.scene_id)
            if scene is None:
                self.geometry[key] = None
            else:
                number = self._per_scene[r.scene_id] = self._per_scene.get(r.scene_id, -1) + 1
                path = self.files / "geometry" / f"{self.scene_numbers[r.scene_id]}-{number}.js"
                url = url_to(path, self.out_dir)
                _write(self.batch, path, f"glconform.registerGeometry({js_json(url)},"
                                         f"{js_json(scene_geometry(scene, bits or 8, band))});\n")
                self.geometry[key] = url
        return self.geometry[key]

    def repro(self, n: int, r: SceneResult, scene_file: str | None) -> tuple[str | None, str | None]:
        """(URL of the repro program, None) for a failing result of a Mesa backend; (None, the `glconform repro`
        command that writes one, run in the report's folder) for its other results with differing pixels, which
        are rarely reported upstream and would cost a program each; (None, None) otherwise."""
        scene = self.scene(r.scene_id)
        if scene is None or not r.counts:
            return None, None
        try:
            repro_target(r.backend)
        except ReproError:
            return None, None
        x, y = finding_pixel(r, scene)
        if r.verdict != FAIL:
            if scene_file is None:
                return None, None
            path = Path(os.path.relpath(self.files / "scenes", self.out_dir)) / Path(scene_file).name
            return None, shlex.join(["glconform", "repro", path.as_posix(), "--backend", r.backend,
                                     "--at", f"{x},{y}", "--out", "repro.c"])
        try:
            source = repro_program(scene, r.backend, x, y, note=r.message[:300])
        except ReproError:
            return None, None
        path = self.files / "repro" / f"{n}.c"
        _write(self.batch, path, source)
        return url_to(path, self.out_dir), None


def finding_pixel(r: SceneResult, scene) -> tuple[int, int]:
    """Where a repro looks: the verdict's worst pixel, else the first pixel of the first finding, else the centre."""
    if isinstance(r.worst, dict) and "x" in r.worst:
        return int(r.worst["x"]), int(r.worst["y"])
    for f in r.findings:
        if f.get("pixels"):
            return int(f["pixels"][0][0]), int(f["pixels"][0][1])
    return scene.width // 2, scene.height // 2


def page_context(run: Run) -> dict:
    """The values index.html is rendered from."""
    return {"run": {"id": run.run_id, "created": run.created, "dir": str(run.run_dir)},
            "backends": backends_table(run), "matrix": conformance_matrix(run),
            "categories": [{**c, "colour": hex_colour(CATEGORY_COLOURS[c["name"]])} for c in category_totals(run)],
            "result_count": len(run.results), "files": FILES_DIR,
            "verdict_keys": [(key, verdict) for verdict, key in VERDICT_KEYS.items()],
            "expectations": [e for e in EXPECTATIONS if e],
            "rules": sorted({f.get("rule", "") for r in run.results for f in r.findings if f.get("rule")})}


REPORT_PART_RESULTS = 250  # results, at least, in a part of a report's per-result files made side by side
PARTS_PER_JOB = 6  # parts per process: the processes finish close together


@dataclass
class ReportPlace:
    """Where a report's files go and what every result links to: its folder (out_dir), its own files' folder
    (files), the scenes' JSON (scene id -> URL), the scenes' numbers (scene id -> number) and their data files'
    (scene id -> number, model.detail_files)."""
    out_dir: Path
    files: Path
    scene_files: dict[str, str]
    scene_numbers: dict[str, int]
    detail_files: dict[str, int]


def build_report(run_dir: Path, out_dir: Path | None = None, scenes: dict | None = None,
                 jobs: int = 1, recorded: dict | None = None, scene_json: dict[str, str] | None = None,
                 part_workers=None) -> Path:
    """Build the HTML report of a run (a directory holding results.json, or that file); returns index.html.
    The report goes into the run directory unless out_dir is given. scenes: the Scene objects the run's
    results.json recorded, by id, when the caller has them (the run that just wrote it): they spare parsing the
    recorded scenes again. jobs: processes that make the per-result files side by side, each given at least
    REPORT_PART_RESULTS results (the commands pass one per CPU; a script that passes more than 1 needs the
    `if __name__ == "__main__":` guard of Python's spawned processes); the files are the same either way.
    recorded: the content of the run's results.json, when the caller has just written it (run.RunSummary.recorded),
    which spares reading it back (tens of MB for a default run); scene_json: its scenes' JSON texts by id as
    results.json holds them (run.RunSummary.scene_json), written as they are instead of encoded again.
    part_workers: start_part_workers(jobs), started by the caller ahead of time (it shuts them down)."""
    run = load_run(run_dir) if recorded is None else run_from_record(results_path(run_dir), recorded)
    out_dir = Path(out_dir) if out_dir is not None else run.run_dir
    out_dir.mkdir(parents=True, exist_ok=True)
    files = out_dir / FILES_DIR
    parts = scene_parts(run, jobs)
    # a failure or Ctrl-C discards the batch: the previous report stays; the pool's processes start (import) while
    # this one writes the scenes
    with AtomicBatch() as batch, _part_pool(jobs if len(parts) > 1 else 1, part_workers) as pool:
        _copy_static(files / "static", batch)
        place = ReportPlace(out_dir, files, _write_scenes(run, out_dir, files, batch, scene_json or {}),
                            {sid: k for k, sid in enumerate(sorted(run.scenes))}, detail_files(run))
        _write_parts(run, parts, place, scenes, batch, pool, jobs - 1)
        _write_index(run, out_dir, files, batch)
    return out_dir / "index.html"


def start_part_workers(jobs: int):
    """The processes build_report(jobs=jobs) makes its parts with (jobs - 1 of them; None for fewer than 2 jobs),
    started now (spawned: this process may hold GL or thread state that a fork would copy). The caller shuts
    them down (shutdown())."""
    if jobs < 2:
        return None
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from ..run.workers import sigint_ignored
    pool = ProcessPoolExecutor(jobs - 1, mp_context=multiprocessing.get_context("spawn"))
    with sigint_ignored():  # a Ctrl-C is this process's to handle (it shuts the pool down)
        for _ in range(jobs - 1):
            with contextlib.suppress(Exception):  # a pool that cannot start: the parts are made here
                pool.submit(_started)
    return pool


@contextlib.contextmanager
def _part_pool(jobs: int, given=None):
    """`given` (start_part_workers'), else start_part_workers(jobs), shut down after; None for fewer than 2 jobs."""
    if jobs < 2:
        yield None
    elif given is not None:
        yield given
    else:
        with start_part_workers(jobs) as pool:
            yield pool


def _started() -> None:
    """A pool process's first call: unpickling it imports this module there."""


def _write_index(run: Run, out_dir: Path, files: Path, batch: AtomicBatch) -> None:
    """The page's index (index.js) and the page itself, last, then the batch committed (_publish)."""
    index = report_index(run)
    index["category_colours"] = {name: hex_colour(CATEGORY_COLOURS[name]) for name in CATEGORIES}
    index["heat_gradient"] = heat_gradient()
    index["heat_floor"] = HEAT_FLOOR
    index["heat_stops"] = [[position, list(rgb)] for position, rgb in HEAT_STOPS]  # the page draws heat maps
    index["overlay"] = {"grey": OVERLAY_GREY, "gain": OVERLAY_GAIN, "luma": list(LUMA_WEIGHTS)}
    # pixels in these categories do not fail a scene: "next worst pixel" visits them after the failing ones
    index["lenient_categories"] = [CATEGORY_INDEX["match"], CATEGORY_INDEX["diamond-exit: allowed"]]
    _write(batch, files / "index.js", f"glconform.registerIndex({js_json(index)});\n")
    _write(batch, out_dir / "index.html", _environment().get_template("index.html").render(**page_context(run)))
    _publish(batch, files)


def scene_parts(run: Run, jobs: int) -> list[list[int]]:
    """The results' numbers in scene order (every backend's result of a scene together, so each image is read
    once), cut at scene boundaries into parts of at least REPORT_PART_RESULTS results: one part for one job, else
    PARTS_PER_JOB parts per job (taken as each process is free, so a process that starts late takes fewer)."""
    order = sorted(range(len(run.results)), key=lambda k: run.results[k].scene_id)
    count = max(1, min(jobs * PARTS_PER_JOB if jobs > 1 else 1, len(order) // REPORT_PART_RESULTS))
    parts, start = [], 0
    for k in range(1, count + 1):
        cut = k * len(order) // count
        while 0 < cut < len(order) and run.results[order[cut]].scene_id == run.results[order[cut - 1]].scene_id:
            cut += 1
        if cut > start:
            parts.append(order[start:cut])
            start = cut
    return parts


def _write_parts(run: Run, parts: list[list[int]], place: ReportPlace, scenes: dict | None, batch: AtomicBatch,
                 pool, workers: int) -> None:
    """The per-result files of every part. With several parts and a pool (_part_pool) of `workers` processes,
    they take parts from the front while this one takes them from the back; the files a worker wrote are
    adopted by this batch. A part whose worker cannot start or dies is made here."""
    todo = collections.deque(parts)
    if len(todo) <= 1 or pool is None:
        while todo:
            _write_here(run, todo.popleft(), place, scenes, batch)
        return
    running: dict = {}
    try:
        _take_parts(run, todo, running, pool, place, scenes, batch, workers)
    except BaseException:  # the files of parts still in flight go into the batch, which discards them
        for future in running:
            with contextlib.suppress(BaseException):
                batch.adopt(future.result())
        raise


def _take_parts(run: Run, todo: collections.deque, running: dict, pool, place: ReportPlace, scenes: dict | None,
                batch: AtomicBatch, workers: int) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool
    while todo or running:
        while todo and len(running) < workers:  # one part in flight per worker
            part = todo.popleft()
            try:
                running[pool.submit(_write_part, *_part_arguments(run, part, place, scenes))] = part
            except BrokenProcessPool:
                _write_here(run, part, place, scenes, batch)
        if todo:
            _write_here(run, todo.pop(), place, scenes, batch)
        done = [f for f in running if f.done()] if todo else wait(running, return_when=FIRST_COMPLETED)[0]
        for future in done:
            part = running.pop(future)
            try:
                batch.adopt(future.result())
            except BrokenProcessPool:
                _write_here(run, part, place, scenes, batch)


def _write_here(run: Run, part: list[int], place: ReportPlace, scenes: dict | None, batch: AtomicBatch) -> None:
    _write_results(run, part, [run.results[n] for n in part], place, scenes, batch)


def _part_arguments(run: Run, part: list[int], place: ReportPlace, scenes: dict | None) -> tuple:
    """What a worker needs of the run for one part: its results and scenes only (pickled to the worker)."""
    results = [run.results[n] for n in part]
    ids = {r.scene_id for r in results}
    own = Run(run.run_dir, run.run_id, run.created, run.backends, [],
              {sid: run.scenes[sid] for sid in ids if sid in run.scenes})
    return own, part, results, place, {sid: scenes[sid] for sid in ids if sid in scenes} if scenes else None


def _write_part(run: Run, numbers: list[int], results: list[SceneResult], place: ReportPlace,
                scenes: dict | None) -> dict[Path, Path]:
    """_write_results in a worker process: the files written (destination -> temporary file), for the batch of
    the process that builds the report to commit; an error removes them."""
    with AtomicBatch() as batch:
        _write_results(run, numbers, results, place, scenes, batch)
        return batch.detach()


def _write_results(run: Run, numbers: list[int], results: list[SceneResult], place: ReportPlace,
                   scenes: dict | None, batch: AtomicBatch) -> None:
    """Each result's detail (scene_detail) with its geometry and repro program, in
    the data file of its scene (one per scene: results come scene by scene); results[i] is result numbers[i] of
    the run."""
    extras = Extras(run, place.out_dir, place.files, batch, scenes, place.scene_numbers)
    run_images = RunImages(run)
    lines: list[str] = []
    for k, (n, r) in enumerate(zip(numbers, results)):
        detail = scene_detail(run, n, r, place.out_dir, run_images, place.scene_files)
        detail["geometry_file"] = extras.overlay(r, detail["bits"]["reference"])
        detail["repro"], detail["repro_command"] = extras.repro(n, r, place.scene_files.get(r.scene_id))
        lines.append(f"glconform.registerDetail({n},{js_json(detail)});\n")
        if k + 1 == len(results) or results[k + 1].scene_id != r.scene_id:
            _write(batch, place.files / "data" / f"{place.detail_files[r.scene_id]}.js", "".join(lines))
            lines = []


def _write_scenes(run: Run, out_dir: Path, files: Path, batch: AtomicBatch, texts: dict[str, str]) -> dict[str, str]:
    """Each scene's JSON (for people and tools: glconform repro takes it) and script (for the page: file://
    cannot fetch) once; returns scene id -> the JSON's URL. texts: scene id -> its JSON text where the caller
    has it (as results.json encodes it, which is how it is encoded here otherwise)."""
    scene_files = {}
    for k, (scene_id, scene) in enumerate(sorted(run.scenes.items())):
        path = files / "scenes" / f"{k}.json"
        text = texts.get(scene_id) or json.dumps(scene, separators=(",", ":"), allow_nan=False)  # finite numbers
        text = script_safe(text)  # encoded once: script-safe JSON is still JSON
        _write(batch, path, text)
        _write(batch, files / "scenes" / f"{k}.js",
               f"glconform.registerScene({js_json(url_to(path, out_dir))},{text});\n")
        scene_files[scene_id] = url_to(path, out_dir)
    return scene_files


def run_label(k: int) -> str:
    """The folder and column name of the k-th run of a multi-run report: a, b, c, ... (then run-27, ...)."""
    return chr(ord("a") + k) if k < 26 else f"run-{k + 1}"


def _permalink(label: str, r: SceneResult) -> str:
    return f"{label}/index.html#" + urlencode({"open": r.scene_id, "on": r.backend}, quote_via=quote)


def _change_row(c: ch.Change, labels: tuple[str, str], runs: tuple[Run, Run], out_dir: Path, files: Path,
                mask_name: str, batch: AtomicBatch) -> dict:
    a, b = c.a, c.b
    row = {"kind": c.kind, "id": c.scene_id, "backend": c.backend, "family": c.family,
           "a": a.verdict if a else "", "b": b.verdict if b else "",
           "ax": a.expectation if a else "", "bx": b.expectation if b else "",
           "message": (b or a).message[:300], "scene_changed": c.scene_changed,
           "tolerance_changed": bool(a and b and a.tolerance != b.tolerance),
           "a_link": _permalink(labels[0], a) if a else "", "b_link": _permalink(labels[1], b) if b else "",
           "pixels": None, "max_step": None, "note": "", "a_image": "", "b_image": "", "mask": ""}
    for side, run, r in (("a", runs[0], a), ("b", runs[1], b)):
        path = run.run_dir / r.images["actual"] if r and r.images.get("actual") else None
        if path is not None and path.is_file():
            row[f"{side}_image"] = url_to(path, out_dir)
    if c.image is not None:
        row.update(pixels=c.image.pixels, max_step=c.image.max_step, note=c.image.note)
    row["pixels_text"] = ("identical pixels, tolerance changed" if c.kind == ch.TOLERANCE_CHANGED else
                          f"{row['pixels']} px, max step {row['max_step']}" if row["pixels"] is not None else
                          row["note"])
    if c.image is not None and c.image.mask is not None:
        painted = category_overlay(c.image.mask.astype(np.uint8), c.image.base)
        painted[c.image.mask, :3] = CHANGE_COLOUR
        write_image(files / mask_name, painted, batch=batch)
        row["mask"] = url_to(files / mask_name, out_dir)
    return row


def _history_matrix(runs: list[Run], steps: list[list[ch.Change]]) -> dict:
    """Backends x families (a row per backend and family, the backend's total first) with a column per run: each
    run's verdict counts, and from the second run on the regressions and fixes against the run before."""
    backends: list[str] = []
    families: list[str] = []
    for run in runs:
        backends += [b for b in backend_names(run) if b not in backends]
        families += [f for f in sorted({r.family for r in run.results}) if f not in families]
    families.sort()
    cells = {}
    for k, run in enumerate(runs):
        for r in run.results:
            for fam in (r.family, ""):
                cell = cells.setdefault((fam, r.backend, k), {**empty_cell(), "regression": 0, "fix": 0})
                add_to_cell(cell, r)
    for k, changes in enumerate(steps, start=1):
        for c in changes:
            if c.kind in (ch.REGRESSION, ch.FIX):
                for fam in (c.family, ""):
                    cell = cells.setdefault((fam, c.backend, k), {**empty_cell(), "regression": 0, "fix": 0})
                    cell[c.kind] += 1
    empty = {**empty_cell(), "regression": 0, "fix": 0}
    rows = [{"backend": b, "family": fam or "all families", "key": fam, "first": not fam,
             "cells": [{"run": k, **cells.get((fam, b, k), empty)} for k in range(len(runs))]}
            for b in backends for fam in [""] + families if any((fam, b, k) in cells for k in range(len(runs)))]
    return {"backends": backends, "runs": len(runs), "rows": rows}


def build_history(run_dirs: list[Path], out_dir: Path) -> Path:
    """One page over any number of runs, in the order given (oldest first): a matrix of backends x families with
    a column per run, and what changed between each run and the one before it (regressions, fixes, tolerance and
    expectation changes, changed images; added and removed results as counts), with the full report of every run
    beside it (out_dir/a, out_dir/b, ...). Returns the page."""
    if len(run_dirs) < 2:
        raise ReportError("a multi-run report needs at least two runs")
    runs = [load_run(d) for d in run_dirs]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    labels = [run_label(k) for k in range(len(runs))]
    for label, d in zip(labels, run_dirs):
        build_report(results_path(d), out_dir / label)
    files = out_dir / FILES_DIR
    with AtomicBatch() as batch:  # a failure or Ctrl-C discards it: the previous report stays
        _copy_static(files / "static", batch)
        steps, pairs = [], []
        for k in range(1, len(runs)):
            found, counts = ch.compare_runs(runs[k - 1], runs[k])
            steps.append(found)
            listed = [c for c in found if c.kind in ch.LISTED_KINDS]
            rows = [_change_row(c, (labels[k - 1], labels[k]), (runs[k - 1], runs[k]), out_dir, files,
                                f"{k}-{j}-change.png", batch) for j, c in enumerate(listed)]
            _write(batch, files / f"changes-{k}.js", f"glconform.registerChanges({k},{js_json(rows)});\n")
            pairs.append({"k": k, "a": labels[k - 1], "b": labels[k], "counts": counts,
                          "by_backend": ch.changes_by_backend(found),
                          "backends": ch.backend_changes(runs[k - 1], runs[k]),
                          "scene_changes": sum(c.scene_changed for c in found)})
        html = _environment().get_template("compare.html").render(
            runs=[{"label": label, "id": r.run_id, "created": r.created, "dir": str(r.run_dir),
                   "count": len(r.results)} for label, r in zip(labels, runs)],
            pairs=pairs, kinds=ch.CHANGE_KINDS, listed=ch.LISTED_KINDS, matrix=_history_matrix(runs, steps),
            verdict_keys=[(key, verdict) for verdict, key in VERDICT_KEYS.items()], files=FILES_DIR)
        page = out_dir / "index.html"
        _write(batch, page, html)
        _publish(batch, files)
    return page


def build_comparison(run_a: Path, run_b: Path, out_dir: Path) -> Path:
    """What changed from run A to run B: the multi-run report of two runs."""
    return build_history([run_a, run_b], out_dir)
