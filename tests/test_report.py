"""The report layer: the data the templates get (matrix counts, categories, index), escaping of hostile ids and
driver strings, heat maps and overlays, the packed inspector planes, bad input, and the comparison of two runs.

Inputs are written here as a run would write them: SceneResult records, a results.json, and small images
through glconform.imagefile. Expected numbers are worked out by hand from that construction."""

from __future__ import annotations

import json
import re
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from glconform.cli import main as cli_main
from glconform.compare.verdict import ERROR, FAIL, PASS, PASS_ALLOWED, SKIP
from glconform.run.result import SceneResult
from glconform.imagefile import write_image
from glconform.report import ReportError, build_comparison, build_history, build_report, load_run
from glconform.report.build import js_json, url_to
from report_files import detail_path, details, registered, result_detail
from glconform.report.changes import compare_runs, verdict_move
from glconform.report.images import (category_counts, category_overlay, difference_magnitude, heat_map,
                                     pack_plane, unpack_plane)
from glconform.report.model import backends_table, category_totals, conformance_matrix, report_index

EVIL_ID = "triangles/<img src=x onerror=alert(1)>"
EVIL_RENDERER = "<script>alert('renderer')</script>"
W, H = 8, 6
ALLOWED = 1  # index of "diamond-exit: allowed" in CATEGORIES
VIOLATION = 2  # index of "diamond-exit: violation"
GAP = 3

BACKENDS = [
    {"name": "mesa", "kind": "gl", "vendor": "Mesa", "renderer": "llvmpipe (LLVM 15.0.6, 256 bits)",
     "version": "2.1 Mesa 22.3.6", "subpixel_bits": 8, "features": ["triangles", "lines"], "notes": ""},
    {"name": "evil", "kind": "exec", "vendor": "ACME & Sons", "renderer": EVIL_RENDERER, "version": "1.0",
     "subpixel_bits": 4, "features": [], "notes": ""},
]


def base_images():
    """Reference, actual and category map with two known differing pixels (bottom-up arrays, window y = row).
    (2, 1): reference red, actual black (a missing fragment) -> difference 255, allowed deviation.
    (6, 4): reference black, actual translucent (10, 20, 30, 128) -> difference max(10, 20, 30, 127) = 127,
    violation."""
    expected = np.zeros((H, W, 4), np.uint8)
    expected[..., 3] = 255
    expected[1, 2] = (255, 0, 0, 255)
    actual = expected.copy()
    actual[1, 2] = (0, 0, 0, 255)
    actual[4, 6] = (10, 20, 30, 128)
    categories = np.zeros((H, W), np.uint8)
    categories[1, 2] = ALLOWED
    categories[4, 6] = VIOLATION
    return expected, actual, categories


def write_run(run_dir: Path, results: list[tuple[SceneResult, dict]], run_id: str = "run-1",
              backends=BACKENDS) -> Path:
    """Write results.json and each result's images (kind -> array) as a run does; returns run_dir."""
    run_dir.mkdir(parents=True, exist_ok=True)
    records = []
    for n, (result, images) in enumerate(results):
        paths = {}
        for kind, image in images.items():
            rel = f"images/{n}-{kind}.png"
            write_image(run_dir / rel, image)
            paths[kind] = rel
        result.images = paths
        records.append(result.to_dict())
    scenes = {r.scene_id: {"id": r.scene_id, "width": W, "height": H, "parameters": r.parameters}
              for r, _ in results}
    data = {"run_id": run_id, "created": "2026-12-12T10:00:00+00:00", "backends": backends,
            "results": records, "scenes": scenes}
    (run_dir / "results.json").write_text(json.dumps(data), encoding="utf-8")
    return run_dir


def result(scene_id, backend, verdict, message="", expectation="", counts=None, **kw) -> SceneResult:
    return SceneResult(scene_id=scene_id, scene_hash="h-" + scene_id, family=scene_id.split("/")[0],
                       backend=backend, verdict=verdict, message=message, counts=counts or {},
                       expectation=expectation, **kw)


