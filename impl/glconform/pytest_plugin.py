"""pytest plugin (entry point `pytest11`): conformance runs of the scene families against backends.

The suite ships as the package glconform.conformance: `pytest --pyargs glconform.conformance` in any directory. A test
module opts in by setting `FAMILY = "<family>"` and taking the `glconform_case` fixture; the plugin parametrizes it
with every scene of the family on every selected backend (ids `<backend>:<scene id>`), marks it with the family's
marker, and, with --glconform-report, writes images and one merged results.json plus the HTML report (also under
pytest-xdist: each worker appends its results to a part file; the controller merges them at the end). Options are
prefixed `--glconform-`; short aliases are added only where no other plugin took the name.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from .compare.tolerance import tolerance_options, tolerance_overrides

FAMILY_MARKERS = {"lines": "line scan conversion (diamond exit)", "triangles": "polygon rasterization",
                  "lighting": "fixed-function lighting", "examples": "the example scenes"}


def _seconds(text: str) -> float:
    import argparse
    from .run.store import parse_timeout
    try:
        return parse_timeout(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


PREFIX = "--glconform-"
# Every option: its name after PREFIX and its argparse attributes. Each also answers to its short name (the same
# without the prefix) when no other plugin or conftest has registered that name.
OPTIONS = {
    "backend": dict(action="append", default=[], metavar="SPEC",
                    help="backend to check (repeatable; default: every available embedded backend)"),
    "family": dict(action="append", default=[], metavar="NAME", help="only these scene families (repeatable)"),
    "report": dict(default=None, metavar="DIR", help="write results, images and the HTML report here"),
    "references": dict(default=None, metavar="DIR",
                       help="compare with the golden references in DIR (default: [tool.glconform] references of "
                            "the project's pyproject.toml; none: the reference renders live)"),
    "expectations": dict(default=None, metavar="DIR",
                         help="known-failure files (default: [tool.glconform] expectations, else "
                              "./glconform-expectations)"),
    "update-references": dict(action="store_true", help="rewrite changed or missing goldens first"),
    "scene-timeout": dict(type=_seconds, default=None, metavar="SECONDS",
                          help="how long one scene may take on a backend before it is an error"),
    "update-expectations": dict(action="store_true",
                                help="write each backend's expectations file from this run's failures"),
    # the tolerance's gates, from the Tolerance dataclass (compare.tolerance.tolerance_options: one source)
    **{flag[2:]: kwargs for _, flag, kwargs in tolerance_options()},
}
GROUP = "glconform"


def _dest(name: str) -> str:
    return "glconform_" + name.replace("-", "_")


def _option(config, name: str):
    return config.getoption(_dest(name))


def pytest_addoption(parser):
    group = parser.getgroup(GROUP, "glconform conformance runs")
    for name, attrs in OPTIONS.items():
        group.addoption(PREFIX + name, dest=_dest(name), **attrs)


@pytest.hookimpl(wrapper=True)
def pytest_load_initial_conftests(early_config, parser, args):
    """Once every plugin and initial conftest has added its options: the short names nobody else took."""
    result = yield
    taken = {n for group in parser._groups for option in group.options for n in option.names()}
    group = parser.getgroup(GROUP)
    for name, attrs in OPTIONS.items():
        if f"--{name}" not in taken:
            group.addoption(f"--{name}", dest=_dest(name), **{**attrs, "help": f"short for {PREFIX}{name}"})
    return result


def _check_selection(config) -> None:
    """Unknown --family or --backend names are one usage error, not an all-skipped run or a failure per test."""
    from .run.selection import SelectionError, check_backend_names, check_family_names
    try:
        check_family_names(_option(config, "family") or [])
        check_backend_names(_option(config, "backend") or [])
    except SelectionError as e:
        raise pytest.UsageError(f"glconform: {e}") from None


def pytest_configure(config):
    _check_selection(config)
    for name, doc in FAMILY_MARKERS.items():
        config.addinivalue_line("markers", f"{name}: glconform {doc} scenes")
    config.addinivalue_line("markers", "conformance: a glconform conformance case")
    if _option(config, "update-references") and _paths(config).references is None:
        raise pytest.UsageError(f"glconform: {PREFIX}update-references: no golden store; give {PREFIX}references DIR "
                                "(or references in [tool.glconform] of pyproject.toml)")
    report = _option(config, "report")
    if report and not hasattr(config, "workerinput"):
        # before any xdist worker starts: parts left by an earlier run with more workers must not be merged
        for part in (Path(report) / "parts").glob("*.jsonl"):
            part.unlink()


def _paths(config):
    """The run's paths (run.paths), from the options and the directory pytest was invoked in."""
    from .run.paths import Paths
    cached = getattr(config, "_glconform_paths", None)
    if cached is None:
        cached = config._glconform_paths = Paths.resolve(_option(config, "references"),
                                                         _option(config, "expectations"),
                                                         start=config.invocation_params.dir)
    return cached


