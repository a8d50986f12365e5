"""The run API: verdicts per scene and backend, errors that never stop a run, expectations, results files."""

import json

import numpy as np
import pytest

from glconform.backends.base import BackendError, BackendInfo
from glconform.run.expectations import (EXPECTED_FAILURE, NEW_FAILURE, UNEXPECTED_PASS, ExpectationError,
                                    load_expectations, write_expectations)
from glconform.run.golden import GoldenStore
from glconform.backends.reference_backend import ReferenceBackend
from glconform.objectmemo import BoundedMemo
from glconform.run import OpenedBackend, evaluate, run_suite, suite_scenes

EXAMPLES = suite_scenes(["examples"])
LINE = next(s for s in EXAMPLES if s.id == "examples/line")
LIT = next(s for s in EXAMPLES if s.id == "examples/lit-surface")


class Flaky:
    """Fails on its first scene, then renders like the reference: a backend error must not stop the run."""

    name = "flaky"

    def __init__(self):
        self.calls = 0
        self.inner = ReferenceBackend()

    def describe(self):
        return BackendInfo(name="flaky", kind="plugin", subpixel_bits=8, features=frozenset({"lines", "triangles"}))

    def render(self, scene):
        self.calls += 1
        if self.calls == 1:
            raise BackendError("driver lost the context")
        return self.inner.render(scene)

    def close(self):
        pass


class WrongSize(Flaky):
    def render(self, scene):
        return np.zeros((3, 3, 4), np.uint8)


def opened(backend):
    return OpenedBackend(backend.name, backend, backend.describe())


def test_backend_error_becomes_error_and_the_next_scene_renders(tmp_path):
    backend = Flaky()
    first = evaluate(LINE, opened(backend), None, None)
    second = evaluate(LINE, opened(backend), None, None)
    assert (first.verdict, second.verdict) == ("error", "pass")
    assert "driver lost the context" in first.message and "driver lost the context" in first.error


def test_wrong_size_is_an_error_naming_both_sizes():
    result = evaluate(LINE, opened(WrongSize()), None, None)
    assert result.verdict == "error"
    assert "3x3" in result.message and "64x64" in result.message


def test_missing_feature_is_a_skip_with_the_reason():
    result = evaluate(LIT, opened(Flaky()), None, None)  # Flaky has no "lighting"
    assert result.verdict == "skip"
    assert "lacks lighting" in result.message


def test_unavailable_backend_gives_error_results(tmp_path):
    summary = run_suite(EXAMPLES[:2], ["no-such-backend"], tmp_path / "run")
    assert [r.verdict for r in summary.results] == ["error", "error"]
    assert "unknown backend 'no-such-backend'" in summary.results[0].message


def test_missing_golden_is_an_error_verdict_naming_the_file(tmp_path):
    result = evaluate(LINE, opened(ReferenceBackend()), GoldenStore(tmp_path / "empty"), None)
    assert result.verdict == "error"
    assert str(tmp_path / "empty" / "8bit" / "examples" / "line.png") in result.message


def test_results_file_and_images(tmp_path):
    run_dir = tmp_path / "run"
    summary = run_suite(EXAMPLES, ["reference", "bresenham"], run_dir)
    data = json.loads((run_dir / "results.json").read_text())
    assert {b["name"] for b in data["backends"]} == {"reference", "bresenham"}
    assert len(data["results"]) == 2 * len(EXAMPLES) == len(summary.results)
    assert set(data["scenes"]) == {s.id for s in EXAMPLES}
    bres = next(r for r in data["results"] if r["backend"] == "bresenham" and r["scene_id"] == "examples/line")
    # Bresenham draws both endpoints: 41 fragments where diamond-exit gives 40 -> a named line finding
    assert bres["verdict"] in ("pass (allowed deviation)", "fail")
    assert any(k.startswith("diamond-exit") for k in bres["counts"])
    for key in ("expected", "actual", "categories"):
        assert (run_dir / bres["images"][key]).is_file()
    assert "difference" not in bres["images"]  # it follows from expected and actual: the report draws it
    ref = next(r for r in data["results"] if r["backend"] == "reference" and r["scene_id"] == "examples/line")
    assert ref["verdict"] == "pass" and ref["tolerance"]["shading_lsb"] >= 0