def standard_results():
    """Seven results over three families and two backends (the counts each test expects are listed there)."""
    e, a, c = base_images()
    same = {"expected": e, "actual": e.copy(), "categories": np.zeros((H, W), np.uint8)}
    return [
        (result("lines/a", "mesa", PASS, "identical"), same),
        (result("lines/b", "mesa", FAIL, "rule 3 broken", "new failure",
                {"diamond-exit: allowed": 1, "diamond-exit: violation": 1},
                worst={"x": 6, "y": 4, "expected": [0, 0, 0, 255], "actual": [10, 20, 30, 128], "difference": 127,
                       "category": "diamond-exit: violation"},
                parameters={"slope": 0.37, "octant": 3}, tolerance={"shading_lsb": 2}),
         {"expected": e, "actual": a, "categories": c}),
        (result("lines/a", "evil", PASS_ALLOWED, "endpoint moved", counts={"diamond-exit: allowed": 1}), same),
        (result(EVIL_ID, "mesa", FAIL, "gap at <b>(3, 3)</b>", "expected failure", {"gap": 1}),
         {"expected": e, "actual": a, "categories": np.where(c > 0, GAP, 0).astype(np.uint8)}),
        (result("triangles/t1", "evil", ERROR, "backend crashed", error="GL_OUT_OF_MEMORY\n</script><b>x</b>"), {}),
        (result("lighting/l1", "evil", SKIP, "needs lighting"), {}),
        (result("lighting/l2", "mesa", PASS, "passes", "unexpected pass"), same),
    ]


@pytest.fixture
def run_dir(tmp_path):
    return write_run(tmp_path / "run", standard_results())


def cell(**counts):
    base = {"pass": 0, "allowed": 0, "fail": 0, "error": 0, "skip": 0, "new": 0, "expected": 0,
            "unexpected_pass": 0}
    base.update(counts)
    base["total"] = sum(base[k] for k in ("pass", "allowed", "fail", "error", "skip"))
    return base


def test_matrix_counts_equal_the_results(run_dir):
    m = conformance_matrix(load_run(run_dir))
    assert m["families"] == ["lighting", "lines", "triangles"]
    assert m["backends"] == ["mesa", "evil"]
    by = {(row["family"], c["backend"]): {k: v for k, v in c.items() if k != "backend"}
          for row in m["rows"] for c in row["cells"]}
    assert by[("lines", "mesa")] == cell(**{"pass": 1, "fail": 1, "new": 1})
    assert by[("lines", "evil")] == cell(allowed=1)
    assert by[("triangles", "mesa")] == cell(fail=1, expected=1)
    assert by[("triangles", "evil")] == cell(error=1)
    assert by[("lighting", "mesa")] == cell(**{"pass": 1, "unexpected_pass": 1})
    assert by[("lighting", "evil")] == cell(skip=1)
    assert m["total"] == cell(**{"pass": 2, "allowed": 1, "fail": 2, "error": 1, "skip": 1, "new": 1,
                                 "expected": 1, "unexpected_pass": 1})
    totals = {c["backend"]: c["total"] for c in m["backend_totals"]}
    assert totals == {"mesa": 4, "evil": 3}
    assert [row["total"]["total"] for row in m["rows"] if not row["sub"]] == [2, 3, 2]
    # each family row is followed by its sub-family rows (the first two parts of the scene id)
    lines = [row for row in m["rows"] if row["parent"] == "lines"]
    assert [(row["family"], row["sub"], row["total"]["total"]) for row in lines] == \
        [("lines", False, 3), ("lines/a", True, 2), ("lines/b", True, 1)]
    assert lines[0]["subs"] == 2


def test_backends_table_has_gl_strings_and_subpixel_bits(tmp_path):
    results = standard_results() + [(result("lines/c", "undeclared", PASS), {})]
    run = load_run(write_run(tmp_path / "run", results))
    rows = {r["name"]: r for r in backends_table(run)}
    assert rows["mesa"]["renderer"] == "llvmpipe (LLVM 15.0.6, 256 bits)"
    assert rows["mesa"]["subpixel_bits"] == 8 and rows["evil"]["subpixel_bits"] == 4
    assert rows["mesa"]["totals"]["total"] == 4
    assert rows["undeclared"]["subpixel_bits"] is None and "not described" in rows["undeclared"]["notes"]


def test_category_totals_and_index_entries(run_dir):
    run = load_run(run_dir)
    cats = {c["name"]: (c["pixels"], c["results"]) for c in category_totals(run)}
    assert cats["diamond-exit: violation"] == (1, 1)
    assert cats["diamond-exit: allowed"] == (2, 2)
    assert cats["gap"] == (1, 1)
    assert cats["shading"] == (0, 0)
    assert "match" not in cats
    index = report_index(run)
    entry = index["results"][1]
    assert entry["id"] == "lines/b" and entry["verdict"] == FAIL and entry["expectation"] == "new failure"
    assert entry["counts"] == {"diamond-exit: allowed": 1, "diamond-exit: violation": 1}
    assert entry["pixels"] == 2 and entry["worst"] == 127
    assert index["results"][0]["counts"] == {} and index["results"][0]["worst"] == 0
    assert len(index["results"]) == 7


