"""What a report shows, as plain data: a run read back from results.json, the conformance matrix, the backends
table and the compact per-result index the page filters. The templates get exactly these values; nothing here
renders HTML or compares images."""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..backends.base import BackendInfo
from ..compare.verdict import CATEGORIES, ERROR, FAIL, PASS, PASS_ALLOWED, SKIP, VERDICTS
from ..run.expectations import EXPECTED_FAILURE, NEW_FAILURE, UNEXPECTED_PASS
from ..run.result import SceneResult

RESULTS_FILE = "results.json"
EXPECTATIONS = ("", NEW_FAILURE, EXPECTED_FAILURE, UNEXPECTED_PASS)
IMAGE_KINDS = ("expected", "actual", "difference", "categories")
FAILING = (FAIL, ERROR)

# Short keys for the matrix cells, in the order the page shows them.
VERDICT_KEYS = {PASS: "pass", PASS_ALLOWED: "allowed", FAIL: "fail", ERROR: "error", SKIP: "skip"}
# The one ordering of verdicts, best first (as piglit's summary orders statuses): a move down the list between two
# runs is a regression, a move up a fix. A skip is not on it (a change to or from skip enables or disables a test).
VERDICT_ORDER = (PASS, PASS_ALLOWED, FAIL, ERROR)
# "Worst first" in the result list: new failures, then the rest by verdict; expected failures and unexpected passes
# after the failures nobody has explained yet.
EXPECTATION_RANK = {NEW_FAILURE: 0, EXPECTED_FAILURE: 2, UNEXPECTED_PASS: 2.5}
VERDICT_RANK = {ERROR: 1, FAIL: 1, PASS_ALLOWED: 3, PASS: 4, SKIP: 5}
# Backends grouped by what they are, in triage order: the drivers someone ships first, the textbook algorithms
# (whose failures are the point of having them) and the reference last. Kinds not named here are adapters.
KIND_GROUPS = (("GL drivers", ("gl",)), ("plugins and exec adapters", ()), ("textbook algorithms", ("classic",)),
               ("reference", ("reference",)))
ADAPTER_GROUP = 1


def kind_group(kind: str) -> int:
    """The KIND_GROUPS index of a backend kind."""
    for i, (_, kinds) in enumerate(KIND_GROUPS):
        if kind in kinds:
            return i
    return ADAPTER_GROUP


def sub_family(scene_id: str) -> str:
    """The sub-family of a scene: the first two parts of its id (lines/octant1, triangles/fan)."""
    return "/".join(scene_id.split("/")[:2])


def vocabulary() -> dict:
    """The verdict and expectation vocabulary as the page reads it (one definition: compare/verdict.py, run/)."""
    return {"verdicts": list(VERDICTS), "failing": list(FAILING), "verdict_keys": VERDICT_KEYS,
            "verdict_rank": VERDICT_RANK, "expectation_rank": EXPECTATION_RANK,
            "expectations": {"new": NEW_FAILURE, "expected": EXPECTED_FAILURE, "unexpected": UNEXPECTED_PASS},
            "kind_groups": [name for name, _ in KIND_GROUPS]}

BACKEND_FIELDS = tuple(f.name for f in fields(BackendInfo))  # what a backend describes, in one place
MESSAGE_CHARS = 200  # the index keeps the start of each message; the full text is in the scene's data file


class ReportError(ValueError):
    """Results that cannot be reported; the message names the file, the field and what is allowed."""


@dataclass
class Run:
    """One run directory as written by a run: results.json plus the images it names."""

    run_dir: Path
    run_id: str
    created: str
    backends: list[dict]
    results: list[SceneResult]
    scenes: dict[str, dict] = field(default_factory=dict)


def results_path(path: str | Path) -> Path:
    """Accept a run directory or its results.json."""
    path = Path(path)
    return path / RESULTS_FILE if path.is_dir() else path