def test_the_report_of_the_record_a_run_holds_equals_the_one_read_back(tmp_path):
    """build_report(recorded=...), as `glconform run` calls it with results.json as the run wrote it, makes the same
    files with the same bytes as the report read back from results.json."""
    from glconform.report import build_report
    odd = EXAMPLES[0].replace(id="examples/odd-text", description="10\u00b0 \u2013 </script><b>&amp;</b> \u2028")
    summary = run_suite(EXAMPLES + [odd], ["reference", "bresenham"], tmp_path / "run")
    written = (tmp_path / "run" / "results.json").read_bytes()
    # results.json, put together from the scenes' own texts, is the record's JSON byte for byte
    assert written == json.dumps(summary.recorded, separators=(",", ":"), allow_nan=False).encode()
    build_report(tmp_path / "run", tmp_path / "held", recorded=summary.recorded, scene_json=summary.scene_json)
    build_report(tmp_path / "run", tmp_path / "read")
    held, read = ({p.relative_to(tmp_path / k): p.read_bytes() for p in (tmp_path / k).rglob("*") if p.is_file()}
                  for k in ("held", "read"))
    assert len(held) > 10 and held == read


def test_expectations_classify_and_round_trip(tmp_path):
    folder = tmp_path / "exp"
    folder.mkdir()
    (folder / "gl.txt").write_text("# known\nlines/octant*  # endpoint rule\ntriangles/mesh-grid/3\n")
    exp = load_expectations(folder, "gl")
    assert exp.classify("lines/octant3/slope0.5", "fail") == EXPECTED_FAILURE
    assert exp.classify("lines/octant3/slope0.5", "pass") == UNEXPECTED_PASS
    assert exp.classify("triangles/mesh-grid/3", "error") == EXPECTED_FAILURE
    assert exp.classify("triangles/mesh-grid/4", "fail") == NEW_FAILURE
    assert exp.classify("triangles/mesh-grid/4", "pass") == ""
    assert exp.reason("lines/octant1/x") == "endpoint rule"
    path = write_expectations(folder, "gl", {"lines/octant1/x": "fail: new words", "b/c": "fail: other"}, exp)
    again = load_expectations(folder, "gl")
    assert path == folder / "gl.txt"
    assert again.reason("lines/octant1/x") == "endpoint rule"  # the written reason is kept
    assert again.reason("b/c") == "fail: other"
    (folder / "bad.txt").write_text("two words here\n")
    with pytest.raises(ExpectationError, match=r"bad.txt:1: 'two words here'"):
        load_expectations(folder, "bad")


def test_an_internal_failure_on_one_scene_is_an_error_result(monkeypatch):
    import glconform.run.runner as run

    def broken(*args, **kwargs):
        raise ZeroDivisionError("comparator bug")
    monkeypatch.setattr(run, "compare", broken)
    monkeypatch.setattr(run, "_judged", BoundedMemo())  # not an image judged earlier in this process
    result = evaluate(LINE, opened(ReferenceBackend()), None, None)
    assert result.verdict == "error"
    assert "glconform failed on this scene: ZeroDivisionError: comparator bug" in result.message
    assert "Traceback" in result.error


