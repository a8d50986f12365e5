"""Triage in a real headless Chromium, on a real run: softpipe's known gap in triangles/fan/n12/off-grid (the
pixel centre (11.5, 7.5) lies on a shared edge at 4 subpixel bits, conformance/expectations/osmesa-softpipe.txt),
softpipe's rule 1 on a wide diagonal line, the counted fan on Bresenham's edge walking, and the reference. A
second run of the same scenes that does not accept the allowed line deviations (a tolerance change: the same
pixels, softpipe's allowed deviation on a shallow line now fails) is the comparison's run B. One browser for the
module; each test checks one item of the triage workflow."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from test_report import result, write_run

from glconform.compare.verdict import FAIL, VERDICTS
from glconform.report import build_history, build_report
from glconform.report.model import EXPECTATIONS

GAP_SCENE = "triangles/fan/n12/off-grid"
LINE_SCENE = "lines/wide/width5/diagonal/centre"
FAN_SCENE = "examples/watertight-fan"
ALLOWED_SCENE = "lines/octant1/slope0.10/offset0.00-0.00"  # softpipe: pass (allowed deviation)
BACKENDS = ["osmesa-softpipe", "bresenham", "reference"]

webdriver = pytest.importorskip("selenium.webdriver", reason="install: pip install selenium")
from chromium import browser, no_script_errors, require_chromium  # noqa: E402,F401 (fixtures)
from report_files import result_detail  # noqa: E402
require_chromium()

from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(run A, run B, page A, page B, the multi-run page): the same scenes, B without the line deviations."""
    from glconform.backends.base import BackendUnavailable
    from glconform.run import run_suite, suite_scenes
    from glconform.run.golden import default_references_dir
    root = Path(__file__).resolve().parents[1]
    scenes = [s for s in suite_scenes() if s.id in (GAP_SCENE, LINE_SCENE, FAN_SCENE, ALLOWED_SCENE)]
    assert len(scenes) == 4
    base = tmp_path_factory.mktemp("triage")
    dirs = []
    for name, overrides in (("a", None), ("b", {"line_deviations": False})):
        try:
            run_suite(scenes, BACKENDS, base / name, default_references_dir(), root / "conformance" / "expectations",
                      tolerance_overrides=overrides)
        except BackendUnavailable as e:
            pytest.skip(str(e))
        dirs.append(base / name)
    pages = [build_report(d) for d in dirs]
    return dirs[0], dirs[1], pages[0], pages[1], build_history(dirs, base / "history")


def results_of(run_dir: Path) -> list[dict]:
    return json.loads((run_dir / "results.json").read_text())["results"]


def find(run_dir: Path, scene_id: str, backend: str) -> tuple[int, dict]:
    return next((n, r) for n, r in enumerate(results_of(run_dir)) if r["scene_id"] == scene_id
                and r["backend"] == backend)


def open_page(driver, page: Path, fragment: str = ""):
    driver.get(page.as_uri() + fragment)
    WebDriverWait(driver, 20).until(lambda d: d.execute_script(
        "return document.body.getAttribute('data-ready') === 'true'"))


def open_result(driver, page: Path, scene_id: str, backend: str):
    from urllib.parse import urlencode
    open_page(driver, page, "#" + urlencode({"open": scene_id, "on": backend}))
    WebDriverWait(driver, 20).until(lambda d: d.execute_script(
        "return document.getElementById('panel').getAttribute('data-pixels-ready') === 'true'"))


def text(driver, element_id: str) -> str:
    return driver.find_element(By.ID, element_id).text


def js(driver, script: str, *args):
    return driver.execute_script(script, *args)