def load_run(path: str | Path) -> Run:
    """Read and check a run; every problem is a ReportError naming the file and the field."""
    file = results_path(path)
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ReportError(f"{file}: no such results file (give a run directory holding {RESULTS_FILE})") from None
    except OSError as e:
        raise ReportError(f"{file}: cannot read: {e.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ReportError(f"{file}: not valid JSON: {e}") from None
    return run_from_record(file, data)


def run_from_record(file: Path, data) -> Run:
    """A run from the content of its results file `file` (as read, or as the run that wrote it still holds it);
    every problem is a ReportError naming the file and the field."""
    if not isinstance(data, dict):
        raise ReportError(f"{file}: expected a JSON object with run_id, backends, results, scenes")
    known = {"run_id", "created", "backends", "results", "scenes"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ReportError(f"{file}: unknown field {unknown[0]!r}; allowed: {', '.join(sorted(known))}")
    if not isinstance(data.get("results"), list):
        raise ReportError(f"{file}: field 'results' must be a list of scene results")
    run_id = data.get("run_id", file.parent.name)
    if not isinstance(run_id, str):
        raise ReportError(f"{file}: field 'run_id' must be a string")
    backends = [_backend(file, i, b) for i, b in enumerate(_list(file, data, "backends"))]
    results = [_result(file, i, r) for i, r in enumerate(data["results"])]
    scenes = data.get("scenes") or {}
    if not isinstance(scenes, dict) or not all(isinstance(v, dict) for v in scenes.values()):
        raise ReportError(f"{file}: field 'scenes' must map scene ids to scene objects")
    return Run(file.parent, run_id, str(data.get("created", "")), backends, results, scenes)


def _list(file: Path, data: dict, key: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise ReportError(f"{file}: field {key!r} must be a list")
    return value


def _backend(file: Path, i: int, d) -> dict:
    where = f"{file}: backends[{i}]"
    if not isinstance(d, dict) or not isinstance(d.get("name"), str):
        raise ReportError(f"{where}: expected an object with a 'name' string")
    unknown = sorted(set(d) - set(BACKEND_FIELDS))
    if unknown:
        raise ReportError(f"{where}: unknown field {unknown[0]!r}; allowed: {', '.join(BACKEND_FIELDS)}")
    out = {"kind": "", "vendor": "", "renderer": "", "version": "", "subpixel_bits": None, "features": [],
           "notes": "", **d}
    out["features"] = sorted(str(f) for f in out["features"] or ())
    return out


def _result(file: Path, i: int, d) -> SceneResult:
    where = f"{file}: results[{i}]"
    if not isinstance(d, dict):
        raise ReportError(f"{where}: expected a scene result object")
    allowed = [f.name for f in fields(SceneResult)]
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise ReportError(f"{where}: unknown field {unknown[0]!r}; allowed: {', '.join(allowed)}")
    missing = [name for name in ("scene_id", "family", "backend", "verdict") if name not in d]
    if missing:
        raise ReportError(f"{where}: missing field {missing[0]!r}")
    for name in ("scene_id", "family", "backend", "message", "error", "expectation", "expectation_reason"):
        if name in d and not isinstance(d[name], str):
            raise ReportError(f"{where}.{name}: expected a string, got {d[name]!r}")
    if d["verdict"] not in VERDICTS:
        raise ReportError(f"{where}.verdict: {d['verdict']!r} is not a verdict; allowed: {', '.join(VERDICTS)}")
    if d.get("expectation", "") not in EXPECTATIONS:
        raise ReportError(f"{where}.expectation: {d['expectation']!r}; allowed: "
                          + ", ".join(repr(e) for e in EXPECTATIONS))
    images = d.get("images") or {}
    if not isinstance(images, dict):
        raise ReportError(f"{where}.images: expected an object mapping {', '.join(IMAGE_KINDS)} to paths")
    for kind, value in images.items():
        if kind not in IMAGE_KINDS:
            raise ReportError(f"{where}.images: unknown image {kind!r}; allowed: {', '.join(IMAGE_KINDS)}")
        if not isinstance(value, str):
            raise ReportError(f"{where}.images.{kind}: expected a path relative to the run directory")
    counts = d.get("counts") or {}
    if not isinstance(counts, dict) or not all(isinstance(v, int) for v in counts.values()):
        raise ReportError(f"{where}.counts: expected an object of category: pixel count")
    bad = sorted(set(counts) - set(CATEGORIES))
    if bad:
        raise ReportError(f"{where}.counts: unknown category {bad[0]!r}; allowed: {', '.join(CATEGORIES)}")
    d = {**d, "scene_hash": d.get("scene_hash", ""), "message": d.get("message", "")}
    return SceneResult.from_dict(d)


def backend_names(run: Run) -> list[str]:
    """The run's backends grouped by kind (KIND_GROUPS), in the order the run lists them within a group; then any
    that only results name."""
    described = sorted(run.backends, key=lambda b: kind_group(b.get("kind", "")))
    names = [b["name"] for b in described]
    for r in run.results:
        if r.backend not in names:
            names.append(r.backend)
    return names


def backend_groups(run: Run) -> list[dict]:
    """Consecutive backends of one kind group, for the matrix's header: name and how many columns."""
    kinds = {b["name"]: b.get("kind", "") for b in run.backends}
    groups: list[dict] = []
    for name in backend_names(run):
        label = KIND_GROUPS[kind_group(kinds.get(name, ""))][0]
        if groups and groups[-1]["label"] == label:
            groups[-1]["span"] += 1
        else:
            groups.append({"label": label, "span": 1})
    return groups


def backends_table(run: Run) -> list[dict]:
    """One row per backend: its GL strings and subpixel bits, plus its verdict totals."""
    described = {b["name"]: b for b in run.backends}
    totals = {name: empty_cell() for name in backend_names(run)}
    for r in run.results:
        add_to_cell(totals[r.backend], r)
    rows = []
    for name in backend_names(run):
        info = described.get(name) or {"name": name, "kind": "", "vendor": "", "renderer": "", "version": "",
                                       "subpixel_bits": None, "features": [], "notes": "not described by the run"}
        rows.append({**info, "totals": totals[name]})
    return rows


def empty_cell() -> dict:
    return {"pass": 0, "allowed": 0, "fail": 0, "error": 0, "skip": 0,
            "new": 0, "expected": 0, "unexpected_pass": 0, "total": 0}


def add_to_cell(cell: dict, r: SceneResult) -> None:
    cell[VERDICT_KEYS[r.verdict]] += 1
    cell["total"] += 1
    if r.expectation == "new failure":
        cell["new"] += 1
    elif r.expectation == "expected failure":
        cell["expected"] += 1
    elif r.expectation == "unexpected pass":
        cell["unexpected_pass"] += 1


def conformance_matrix(run: Run) -> dict:
    """Family x backend counts of each verdict and of new / expected failures, with row and column totals. Each
    family row is followed by its sub-family rows (sub: True; the page shows them on demand)."""
    families = sorted({r.family for r in run.results})
    subs = sorted({(r.family, sub_family(r.scene_id)) for r in run.results})
    backends = backend_names(run)
    names = families + [s for _, s in subs if s not in families]
    cells = {(f, b): empty_cell() for f in names for b in backends}
    row_totals = {f: empty_cell() for f in names}
    backend_totals = {b: empty_cell() for b in backends}
    total = empty_cell()
    for r in run.results:
        sub = sub_family(r.scene_id)
        targets = [cells[(r.family, r.backend)], row_totals[r.family], backend_totals[r.backend], total]
        if sub != r.family:
            targets += [cells[(sub, r.backend)], row_totals[sub]]
        for cell in targets:
            add_to_cell(cell, r)
    rows = []
    for f in families:
        children = [s for fam, s in subs if fam == f and s != f]
        for name, sub in [(f, False)] + [(s, True) for s in children if len(children) > 1]:
            rows.append({"family": name, "parent": f, "sub": sub, "subs": 0 if sub else len(children),
                         "cells": [{"backend": b, **cells[(name, b)]} for b in backends], "total": row_totals[name]})
    return {"families": families, "backends": backends, "groups": backend_groups(run), "rows": rows,
            "backend_totals": [{"backend": b, **backend_totals[b]} for b in backends], "total": total}


def category_totals(run: Run) -> list[dict]:
    """Each non-match category with its pixel total and how many results show it."""
    pixels, results = Counter(), Counter()
    for r in run.results:
        for name, count in r.counts.items():
            if name != CATEGORIES[0] and count > 0:
                pixels[name] += count
                results[name] += 1
    return [{"index": i, "name": name, "pixels": pixels[name], "results": results[name]}
            for i, name in enumerate(CATEGORIES) if i > 0]


def worst_difference(r: SceneResult) -> int:
    """The largest per-channel difference the verdict recorded (0 when none)."""
    if isinstance(r.worst, dict) and isinstance(r.worst.get("difference"), (int, float)):
        return int(r.worst["difference"])
    value = r.stats.get("max_error") if isinstance(r.stats, dict) else None
    return int(value) if isinstance(value, (int, float)) and math.isfinite(value) else 0


def finding_rules(r: SceneResult) -> list[str]:
    """The rules the result's findings name ("rule 4", "gap", ...), each once, in finding order."""
    rules = [f.get("rule", "") for f in r.findings if isinstance(f, dict)]
    return [rule for k, rule in enumerate(rules) if rule and rule not in rules[:k]]


def detail_files(run: Run) -> dict[str, int]:
    """Scene id -> the number of the data file (data/<number>.js) that holds the details of every result of the
    scene: one file per scene, opened together."""
    return {sid: k for k, sid in enumerate(sorted({r.scene_id for r in run.results}))}


def index_entry(n: int, r: SceneResult, group: int = ADAPTER_GROUP, data: int | None = None) -> dict:
    """The compact record of one result in the page's index (full details live in data/<data>.js, the file of its
    scene, see detail_files)."""
    counts = {name: c for name, c in r.counts.items() if name != CATEGORIES[0] and c > 0}
    message = r.message if len(r.message) <= MESSAGE_CHARS else r.message[:MESSAGE_CHARS - 1] + "\u2026"
    return {"n": n, "id": r.scene_id, "family": r.family, "sub": sub_family(r.scene_id), "backend": r.backend,
            "group": group, "verdict": r.verdict, "expectation": r.expectation, "reason": r.expectation_reason,
            "counts": counts, "pixels": sum(counts.values()), "worst": worst_difference(r), "message": message,
            "rules": finding_rules(r), "d": data}


def report_index(run: Run) -> dict:
    """The one JSON index the page loads: run facts, vocabularies and one compact entry per result."""
    kinds = {b["name"]: b.get("kind", "") for b in run.backends}
    results = run.results
    files = detail_files(run)
    return {"run_id": run.run_id, "created": run.created, "verdicts": list(VERDICTS), "vocabulary": vocabulary(),
            "categories": list(CATEGORIES[1:]), "backends": backend_names(run),
            "backend_info": {b["name"]: b for b in run.backends},  # once, not in each result's detail
            "families": sorted({r.family for r in results}),
            "rules": sorted({rule for r in results for rule in finding_rules(r)}),
            "results": [index_entry(n, r, kind_group(kinds.get(r.backend, "")), files[r.scene_id])
                        for n, r in enumerate(results)]}