def test_long_messages_are_cut_in_the_index_only(tmp_path):
    long = "x" * 5000
    run_dir = write_run(tmp_path / "run", [(result("lines/a", "mesa", FAIL, long), {})])
    assert len(report_index(load_run(run_dir))["results"][0]["message"]) == 200
    build_report(run_dir)
    detail = result_detail(run_dir / "_report", 0)
    assert detail["result"]["message"] == long


def test_hostile_ids_and_driver_strings_are_escaped(run_dir):
    page = build_report(run_dir)
    html = page.read_text(encoding="utf-8")
    assert "<script>alert" not in html and "<img src=x" not in html
    assert "&lt;script&gt;alert(&#39;renderer&#39;)&lt;/script&gt;" in html
    assert "ACME &amp; Sons" in html
    index_js = (run_dir / "_report" / "index.js").read_text(encoding="utf-8")
    # the JSON carries the id unchanged, but no character that could close a script or open a tag
    assert "<" not in index_js and ">" not in index_js
    index = registered(run_dir / "_report" / "index.js", "registerIndex")
    assert index["results"][3]["id"] == EVIL_ID
    error_js = detail_path(run_dir / "_report", 4).read_text(encoding="utf-8")
    assert "</script>" not in error_js and "<" not in error_js
    assert result_detail(run_dir / "_report", 4)["result"]["error"] == \
        "GL_OUT_OF_MEMORY\n</script><b>x</b>"
    # the page script never parses run text as HTML
    script = (run_dir / "_report" / "static" / "report.js").read_text(encoding="utf-8")
    assert "innerHTML" not in script and "insertAdjacentHTML" not in script and "document.write" not in script


def test_report_needs_no_network(run_dir):
    page = build_report(run_dir)
    files = [page] + sorted((run_dir / "_report" / "static").iterdir())
    for f in files:
        text = f.read_text(encoding="utf-8").replace("'http://www.w3.org/2000/svg'", "SVG_NS")  # a name, not a URL
        assert not re.search(r"https?:|//cdn|@import|url\(", text), f.name
    assert re.findall(r'(?:src|href)="([^"#]+)"', page.read_text()) == [
        "_report/static/report.css", "_report/static/report.js", "_report/index.js"]


def test_js_json_escapes_script_end_and_line_separators():
    text = js_json({"a": "</script><!--", "b": "x\u2028y\u2029z", "c": float("inf"), "d": "&"})
    assert "<" not in text and ">" not in text and "&" not in text
    assert "\u2028" not in text and "\u2029" not in text
    assert json.loads(text) == {"a": "</script><!--", "b": "x\u2028y\u2029z", "c": "inf", "d": "&"}


def test_difference_and_heat_map_values():
    e, a, _ = base_images()
    diff = difference_magnitude(e, a)
    assert diff[1, 2] == 255 and diff[4, 6] == 127 and int(diff.sum()) == 255 + 127
    heat, peak = heat_map(diff)
    assert peak == 255
    assert tuple(heat[0, 0]) == (0, 0, 0, 255)  # no difference: black
    assert tuple(heat[1, 2]) == (252, 255, 164, 255)  # the worst pixel: the top stop
    # 127/255 stretched: t = 0.12 + 0.88 * 127/255 = 0.5583, between stops 0.35 and 0.6 at 0.8331
    assert tuple(heat[4, 6]) == (197, 65, 73, 255)
    # a 1-LSB difference next to a 255 one is still visible: t = 0.12 + 0.88/255 = 0.12345, just past the
    # stop (40, 11, 84) at 0.12 towards (120, 28, 109) at 0.35: 0.015 of the way -> (41.2, 11.3, 84.4)
    tiny = np.zeros((1, 2), np.uint8)
    tiny[0] = (1, 255)
    assert tuple(heat_map(tiny)[0][0, 0, :3]) == (41, 11, 84)
    with pytest.raises(ValueError, match="8x6 vs 4x6"):
        difference_magnitude(e, a[:, :4])


def test_category_overlay_colours_and_counts():
    e, _, c = base_images()
    overlay = category_overlay(c, e)
    assert tuple(overlay[4, 6]) == (213, 0, 249, 255)  # violation colour
    assert tuple(overlay[0, 0]) == (24, 24, 24, 255)   # black reference, dimmed grey
    # the red reference pixel would be grey 24 + 0.3 * 0.2126 * 255 = 40, but it is painted
    assert tuple(overlay[1, 2]) == (100, 255, 218, 255)  # allowed colour
    c2 = c.copy()
    c2[0, 0] = 200  # not a category: counted and painted as unknown, never crashes
    assert category_counts(c2) == {"diamond-exit: allowed": 1, "diamond-exit: violation": 1, "unknown": 1}
    assert tuple(category_overlay(c2)[0, 0, :3]) == (255, 255, 255)