def _backend_names(config) -> list[str]:
    names = _option(config, "backend")
    if names:
        return names
    from .run import default_backend_names
    cached = getattr(config, "_glconform_defaults", None)
    if cached is None:
        cached = config._glconform_defaults = default_backend_names()
    return cached


def _scenes_for(family: str):
    from .run import suite_scenes
    try:
        return suite_scenes([family])
    except ValueError as e:  # an unknown family or an empty selection: the command line is wrong
        raise pytest.UsageError(f"glconform: {e}") from None


def pytest_generate_tests(metafunc):
    if "glconform_case" not in metafunc.fixturenames:
        return
    family = getattr(metafunc.module, "FAMILY", None)
    if family is None:
        raise pytest.UsageError(f"{metafunc.module.__name__} takes glconform_case but sets no FAMILY")
    wanted = _option(metafunc.config, "family")
    scenes = [] if wanted and family not in wanted else _scenes_for(family)
    params = [(b, s) for b in _backend_names(metafunc.config) for s in scenes]
    metafunc.parametrize("glconform_case", params, ids=[f"{b}:{s.id}" for b, s in params], indirect=True)


def pytest_collection_modifyitems(config, items):
    for item in items:
        family = getattr(getattr(item, "module", None), "FAMILY", None)
        if family and "glconform_case" in getattr(item, "fixturenames", ()):
            item.add_marker(getattr(pytest.mark, family))
            item.add_marker(pytest.mark.conformance)


@dataclass
class ConformanceSession:
    config: object
    report_dir: Path | None
    references: Path | None  # None: the reference renders live
    expectations_dir: Path
    tolerance: dict
    opened: dict = field(default_factory=dict)
    results: list = field(default_factory=list)
    writer: object = None
    part: Path | None = None
    store: object = None  # the golden store (None: the reference renders live)
    hashes: dict = field(default_factory=dict)  # scene id -> content hash, computed once per session
    updated: set = field(default_factory=set)  # scene ids whose goldens --glconform-update-references refreshed

    def __post_init__(self):
        if self.references is not None:
            from .run.golden import GoldenStore
            # --glconform-update-references writes a scene's goldens before its first test reads them; a golden
            # is decoded once per process while its file is unchanged (run.golden._read_golden)
            self.store = GoldenStore(self.references)

    def scene_hash(self, scene) -> str:
        if scene.id not in self.hashes:
            from .scene import scene_hash
            self.hashes[scene.id] = scene_hash(scene)
        return self.hashes[scene.id]

    def update_goldens(self, scene) -> None:
        """--glconform-update-references: a scene's goldens are refreshed once, before its first test compares."""
        if scene.id not in self.updated:
            self.store.update([scene], "changed")
            self.updated.add(scene.id)

    def backend(self, name: str):
        if name not in self.opened:
            from .run import open_backends
            timeout = _option(self.config, "scene-timeout")
            opened = self.opened[name] = open_backends([name], self.expectations_dir, timeout)[0]
            self._append({"backend": opened.info.to_dict() if opened.info else None, "name": opened.name,
                          "error": opened.error})
        return self.opened[name]

    def _append(self, item: dict) -> None:
        if self.part is not None:
            with self.part.open("a") as f:
                f.write(json.dumps(item) + "\n")

    def record(self, result, scene) -> None:
        self.results.append(result)
        self._append({"result": result.to_dict()})

    def close(self) -> None:
        for opened in self.opened.values():
            if opened.backend is not None:
                opened.backend.close()