def test_why_the_panel_gives_the_expectations_reason_and_the_page_takes_the_vocabulary_as_data(browser, runs):
    run_a, _, page, _, _ = runs
    _, gap = find(run_a, GAP_SCENE, "osmesa-softpipe")
    assert gap["verdict"] == FAIL and gap["expectation"] == "expected failure"
    assert gap["expectation_reason"].startswith("softpipe gap: the centre (11.5, 7.5)")
    open_result(browser, page, GAP_SCENE, "osmesa-softpipe")
    assert text(browser, "expectation-reason") == "expected failure: " + gap["expectation_reason"]
    # the expected-failure cell of the list carries the reason too
    script = (page.parent / "_report" / "static" / "report.js").read_text()
    for word in [v for v in VERDICTS if v != "pass"] + [e for e in EXPECTATIONS if e]:
        assert f"'{word}'" not in script, word  # no second copy of the vocabulary in the page's script


def test_loupe_shows_the_neighbourhood_and_panes_scroll_to_the_marker(browser, tmp_path):
    """A 2048 x 2048 scene with one wrong pixel at (1500, 1800): at 32x the panes clip, "next worst pixel"
    scrolls every pane to it, and the loupe's text shows it as the only one missing."""
    size = 2048
    e = np.zeros((size, size, 4), np.uint8)
    e[..., 3] = 255
    e[1790:1810, 1490:1510] = (200, 200, 200, 255)
    a = e.copy()
    a[1800, 1500] = (0, 0, 0, 255)
    cats = np.zeros((size, size), np.uint8)
    cats[1800, 1500] = 3  # gap
    r = result("triangles/big", "mesa", FAIL, "gap 1 px", counts={"gap": 1})
    run_dir = write_run(tmp_path / "big", [(r, {"expected": e, "actual": a, "categories": cats})])
    data = json.loads((run_dir / "results.json").read_text())
    data["scenes"]["triangles/big"].update(width=size, height=size)
    (run_dir / "results.json").write_text(json.dumps(data))
    page = build_report(run_dir)
    open_page(browser, page, "#r=0")
    WebDriverWait(browser, 30).until(lambda d: js(d, "return document.getElementById('panel')"
                                                     ".getAttribute('data-pixels-ready') === 'true'"))
    js(browser, "var z = document.getElementById('zoom'); z.value = 32; z.dispatchEvent(new Event('input'))")
    browser.find_element(By.ID, "next-worst").click()
    assert text(browser, "insp-xy") == "x 1500, y 1800"
    inside = js(browser, """
        return Array.from(document.querySelectorAll('.pane-scroll')).filter(b => b.querySelector('img')).map(b => {
          var m = b.querySelector('.marker').getBoundingClientRect(), v = b.getBoundingClientRect();
          return m.left >= v.left && m.right <= v.right && m.top >= v.top && m.bottom <= v.bottom &&
                 b.scrollWidth > b.clientWidth; });""")
    assert inside and all(inside)
    ascii_rows = text(browser, "loupe-ascii").splitlines()
    row = next(line for line in ascii_rows if "<- y 1800" in line)
    assert row.split()[1] == "###-###"  # x 1497-1503: covered, the missing pixel, covered
    assert "(1500, 1800) reference 200,200,200,255 actual 0,0,0,255" in text(browser, "loupe-ascii")