def test_detail_planes_hold_exact_pixels(run_dir):
    build_report(run_dir)
    d = result_detail(run_dir / "_report", 1)
    p = d["planes"]["actual"]
    actual = unpack_plane(p["data"], p["width"], p["height"], 4)
    assert tuple(actual[4, 6]) == (10, 20, 30, 128)  # translucent values survive exactly
    cats = unpack_plane(d["planes"]["categories"]["data"], W, H, 1)
    assert cats[4, 6] == VIOLATION and cats[1, 2] == ALLOWED and int((cats > 0).sum()) == 2
    assert d["heat_max"] == 255 and d["map_counts"] == {"diamond-exit: allowed": 1, "diamond-exit: violation": 1}
    assert set(d["images"]) == {"expected", "actual"}  # the page draws the heat map and overlay from the planes
    assert d["images"]["actual"] == "images/1-actual.png"
    assert d["result"]["parameters"] == {"slope": 0.37, "octant": 3}
    # identical images get no heat map and no overlay, only the two originals
    same = result_detail(run_dir / "_report", 0)
    assert set(same["images"]) == {"expected", "actual"} and same["heat_max"] == 0
    img = np.zeros((3, 2, 4), np.uint8)
    img[2, 1] = (1, 2, 3, 4)
    assert np.array_equal(unpack_plane(pack_plane(img), 2, 3, 4), img)


def test_report_into_another_directory_links_back_to_the_run(run_dir, tmp_path):
    page = build_report(run_dir, tmp_path / "out" / "deep")
    assert page == tmp_path / "out" / "deep" / "index.html"
    d = result_detail(page.parent / "_report", 1)
    assert d["images"]["actual"] == "../../run/images/1-actual.png"
    assert (page.parent / d["images"]["actual"]).is_file()
    assert not (page.parent / "_report" / "img").exists()  # no per-result picture files: the page draws them
    assert url_to(Path("/a/b#c?.png"), Path("/a")) == "b%23c%3F.png"


def test_missing_image_is_a_warning_not_a_crash(tmp_path):
    e, a, c = base_images()
    run_dir = write_run(tmp_path / "run", [(result("lines/a", "mesa", FAIL), {"expected": e, "actual": a})])
    (run_dir / "images" / "0-actual.png").unlink()
    build_report(run_dir)
    d = result_detail(run_dir / "_report", 0)
    assert d["planes"]["actual"] is None and "actual" not in d["images"]
    assert any("0-actual.png" in w and "no such image file" in w for w in d["warnings"])


def test_rebuild_removes_stale_scene_files(run_dir):
    build_report(run_dir)
    stale = run_dir / "_report" / "data" / "99.js"
    stale.write_text("x")
    build_report(run_dir)
    assert not stale.exists()


def _report_files(run_dir: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*"))
            if p.is_file() and (p.name == "index.html" or "_report" in p.parts)}


def test_an_interrupted_rebuild_leaves_the_previous_report_whole(run_dir, monkeypatch):
    """Ctrl-C in the middle of a rebuild (here: while the fourth result's detail is made): every file of the
    previous report is as it was, and no new or temporary file is left anywhere in the report."""
    import glconform.report.build as build
    build_report(run_dir)
    before = _report_files(run_dir)
    real, calls = build.scene_detail, []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(*args, **kwargs)
    monkeypatch.setattr(build, "scene_detail", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build_report(run_dir)
    assert _report_files(run_dir) == before
    assert not [p for p in run_dir.rglob("*") if p.name.endswith(".tmp")]


def test_parts_made_in_worker_processes_give_the_same_report(run_dir, tmp_path, monkeypatch):
    """jobs=2 with parts of one scene each: a spawned worker writes some parts, this process adopts its files and
    commits them; the report has the same files with the same bytes as one made in this process alone."""
    import glconform.atomic
    import glconform.report.build as build
    monkeypatch.setattr(build, "REPORT_PART_RESULTS", 1)
    assert len(build.scene_parts(load_run(run_dir), 2)) == 6  # the seven results' six scenes
    build_report(run_dir, tmp_path / "alone", jobs=1)
    adopted, real = [], glconform.atomic.AtomicBatch.adopt
    monkeypatch.setattr(glconform.atomic.AtomicBatch, "adopt",
                        lambda self, pending: (adopted.append(len(pending)), real(self, pending)))
    build_report(run_dir, tmp_path / "shared", jobs=2)
    assert adopted and sum(adopted) > 0  # files came from the worker
    alone, shared = (_report_files(tmp_path / name) for name in ("alone", "shared"))
    assert sorted(alone) == sorted(shared) and all(alone[k] == shared[k] for k in alone)
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(".tmp")]