def test_each_fill_convention_gets_its_own_reference_image(tmp_path):
    from glconform.imagefile import read_image
    from glconform.reference import render
    from glconform.run import RunWriter, detect_tie_rule
    fan = next(s for s in EXAMPLES if s.id == "examples/watertight-fan")
    writer = RunWriter(tmp_path)
    results = {}
    for rule in ("top-left", "bottom-left"):
        backend = ReferenceBackend(tie_rule=rule)
        o = opened(backend)
        o.tie_rule = detect_tie_rule(o)
        assert o.tie_rule == rule
        results[rule] = evaluate(fan, o, None, writer)
        assert results[rule].verdict == "pass" and results[rule].tie_rule == rule
        image, _ = read_image(tmp_path / results[rule].images["expected"])
        assert np.array_equal(image, render(fan, 8, rule))
    assert results["top-left"].images["expected"] != results["bottom-left"].images["expected"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_one_reference_image_file_per_scene_and_image_for_every_backend(tmp_path, jobs):
    """Backends drawn against the same reference image (the reference and bresenham: 8 bits, top-left) share one
    file, named by the digest of its pixels, whichever worker wrote it; its pixels are the reference's."""
    import hashlib
    from glconform.imagefile import read_image
    from glconform.reference import render
    summary = run_suite(EXAMPLES, ["reference", "bresenham"], tmp_path / "run", jobs=jobs)
    by = {(r.backend, r.scene_id): r for r in summary.results}
    for scene in EXAMPLES:
        ref, bres = by[("reference", scene.id)], by[("bresenham", scene.id)]
        if "expected" not in bres.images:  # a skip draws nothing
            continue
        assert ref.images["expected"] == bres.images["expected"]
        image, _ = read_image(tmp_path / "run" / ref.images["expected"])
        assert np.array_equal(image, render(scene, 8))
        assert ref.images["expected"].endswith(f"-{hashlib.sha1(image.tobytes()).hexdigest()[:16]}.png")
    files = list((tmp_path / "run" / "images" / "expected").rglob("*"))
    assert len([p for p in files if p.is_file()]) == len({r.images["expected"] for r in summary.results
                                                          if "expected" in r.images})
    assert not [p for p in (tmp_path / "run").rglob("*.tmp")]


def test_scene_timeout_reaches_the_backend(tmp_path):
    import sys
    import time as clock
    program = tmp_path / "slow.py"
    describe = json.dumps({"protocol": 1, "name": "slow", "subpixel_bits": 8, "features": ["lines"],
                           "serve": False})
    program.write_text("import sys, time\n"
                       f"if '--describe' in sys.argv:\n    print({describe!r})\n    sys.exit(0)\n"
                       "time.sleep(30)\n")
    start = clock.perf_counter()
    summary = run_suite([LINE], [f"exec:{sys.executable} {program}"], tmp_path / "run", timeout=0.5)
    (result,) = summary.results
    assert result.verdict == "error" and "0.5" in result.message
    assert clock.perf_counter() - start < 10


def test_identical_images_are_judged_once_and_other_judgements_afresh(monkeypatch):
    """A run's memo of judged images: two backends that drew the same pixels get the comparison computed for the
    first; a different tolerance (or different pixels) is judged again, and the memo's answer is the comparator's."""
    import dataclasses
    import glconform.run.runner as runner
    from glconform.compare import compare, default_tolerance
    from glconform.reference import render
    from glconform.scene import scene_hash
    scene = next(s for s in EXAMPLES if s.id == "examples/line")
    dda, bresenham = runner.open_backends(["dda", "bresenham"])
    expected, actual = render(scene), bresenham.backend.render(scene)
    assert not np.array_equal(expected, actual)
    calls = []
    monkeypatch.setattr(runner, "compare", lambda *a, **k: calls.append(1) or compare(*a, **k))
    monkeypatch.setattr(runner, "_judged", BoundedMemo())  # nothing judged earlier in this process
    tolerance, h = default_tolerance(scene), scene_hash(scene)
    first = runner.judge_scene(scene, bresenham, expected, actual, tolerance, 8, 8, h)
    again = runner.judge_scene(scene, dda, expected.copy(), actual.copy(), tolerance, 8, 8, h)
    assert len(calls) == 1 and again.verdict == first.verdict
    assert np.array_equal(again.category_map, first.category_map)
    assert first.verdict == compare(scene, expected, actual, tolerance, 8, 8).verdict
    wider = dataclasses.replace(tolerance, shading_lsb=tolerance.shading_lsb + 1)
    runner.judge_scene(scene, bresenham, expected, actual, wider, 8, 8, h)
    other = actual.copy()
    other[0, 0, 0] ^= 1
    runner.judge_scene(scene, bresenham, expected, other, tolerance, 8, 8, h)
    assert len(calls) == 3


def test_a_parallel_run_records_exactly_what_it_holds(tmp_path):
    """With workers (the scenes may be encoded while one of them has no task left), results.json is the record's
    JSON byte for byte and the scenes' texts are theirs."""
    summary = run_suite(EXAMPLES, ["reference", "dda", "bresenham"], tmp_path / "run", jobs=2)
    written = (tmp_path / "run" / "results.json").read_bytes()
    assert written == json.dumps(summary.recorded, separators=(",", ":"), allow_nan=False).encode()
    assert {sid: json.loads(text) for sid, text in summary.scene_json.items()} == \
        json.loads(json.dumps(summary.recorded["scenes"]))
    assert set(summary.scene_json) == {s.id for s in EXAMPLES} and len(summary.results) == 3 * len(EXAMPLES)