def test_geometry_overlays_and_the_hit_count_view(browser, runs):
    run_a, _, page, _, _ = runs
    n, _ = find(run_a, GAP_SCENE, "osmesa-softpipe")
    detail = result_detail(run_a / "_report", n)
    geometry = json.loads(re.fullmatch(r'glconform\.registerGeometry\("[^"]+",(.*)\);\n',
                                       (run_a / detail["geometry_file"]).read_text(), re.S).group(1))
    # softpipe claims 4 subpixel bits but its coverage shows no snapping (the subpixel probe, run.convention): the
    # reference is drawn at 8 bits for it
    assert geometry["bits"] == 8 and len(geometry["edges"]) == 4 * 24  # a closed fan of 12: 24 distinct edges
    open_result(browser, page, GAP_SCENE, "osmesa-softpipe")
    path = browser.find_element(By.CSS_SELECTOR, "#view-actual svg path.edge").get_attribute("d")
    assert path.count("M") == 24
    # the tie band (don't care) paints the band's pixels on the masks canvas, and only when asked
    band = "return (function () { var c = document.querySelector('#view-actual canvas.masks');" \
           " var d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data, n = 0;" \
           " for (var i = 3; i < d.length; i += 4) if (d[i]) n++; return n; })()"
    assert js(browser, band) == 0
    browser.find_element(By.ID, "layer-band").click()
    assert js(browser, band) == geometry["band_mask"]["count"] > 0
    # the counted fan: 16/255 per hit, stretched so the brightest value is 255
    open_result(browser, page, FAN_SCENE, "bresenham")
    browser.find_element(By.ID, "stretch").click()
    assert browser.find_element(By.CSS_SELECTOR, "#view-actual img").get_attribute("src").startswith("data:image/png")
    assert text(browser, "caption-expected").startswith("reference (stretched \u00d7")
    # the lines' expected diamond-exit fragments, as a layer of the line scene
    open_result(browser, page, LINE_SCENE, "osmesa-softpipe")
    browser.find_element(By.ID, "layer-fragments").click()
    n, _ = find(run_a, LINE_SCENE, "osmesa-softpipe")
    line = result_detail(run_a / "_report", n)
    line_geometry = json.loads(re.fullmatch(r'glconform\.registerGeometry\("[^"]+",(.*)\);\n',
                                            (run_a / line["geometry_file"]).read_text(), re.S).group(1))
    dots = browser.find_element(By.CSS_SELECTOR, "#view-actual svg path.fragment").get_attribute("d")
    assert dots.count("M") == line_geometry["fragments"]["count"] > 0  # a dot per expected fragment
    assert browser.find_elements(By.CSS_SELECTOR, "#view-actual svg path.segment")


def test_a_finding_is_a_link_to_its_pixels(browser, runs):
    _, _, page, _, _ = runs
    open_result(browser, page, GAP_SCENE, "osmesa-softpipe")
    js(browser, "document.getElementById('zoom').value = 1; document.getElementById('zoom').dispatchEvent("
                "new Event('input')); glconform.showPixel(0, 0);")
    row = next(tr for tr in browser.find_elements(By.CSS_SELECTOR, "#findings tr.finding")
               if tr.find_elements(By.TAG_NAME, "td")[1].text == "gap")
    row.click()
    assert "selected" in row.get_attribute("class")
    assert text(browser, "insp-xy") == "x 11, y 7" and text(browser, "insp-category") == "gap"
    # the finding's pixel is painted on every pane's mask layer (canvas rows top-down: y 7 of 20 is row 12)
    painted = js(browser, """
        return Array.from(document.querySelectorAll('.pane canvas.masks')).map(c => {
          var h = c.height; return Array.from(c.getContext('2d').getImageData(11, h - 1 - 7, 1, 1).data); });""")
    assert painted and all(p == [255, 0, 255, 230] for p in painted)
    assert "-" in text(browser, "loupe-ascii").splitlines()[4]  # the loupe moved there: the gap is '-' in row y 7


def test_triage_order_and_the_matrix_above_the_fold(browser, runs):
    _, _, page, _, _ = runs
    browser.set_window_size(1280, 900)
    try:
        open_page(browser, page)
        heads = js(browser, "return Array.from(document.querySelectorAll('#matrix th.backend'))"
                            ".map(t => t.textContent)")
        assert heads == BACKENDS  # drivers, textbook algorithms, reference
        groups = js(browser, "return Array.from(document.querySelectorAll('#matrix th.group')).map(t => t.textContent)")
        assert groups == ["GL drivers", "textbook algorithms", "reference"]
        box = js(browser, "var r = document.getElementById('matrix').getBoundingClientRect();"
                          "return [r.right, r.bottom, window.innerWidth, window.innerHeight];")
        assert box[0] <= box[2] and box[1] <= box[3]
        first = js(browser, "return document.querySelector('#results-body tr td:nth-child(2)').textContent")
        assert first == "osmesa-softpipe"  # worst first puts the driver's failures before Bresenham's
    finally:
        browser.set_window_size(1400, 1000)