def test_an_interrupted_build_with_workers_leaves_the_previous_report_whole(run_dir, monkeypatch):
    """Ctrl-C in this process while a worker holds a part: the worker's files are removed with this process's
    own, the previous report stays as it was."""
    import glconform.report.build as build
    monkeypatch.setattr(build, "REPORT_PART_RESULTS", 1)
    build_report(run_dir)
    before = _report_files(run_dir)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(build, "scene_detail", interrupted)  # in this process only: the worker has the real one
    with pytest.raises(KeyboardInterrupt):
        build_report(run_dir, jobs=2)
    assert _report_files(run_dir) == before
    assert not [p for p in run_dir.rglob("*") if p.name.endswith(".tmp")]


def test_a_first_build_that_fails_leaves_no_report_file(run_dir, monkeypatch):
    import glconform.report.build as build

    def failing(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(build, "heat_gradient", failing)  # after every data file, before the index
    with pytest.raises(OSError, match="No space left"):
        build_report(run_dir)
    assert _report_files(run_dir) == {}


def test_every_file_the_report_names_is_written(run_dir):
    """The batched build is complete: a data file per scene holding the detail of each of its results, and every
    image, scene, geometry and repro file a detail links to exists."""
    page = build_report(run_dir)
    data = sorted((run_dir / "_report" / "data").iterdir())
    scenes = sorted({r.scene_id for r, _ in standard_results()})
    assert sorted(p.name for p in data) == sorted(f"{k}.js" for k in range(len(scenes)))
    held = {n: d for path in data for n, d in details(path).items()}
    assert sorted(held) == list(range(len(standard_results())))
    for n, d in held.items():
        assert d["result"]["scene_id"] == scenes[int(detail_path(run_dir / "_report", n).stem)]
        links = list(d["images"].values()) + [d["scene_file"], d["geometry_file"], d["repro"]]
        for url in filter(None, links):
            assert (page.parent / unquote(url)).is_file(), url
    assert (run_dir / "_report" / "index.js").is_file() and page.is_file()


@pytest.mark.parametrize("change, message", [
    (lambda d: d["results"][0].update(verdict="passed"), r"results\[0\]\.verdict: 'passed'.*allowed: pass"),
    (lambda d: d["results"][0].update(expectation="maybe"), r"results\[0\]\.expectation: 'maybe'"),
    (lambda d: d["results"][0].pop("backend"), r"results\[0\]: missing field 'backend'"),
    (lambda d: d["results"][0].update(colour="red"), r"results\[0\]: unknown field 'colour'"),
    (lambda d: d["results"][0].update(images={"thumb": "x.png"}), r"unknown image 'thumb'; allowed: expected"),
    (lambda d: d["results"][0].update(counts={"gaps": 3}), r"unknown category 'gaps'"),
    (lambda d: d["backends"].append({"kind": "gl"}), r"backends\[2\]: expected an object with a 'name'"),
    (lambda d: d.update(results={}), r"field 'results' must be a list"),
    (lambda d: d.update(extra=1), r"unknown field 'extra'"),
])
def test_bad_results_name_the_file_and_field(run_dir, change, message):
    file = run_dir / "results.json"
    data = json.loads(file.read_text())
    change(data)
    file.write_text(json.dumps(data))
    with pytest.raises(ReportError, match=message) as info:
        load_run(run_dir)
    assert str(file) in str(info.value)


def test_unreadable_results(tmp_path):
    with pytest.raises(ReportError, match="no such results file"):
        load_run(tmp_path)
    (tmp_path / "results.json").write_text("{not json")
    with pytest.raises(ReportError, match="not valid JSON"):
        load_run(tmp_path / "results.json")


def two_runs(tmp_path):
    """Run A and run B of the same suite, B being a newer driver. Hand-listed changes (by scene, backend), by the
    order pass < pass (allowed deviation) < fail < error:
    lines/a mesa: pass -> fail (regression); lines/b mesa: fail -> pass with other pixels (fix); lines/c mesa:
    pass -> skip (disabled); lines/d mesa: pass, actual image changed in 3 pixels, largest step 40 (image changed);
    lines/e mesa: same (unchanged); lines/gone: only in A (removed); lines/new: only in B (added)."""
    e, a, c = base_images()
    changed = e.copy()
    changed[0, 0, 0] = 40
    changed[5, 7, 1] = 1
    changed[3, 3] = (10, 10, 10, 255)
    same = {"expected": e, "actual": e.copy()}
    run_a = write_run(tmp_path / "a", [
        (result("lines/a", "mesa", PASS), same),
        (result("lines/b", "mesa", FAIL, counts={"gap": 1}), {"expected": e, "actual": a}),
        (result("lines/c", "mesa", PASS), same),
        (result("lines/d", "mesa", PASS), same),
        (result("lines/e", "mesa", PASS), same),
        (result("lines/gone", "mesa", PASS), same),
    ], run_id="driver-1")
    run_b = write_run(tmp_path / "b", [
        (result("lines/new", "mesa", PASS), same),
        (result("lines/a", "mesa", FAIL, "now broken", "new failure"), {"expected": e, "actual": a}),
        (result("lines/b", "mesa", PASS), same),
        (result("lines/c", "mesa", SKIP), {}),
        (result("lines/d", "mesa", PASS), {"expected": e, "actual": changed}),
        (result("lines/e", "mesa", PASS), same),
    ], run_id="driver-2")
    return run_a, run_b


def test_comparison_classifies_every_change(tmp_path):
    run_a, run_b = two_runs(tmp_path)
    found, counts = compare_runs(load_run(run_a), load_run(run_b))
    kinds = {(c.scene_id, c.kind) for c in found}
    assert kinds == {("lines/new", "added"), ("lines/a", "regression"), ("lines/b", "fix"),
                     ("lines/c", "disabled"), ("lines/d", "image changed"), ("lines/gone", "removed")}
    assert counts == {"regression": 1, "fix": 1, "tolerance changed": 0, "expectation changed": 0,
                      "image changed": 1, "enabled": 0, "disabled": 1, "added": 1, "removed": 1, "unchanged": 1}
    d = next(c for c in found if c.scene_id == "lines/d")
    assert (d.image.pixels, d.image.max_step) == (3, 40)
    assert d.a_index == 3 and d.b_index == 4


@pytest.mark.parametrize("a, b, kind", [
    (PASS, PASS_ALLOWED, "regression"), (PASS_ALLOWED, FAIL, "regression"), (FAIL, ERROR, "regression"),
    (ERROR, FAIL, "fix"), (FAIL, PASS_ALLOWED, "fix"), (PASS_ALLOWED, PASS, "fix"), (ERROR, PASS, "fix"),
    (SKIP, FAIL, "enabled"), (PASS, SKIP, "disabled"), (FAIL, FAIL, None)])
def test_one_ordered_comparison_of_verdicts(a, b, kind):
    assert verdict_move(a, b) == kind


def test_same_pixels_under_another_tolerance_or_expectation_are_not_fixes(tmp_path):
    """fail -> pass with identical actual pixels because the tolerance grew: a tolerance change; the same fail
    listed in B's expectations: an expectation change; identical pixels, same tolerance, verdict moved (the judge
    changed): still a fix by the order."""
    e, a, _ = base_images()
    bad = {"expected": e, "actual": a}
    runs = [load_run(write_run(tmp_path / "a", [
        (result("lines/t", "mesa", FAIL, tolerance={"shading_lsb": 2}), bad),
        (result("lines/x", "mesa", FAIL, expectation="new failure"), bad),
        (result("lines/j", "mesa", FAIL), bad)])),
        load_run(write_run(tmp_path / "b", [
            (result("lines/t", "mesa", PASS, tolerance={"shading_lsb": 255}), bad),
            (result("lines/x", "mesa", FAIL, expectation="expected failure"), bad),
            (result("lines/j", "mesa", PASS_ALLOWED), bad)]))]
    found, counts = compare_runs(*runs)
    assert {(c.scene_id, c.kind) for c in found} == {("lines/t", "tolerance changed"),
                                                     ("lines/x", "expectation changed"), ("lines/j", "fix")}


def test_comparison_notes_a_changed_scene(tmp_path):
    e, a, _ = base_images()
    old = result("lines/a", "mesa", PASS)
    new = result("lines/a", "mesa", FAIL)
    new.scene_hash = "another-hash"
    runs = [load_run(write_run(tmp_path / "a", [(old, {"expected": e, "actual": e})])),
            load_run(write_run(tmp_path / "b", [(new, {"expected": e, "actual": a})]))]
    (change,), _ = compare_runs(*runs)
    assert change.kind == "regression" and change.scene_changed
    assert (change.image.pixels, change.image.max_step) == (2, 255)


def test_comparison_trusts_equal_pixel_digests(tmp_path):
    e, _, _ = base_images()
    runs = []
    for name in ("a", "b"):
        r = result("lines/a", "mesa", PASS, stats={"actual_sha": "0123456789abcdef"})
        runs.append(load_run(write_run(tmp_path / name, [(r, {"expected": e, "actual": e})])))
    (runs[1].run_dir / "images" / "0-actual.png").unlink()  # not read: the digests already say "same"
    assert compare_runs(*runs)[1]["unchanged"] == 1


def test_comparison_page(tmp_path):
    run_a, run_b = two_runs(tmp_path)
    page = build_comparison(run_a, run_b, tmp_path / "cmp")
    html = page.read_text(encoding="utf-8")
    assert (tmp_path / "cmp" / "a" / "index.html").is_file() and (tmp_path / "cmp" / "b" / "index.html").is_file()
    assert 'data-kind="regression" data-count="1"' in html
    assert 'data-kind="unchanged" data-count="1"' in html
    assert '<td class="num" data-kind="fix">1</td>' in html  # mesa's row of the per-backend summary
    rows = registered(tmp_path / "cmp" / "_report" / "changes-1.js", "registerChanges")
    # added and removed results are counted in the summary, not listed
    assert sorted((r["id"], r["kind"]) for r in rows) == [("lines/a", "regression"), ("lines/b", "fix"),
                                                          ("lines/c", "disabled"), ("lines/d", "image changed")]
    d = next(r for r in rows if r["id"] == "lines/d")
    assert (d["pixels"], d["max_step"]) == (3, 40) and d["mask"].endswith("-change.png")
    assert d["b_link"] == "b/index.html#open=lines%2Fd&on=mesa"


def test_history_of_three_runs(tmp_path):
    """A column per run; regressions and fixes counted between consecutive runs only: mesa's lines/a passes in
    run 1, fails in run 2 (a regression of 2 against 1), passes in run 3 (a fix of 3 against 2)."""
    e, a, _ = base_images()
    dirs = []
    for k, verdict in enumerate((PASS, FAIL, PASS)):
        images = {"expected": e, "actual": a if verdict == FAIL else e}
        dirs.append(write_run(tmp_path / f"r{k}", [(result("lines/a", "mesa", verdict), images),
                                                   (result("lines/b", "mesa", PASS), {"expected": e, "actual": e})],
                              run_id=f"driver-{k}"))
    page = build_history(dirs, tmp_path / "h")
    html = page.read_text(encoding="utf-8")
    for label in "abc":
        assert (tmp_path / "h" / label / "index.html").is_file()
    cells = re.findall(r'<td class="hcell" data-backend="mesa" data-run="(\d)" data-regressions="(\d+)" '
                       r'data-fixes="(\d+)">', html)
    # rows: mesa's total, then mesa's family "lines"; a column per run
    assert cells == [("0", "0", "0"), ("1", "1", "0"), ("2", "0", "1")] * 2
    assert [r["kind"] for r in registered(tmp_path / "h" / "_report" / "changes-1.js", "registerChanges")] == \
        ["regression"]
    assert [r["kind"] for r in registered(tmp_path / "h" / "_report" / "changes-2.js", "registerChanges")] == \
        ["fix"]


def test_cli_report(run_dir, tmp_path, capsys):
    assert cli_main(["report", str(run_dir), "--out", str(tmp_path / "out")]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "out" / "index.html")
    assert cli_main(["report", str(tmp_path / "nowhere")]) == 2
    assert "no such results file" in capsys.readouterr().err
    assert cli_main(["report", str(run_dir), str(run_dir)]) == 2
    assert "needs --out" in capsys.readouterr().err
    assert cli_main(["report", str(run_dir), str(run_dir), str(run_dir), "--out", str(tmp_path / "three")]) == 0
    assert (tmp_path / "three" / "c" / "index.html").is_file()
    assert cli_main(["report", str(run_dir), str(run_dir), "--out", str(tmp_path / "cmp")]) == 0


def test_the_index_carries_reason_rules_and_the_vocabulary(tmp_path):
    from glconform.compare.verdict import VERDICTS
    from glconform.run.expectations import EXPECTED_FAILURE, NEW_FAILURE, UNEXPECTED_PASS
    r = result("triangles/fan", "mesa", FAIL, "gap 1 px", "expected failure", {"gap": 1},
               expectation_reason="softpipe gap on a shared edge",
               findings=[{"category": "gap", "rule": "gap", "message": "gap at (1, 1)", "pixels": [[1, 1]]},
                         {"category": "diamond-exit: violation", "rule": "rule 4", "message": "m", "pixels": []},
                         {"category": "gap", "rule": "gap", "message": "again", "pixels": []}])
    run = load_run(write_run(tmp_path / "run", [(r, {})]))
    index = report_index(run)
    entry = index["results"][0]
    assert entry["reason"] == "softpipe gap on a shared edge" and entry["rules"] == ["gap", "rule 4"]
    assert entry["sub"] == "triangles/fan" and entry["group"] == 0  # mesa is a GL driver
    v = index["vocabulary"]
    assert v["verdicts"] == list(VERDICTS) and v["failing"] == [FAIL, ERROR]
    assert v["expectations"] == {"new": NEW_FAILURE, "expected": EXPECTED_FAILURE, "unexpected": UNEXPECTED_PASS}
    assert index["rules"] == ["gap", "rule 4"]


def test_backends_are_grouped_by_kind_drivers_first(tmp_path):
    backends = [{"name": n, "kind": k} for n, k in (("ref", "reference"), ("dda", "classic"), ("ext", "exec"),
                                                    ("mesa", "gl"), ("plug", "plugin"), ("gl2", "gl"))]
    run = load_run(write_run(tmp_path / "run", [(result("lines/a", "ref", PASS), {})], backends=backends))
    m = conformance_matrix(run)
    assert m["backends"] == ["mesa", "gl2", "ext", "plug", "dda", "ref"]
    assert m["groups"] == [{"label": "GL drivers", "span": 2}, {"label": "plugins and exec adapters", "span": 2},
                           {"label": "textbook algorithms", "span": 1}, {"label": "reference", "span": 1}]


def test_detail_names_the_reference_and_backend_subpixel_bits_apart(tmp_path):
    backends = [{"name": "dda", "kind": "classic", "subpixel_bits": 0}]
    r = result("lines/a", "dda", PASS, stats={"subpixel_bits": 8.0, "reference_bits": 8.0})
    run_dir = write_run(tmp_path / "run", [(r, {})], backends=backends)
    build_report(run_dir)
    detail = result_detail(run_dir / "_report", 0)
    assert detail["bits"] == {"reference": 8, "backend": 0}


def test_geometry_overlay_of_a_lit_scene_is_its_lit_geometry():
    """The overlay leaves lighting out (it changes colours only): its edges and segments are still the snapped
    vertices of the lit scene as the reference's vertex pipeline produces them, clipped primitives included."""
    from glconform.reference.geometry import window_primitives
    from glconform.report.geometry import MAX_EDGES, _unique_edges, scene_geometry
    from glconform.run import suite_scenes
    lit = [s for s in suite_scenes() if s.lighting is not None]
    assert lit
    for scene in lit[::20]:
        lines, tris, _ = window_primitives(scene, 8)
        g = scene_geometry(scene, 8, 0.5)
        assert g["edges"] == (_unique_edges(tris.vertices)[:MAX_EDGES] / 256).ravel().tolist()
        assert g["segments"] == (lines.vertices.reshape(-1, 4)[:MAX_EDGES] / 256).ravel().tolist()
        assert len(tris.vertices) + len(lines.vertices) > 0


def test_geometry_overlay_is_the_reference_geometry():
    """By hand, 8x8 window, identity matrices (window = (ndc + 1) * 4): triangle (0,0) (4,0) (0,4); its edges each
    once; the tie band of 0.6 px holds the pixel centres within 0.6 px of an edge: row 0 x 0-3, column 0 y 0-3
    and (1,2), (2,1) on the hypotenuse x + y = 4 (|x + y + 1 - 4| / sqrt 2 <= 0.6): 9 pixels. The line from the
    centre of pixel (0, 2) to the centre of pixel (6, 2) exits the diamonds of pixels 0-5 (14.5.1): 6 fragments."""
    from glconform.report.geometry import scene_geometry
    from glconform.report.images import unpack_plane
    from glconform.scene.io import scene_from_dict

    def ndc(x, y):
        return [x / 4 - 1, y / 4 - 1, 0, 1]
    tri = scene_from_dict({"id": "t", "width": 8, "height": 8,
                           "draws": [{"mode": "triangles", "positions": [ndc(0, 0), ndc(4, 0), ndc(0, 4)]}]})
    g = scene_geometry(tri, 8, 0.6)
    edges = {tuple(g["edges"][i:i + 4]) for i in range(0, len(g["edges"]), 4)}
    assert edges == {(0, 0, 4, 0), (0, 0, 0, 4), (0, 4, 4, 0)} and g["segments"] == []
    band = unpack_plane(g["band_mask"]["data"], 8, 8, 1)
    want = {(x, 0) for x in range(4)} | {(0, y) for y in range(4)} | {(1, 2), (2, 1)}
    assert {(int(x), int(y)) for y, x in zip(*np.nonzero(band))} == want
    line = scene_from_dict({"id": "l", "width": 8, "height": 8,
                            "draws": [{"mode": "lines", "positions": [ndc(0.5, 2.5), ndc(6.5, 2.5)]}]})
    g = scene_geometry(line, 8, None)
    assert g["segments"] == [0.5, 2.5, 6.5, 2.5] and g["band_mask"] is None
    frags = unpack_plane(g["fragments"]["data"], 8, 8, 1)
    assert {(int(x), int(y)) for y, x in zip(*np.nonzero(frags))} == {(x, 2) for x in range(6)}