def _worker_id(config) -> str:
    return getattr(config, "workerinput", {}).get("workerid", "main")


@pytest.fixture(scope="session")
def glconform_session(request):
    config = request.config
    paths = _paths(config)
    report = _option(config, "report")
    tol = tolerance_overrides(lambda name: _option(config, name))
    session = ConformanceSession(config, Path(report).resolve() if report else None, paths.references,
                                 paths.expectations, tol)
    if session.report_dir is not None:
        from .run import RunWriter
        session.writer = RunWriter(session.report_dir)
        parts = session.report_dir / "parts"
        parts.mkdir(parents=True, exist_ok=True)
        session.part = parts / f"{_worker_id(config)}.jsonl"
        session.part.write_text("")
    yield session
    session.close()
    if session.writer is not None:
        session.writer.sync()  # the image folders' entries made durable, once each
    if _option(config, "update-expectations"):
        _update_expectations(session)


def _update_expectations(session: ConformanceSession) -> None:
    from .run.expectations import update_from_results
    previous = {name: o.expectations for name, o in session.opened.items() if o.expectations is not None}
    update_from_results(session.expectations_dir, session.results, previous)


class ConformanceCase:
    def __init__(self, session: ConformanceSession, backend: str, scene):
        self.session, self.backend_name, self.scene = session, backend, scene

    def check(self):
        from .compare.verdict import ERROR, FAIL, SKIP
        from .run.expectations import EXPECTED_FAILURE
        from .run import evaluate
        session = self.session
        if session.store is not None and _option(session.config, "update-references"):
            session.update_goldens(self.scene)
        opened = session.backend(self.backend_name)
        result = evaluate(self.scene, opened, session.store, session.writer, session.tolerance,
                          session.scene_hash(self.scene))
        session.record(result, self.scene)
        if result.verdict == SKIP:
            pytest.skip(result.message)
        if result.verdict in (FAIL, ERROR):
            if result.expectation == EXPECTED_FAILURE:
                # the message says it all: without pytrace pytest does not format (and parse the source of) the
                # traceback of every known failure
                raise pytest.xfail.Exception(
                    f"known failure ({opened.expectations.reason(self.scene.id)}): {result.message}", pytrace=False)
            pytest.fail(f"{self.backend_name} {self.scene.id}: {result.message}", pytrace=False)
        return result


@pytest.fixture
def glconform_case(request, glconform_session):
    backend, scene = request.param
    return ConformanceCase(glconform_session, backend, scene)


def pytest_sessionfinish(session, exitstatus):
    config = session.config
    report = _option(config, "report")
    if not report or hasattr(config, "workerinput"):
        return  # xdist workers leave the merge to the controller
    report_dir = Path(report).resolve()
    parts = sorted((report_dir / "parts").glob("*.jsonl")) if (report_dir / "parts").is_dir() else []
    if not parts:
        return
    _merge_parts(report_dir, parts)


def _merge_parts(report_dir: Path, parts: list[Path]) -> None:
    from .backends.base import BackendInfo
    from .run.result import SceneResult
    from .run import OpenedBackend, RunWriter
    results, backends = [], {}
    for part in parts:
        for line in part.read_text().splitlines():
            item = json.loads(line) if line.strip() else {}
            if "result" in item:
                results.append(SceneResult.from_dict(item["result"]))
            elif "name" in item and item["name"] not in backends:
                info = BackendInfo.from_dict(item["backend"]) if item["backend"] else None
                backends[item["name"]] = OpenedBackend(item["name"], None, info, item["error"])
    scene_ids = {r.scene_id for r in results}
    scenes = {s.id: s for family in {r.family for r in results} for s in _scenes_for(family) if s.id in scene_ids}
    RunWriter(report_dir).finish(report_dir.name, list(backends.values()), results, scenes)
    from .report import build_report
    build_report(report_dir, jobs=os.cpu_count() or 1)