def test_compare_view_names_a_tolerance_change_and_blinks_between_runs(browser, runs):
    *_, history = runs
    open_page(browser, history)
    counts = js(browser, "return Object.fromEntries(Array.from(document.querySelectorAll('#summary .kind')).map("
                         "a => [a.dataset.kind, +a.dataset.count]));")
    assert counts["tolerance changed"] >= 1 and counts["fix"] == 0 and counts["added"] == counts["removed"] == 0
    row = browser.find_element(By.CSS_SELECTOR, f'tr.change[data-id="{ALLOWED_SCENE}"]')
    cells = [td.text for td in row.find_elements(By.TAG_NAME, "td")]
    assert cells[:4] == ["tolerance changed", ALLOWED_SCENE, "osmesa-softpipe", "pass (allowed deviation) → fail"]
    assert cells[5] == "identical pixels, tolerance changed"
    row.click()
    slider = browser.find_element(By.ID, "ab-slider")
    js(browser, "arguments[0].value = 30; arguments[0].dispatchEvent(new Event('input'))", slider)
    assert js(browser, "return document.querySelector('#ab-stack .ab-b').style.clipPath") == "inset(0px 0px 0px 30%)"
    browser.find_element(By.ID, "ab-blink").click()
    WebDriverWait(browser, 3).until(lambda d: js(d, "return document.querySelector('#ab-stack .ab-b')"
                                                    ".style.visibility") == "hidden")
    # a change links to each run's panel by (backend, scene id)
    assert row.find_element(By.CSS_SELECTOR, 'a[href^="b/"]').get_attribute("href").endswith(
        "b/index.html#open=lines%2Foctant1%2Fslope0.10%2Foffset0.00-0.00&on=osmesa-softpipe")


def test_search_rule_filter_url_state_and_permalinks(browser, runs):
    run_a, run_b, page_a, page_b, _ = runs
    open_page(browser, page_a)
    browser.find_element(By.ID, "f-search").send_keys("rule 1")
    ids = js(browser, "return Array.from(document.querySelectorAll('#results-body td.id')).map(t => t.textContent)")
    # the wide line breaks rule 1; the shallow line's allowed deviations are rule 1's too; the fan has no line
    assert LINE_SCENE in ids and GAP_SCENE not in ids and FAN_SCENE not in ids
    assert "q=rule+1" in js(browser, "return location.hash")
    js(browser, "document.getElementById('f-search').value = ''; document.getElementById('f-search')"
                ".dispatchEvent(new Event('input'))")
    select = browser.find_element(By.ID, "f-rule")
    assert "gap" in [o.get_attribute("value") for o in select.find_elements(By.TAG_NAME, "option")]
    js(browser, "arguments[0].value = 'gap'; arguments[0].dispatchEvent(new Event('change'))", select)
    rows = js(browser, "return Array.from(document.querySelectorAll('#results-body tr')).map("
                       "tr => [tr.children[0].textContent, tr.children[1].textContent])")
    assert [GAP_SCENE, "osmesa-softpipe"] in rows
    browser.find_element(By.CSS_SELECTOR, f'#results-body a[data-n]').click()
    WebDriverWait(browser, 10).until(lambda d: d.find_element(By.ID, "panel").is_displayed())
    href = browser.find_element(By.ID, "permalink").get_attribute("href")
    fragment = href[href.index("#"):]
    assert "rule=gap" in fragment and "open=" in fragment and "on=" in fragment
    # the same fragment in run B's report: the same filter and the same (backend, scene id), at another index
    open_page(browser, page_b, fragment)
    WebDriverWait(browser, 10).until(lambda d: d.find_element(By.ID, "panel").is_displayed())
    assert browser.find_element(By.ID, "f-rule").get_attribute("value") == "gap"
    title = js(browser, "return document.querySelector('#panel-title .scene-id').textContent")
    backend = js(browser, "return document.querySelector('#panel .backend').textContent")
    first_open = re.search(r"open=([^&]+)&on=([^&]+)", fragment)
    from urllib.parse import unquote_plus
    assert (title, backend) == (unquote_plus(first_open.group(1)), unquote_plus(first_open.group(2)))


def test_copy_a_finding_as_text_and_export_the_repro(browser, runs):
    run_a, _, page, _, _ = runs
    open_result(browser, page, GAP_SCENE, "osmesa-softpipe")
    row = next(tr for tr in browser.find_elements(By.CSS_SELECTOR, "#findings tr.finding")
               if tr.find_elements(By.TAG_NAME, "td")[1].text == "gap")
    row.find_element(By.CSS_SELECTOR, "button.copy").click()
    WebDriverWait(browser, 5).until(lambda d: d.find_element(By.ID, "copy-text").get_attribute("data-copied"))
    copied = browser.find_element(By.ID, "copy-text").get_attribute("value")
    assert copied.startswith(f"glconform: {GAP_SCENE} on osmesa-softpipe: fail (expected failure)")
    assert "rule: gap (gap): " in copied and "GL_RENDERER: softpipe" in copied
    assert "GL_SUBPIXEL_BITS: 4; reference rendered at 8 subpixel bits" in copied  # the measured grid: float
    art = copied[copied.index("around (11, 7)"):copied.index("scene (JSON):")]
    assert re.search(r"^\s+7 \S*-\S*\s+<- y 7$", art, re.M)  # the gap, in the row of y 7
    scene = json.loads(copied[copied.index("scene (JSON):") + len("scene (JSON):"):].strip())
    assert scene["id"] == GAP_SCENE
    link = browser.find_element(By.ID, "export-repro")
    assert link.get_attribute("download") == "repro.c"
    from urllib.parse import unquote, urlparse
    source = Path(unquote(urlparse(link.get_attribute("href")).path)).read_text()
    assert "glDrawArrays(GL_TRIANGLE_FAN" in source and "x0 = 8, x1 = 14, y0 = 4, y1 = 10" in source


def test_a_passing_difference_shows_the_repro_command_and_the_command_works(browser, runs, tmp_path):
    """Repro programs are written for failing results only; softpipe's allowed deviation shows the command that
    writes one, and that command, run in the report's folder, writes a program drawing the scene."""
    import shlex
    from glconform.cli import main
    run_a, _, page, _, _ = runs
    n, r = find(run_a, ALLOWED_SCENE, "osmesa-softpipe")
    assert r["verdict"] == "pass (allowed deviation)" and r["counts"]
    open_result(browser, page, ALLOWED_SCENE, "osmesa-softpipe")
    assert browser.find_elements(By.ID, "export-repro") == []
    command = js(browser, "return document.querySelector('#repro-command code').textContent")
    words = shlex.split(command)
    assert words[:2] == ["glconform", "repro"] and words[3:5] == ["--backend", "osmesa-softpipe"]
    assert not any(p.name.endswith(".c") and p.stem == str(n) for p in (run_a / "_report").rglob("*.c"))
    out = tmp_path / "repro.c"
    assert main(["repro", str(run_a / words[2]), *words[3:-1], str(out)]) == 0
    assert "glDrawArrays(GL_LINES" in out.read_text() and ALLOWED_SCENE in out.read_text()


def test_description_and_subpixel_bits_apart(browser, runs):
    run_a, _, page, _, _ = runs
    scenes = json.loads((run_a / "results.json").read_text())["scenes"]
    open_result(browser, page, FAN_SCENE, "bresenham")
    assert text(browser, "scene-description") == scenes[FAN_SCENE]["description"] != ""
    stats = {tr.find_element(By.TAG_NAME, "th").text: tr.find_element(By.TAG_NAME, "td").text
             for tr in browser.find_elements(By.CSS_SELECTOR, "#stats tr")}
    assert stats["reference subpixel bits"] == "8"
    assert stats["bresenham subpixel bits"] == "0 (integer vertex positions)"
    assert "subpixel_bits" not in stats and "reference_bits" not in stats
    open_result(browser, page, GAP_SCENE, "osmesa-softpipe")
    stats = {tr.find_element(By.TAG_NAME, "th").text: tr.find_element(By.TAG_NAME, "td").text
             for tr in browser.find_elements(By.CSS_SELECTOR, "#stats tr")}
    assert stats["reference subpixel bits"] == "8" and stats["osmesa-softpipe subpixel bits"] == "4"
