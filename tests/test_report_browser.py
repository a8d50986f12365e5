"""The report in a real headless Chromium, opened from file:// as a person opens it: the matrix shows the run's
counts, the failures-only filter hides passing scenes, hostile ids stay text, the pixel inspector reports the
right values for known pixels after a real pointer move, blink swaps the images, n/p step through failures."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import unquote

import pytest

import numpy as np
from test_report import EVIL_ID, H, W, base_images, result, standard_results, two_runs, write_run

from glconform.compare.verdict import FAIL, PASS
from glconform.report import build_comparison, build_report
from glconform.report.images import category_overlay, difference_magnitude, heat_map


webdriver = pytest.importorskip("selenium.webdriver", reason="install: pip install selenium")
from chromium import browser, no_script_errors, require_chromium  # noqa: E402,F401 (fixtures)
from report_files import details  # noqa: E402
require_chromium()

from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    run = write_run(tmp_path_factory.mktemp("browser") / "run", standard_results())
    return build_report(run)


def open_page(driver, page: Path, fragment: str = ""):
    driver.get(page.as_uri() + fragment)
    WebDriverWait(driver, 10).until(lambda d: d.execute_script(
        "return document.body.getAttribute('data-ready') === 'true'"))


def open_scene(driver, page: Path, n: int):
    open_page(driver, page, f"#r={n}")
    WebDriverWait(driver, 10).until(lambda d: d.execute_script(
        "var p = document.getElementById('panel'); return p.getAttribute('data-pixels-ready') === 'true'"))


def text(driver, element_id: str) -> str:
    return driver.find_element(By.ID, element_id).text


def open_result(driver) -> tuple[str, str] | None:
    """The (backend, scene id) the URL opens, or None."""
    got = driver.execute_script("var p = new URLSearchParams(location.hash.slice(1));"
                                "return p.get('open') === null ? null : [p.get('on'), p.get('open')];")
    return tuple(got) if got else None


def visible_rows(driver) -> list[tuple[str, str]]:
    return [tuple(r) for r in driver.execute_script(
        "return Array.from(document.querySelectorAll('#results-body tr')).map("
        "  tr => [tr.querySelector('td.id').textContent, tr.getAttribute('data-verdict')]);")]


# family, backend -> pass, allowed, fail, error, skip (from standard_results, by hand)
EXPECTED_CELLS = {
    ("lines", "mesa"): [1, 0, 1, 0, 0], ("lines", "evil"): [0, 1, 0, 0, 0],
    ("triangles", "mesa"): [0, 0, 1, 0, 0], ("triangles", "evil"): [0, 0, 0, 1, 0],
    ("lighting", "mesa"): [1, 0, 0, 0, 0], ("lighting", "evil"): [0, 0, 0, 0, 1],
}


def test_matrix_shows_the_counts_of_the_results(browser, report):
    open_page(browser, report)
    cells = browser.execute_script("""
        return Array.from(document.querySelectorAll('#matrix tbody tr:not(.sub) td.cell')).map(td => ({
          family: td.dataset.family, backend: td.dataset.backend, new: +td.dataset.new,
          expected: +td.dataset.expected,
          counts: ['pass', 'allowed', 'fail', 'error', 'skip'].map(
            k => { var s = td.querySelector('[data-verdict="' + k + '"]'); return s ? +s.textContent : 0; })}));""")
    shown = {(c["family"], c["backend"]): c["counts"] for c in cells if c["backend"]}
    assert shown == EXPECTED_CELLS
    news = {(c["family"], c["backend"]): (c["new"], c["expected"]) for c in cells if c["backend"]}
    assert news[("lines", "mesa")] == (1, 0) and news[("triangles", "mesa")] == (0, 1)
    assert text(browser, "f-count") == "showing 7 of 7"
    loaded = browser.execute_script(
        "return Array.from(document.querySelectorAll('[src], link[href]')).map(e => e.src || e.href)")
    assert len(loaded) >= 3 and all(url.startswith("file://") for url in loaded)
    # the driver string with a script tag is text in the backends table, and nothing ran
    assert "<script>alert('renderer')</script>" in browser.find_element(By.ID, "backends").text


def test_sub_family_rows_on_demand(browser, report):
    open_page(browser, report)
    subs = browser.find_elements(By.CSS_SELECTOR, '#matrix tr.sub[data-parent="lines"]')
    assert [tr.get_attribute("data-family") for tr in subs] == ["lines/a", "lines/b"]
    assert not any(tr.is_displayed() for tr in subs)
    browser.find_element(By.CSS_SELECTOR, '#matrix .expand[data-family="lines"]').click()
    assert all(tr.is_displayed() for tr in subs)
    # lines/a: mesa pass, evil pass (allowed deviation)
    cell = browser.find_element(By.CSS_SELECTOR, '#matrix tr.sub[data-family="lines/a"] td[data-backend="evil"]')
    assert cell.find_element(By.CSS_SELECTOR, '[data-verdict="allowed"]').text == "1"
    cell.click()
    assert visible_rows(browser) == [("lines/a", "pass (allowed deviation)")]


def test_failures_only_hides_passing_scenes_and_ids_stay_text(browser, report):
    open_page(browser, report)
    browser.find_element(By.ID, "f-failures").click()
    rows = visible_rows(browser)
    assert sorted(v for _, v in rows) == ["error", "fail", "fail"]
    assert text(browser, "f-count") == "showing 3 of 7"
    search = browser.find_element(By.ID, "f-search")
    search.send_keys("<img")
    assert visible_rows(browser) == [(EVIL_ID, "fail")]
    assert browser.execute_script("return document.querySelectorAll('img[src=x], #results img').length") == 0
    browser.find_element(By.ID, "f-reset").click()
    assert len(visible_rows(browser)) == 7
    # a matrix count selects its family, backend and verdict
    browser.find_element(By.CSS_SELECTOR, '#matrix td[data-family="lines"][data-backend="mesa"] '
                                          '[data-verdict="fail"]').click()
    assert visible_rows(browser) == [("lines/b", "fail")]


def hover_pixel(driver, kind: str, x: int, y: int, height: int = H):
    """Move the pointer over window pixel (x, y) of one view (y counts from the bottom row)."""
    img = driver.find_element(By.CSS_SELECTOR, f"#view-{kind} img")
    zoom = driver.execute_script("return arguments[0].getBoundingClientRect().width / +arguments[0].dataset.w",
                                 img)
    size = img.size
    row = height - 1 - y
    dx = int((x + 0.5) * zoom - size["width"] / 2)
    dy = int((row + 0.5) * zoom - size["height"] / 2)
    ActionChains(driver).move_to_element_with_offset(img, dx, dy).perform()


def test_pixel_inspector_reports_known_pixels(browser, report, tmp_path):
    open_scene(browser, report, 1)  # lines/b: see test_report.base_images
    hover_pixel(browser, "actual", 6, 4)
    assert text(browser, "insp-xy") == "x 6, y 4"
    assert text(browser, "insp-expected") == "0, 0, 0, 255"
    assert text(browser, "insp-actual") == "10, 20, 30, 128"
    assert text(browser, "insp-diff").startswith("127 ")
    assert text(browser, "insp-category") == "diamond-exit: violation"
    hover_pixel(browser, "heat", 2, 1)
    assert text(browser, "insp-xy") == "x 2, y 1"
    assert text(browser, "insp-expected") == "255, 0, 0, 255"
    assert text(browser, "insp-actual") == "0, 0, 0, 255"
    assert text(browser, "insp-diff").startswith("255 ")
    assert text(browser, "insp-category") == "diamond-exit: allowed"
    hover_pixel(browser, "expected", 0, 0)
    assert (text(browser, "insp-xy"), text(browser, "insp-category")) == ("x 0, y 0", "match")
    # the worst failing pixel first (the violation, 127), then pixels within the rules (the allowed one, 255)
    browser.find_element(By.ID, "next-worst").click()
    assert text(browser, "insp-xy") == "x 6, y 4"
    browser.find_element(By.TAG_NAME, "body").send_keys("w")
    assert text(browser, "insp-xy") == "x 2, y 1"
    browser.find_element(By.TAG_NAME, "body").send_keys("w")
    assert text(browser, "insp-xy") == "x 6, y 4"  # and round again
    assert text(browser, "heat-max") == "255"
    browser.save_screenshot(str(tmp_path / "scene-panel.png"))
    assert (tmp_path / "scene-panel.png").stat().st_size > 10_000


def drawn_pixels(driver, kind: str) -> np.ndarray:
    """The (H, W, 4) pixels of a view's picture as the page drew it, top row first."""
    WebDriverWait(driver, 10).until(lambda d: d.execute_script(
        f"var i = document.querySelector('#view-{kind} img'); return i.complete && i.naturalWidth === {W};"))
    return np.array(driver.execute_script(f"""
        var i = document.querySelector('#view-{kind} img'), c = document.createElement('canvas');
        c.width = i.naturalWidth; c.height = i.naturalHeight;
        var ctx = c.getContext('2d');
        ctx.drawImage(i, 0, 0);
        return Array.from(ctx.getImageData(0, 0, c.width, c.height).data);"""), np.uint8).reshape(H, W, 4)


def test_heat_map_and_overlay_drawn_in_the_page_are_the_python_maps(browser, report):
    """The page draws both from the pixel planes: images.heat_map's pixels exactly, and images.category_overlay's
    (its categories exactly, the dimmed reference under them within 1 LSB: the luma's float order may differ);
    window row y is picture row H - 1 - y."""
    open_scene(browser, report, 1)  # lines/b: see test_report.base_images
    e, a, c = base_images()
    heat, peak = heat_map(difference_magnitude(e, a))
    assert peak == 255 and len(np.unique(heat.reshape(-1, 4), axis=0)) >= 3
    assert np.array_equal(drawn_pixels(browser, "heat"), heat[::-1])
    drawn, overlay, painted = drawn_pixels(browser, "categories"), category_overlay(c, e)[::-1], (c > 0)[::-1]
    assert painted.sum() == 2 and np.array_equal(drawn[painted], overlay[painted])
    assert np.abs(drawn.astype(int) - overlay).max() <= 1


def test_blink_swaps_reference_and_actual(browser, report):
    open_scene(browser, report, 1)
    img = browser.find_element(By.CSS_SELECTOR, "#view-actual img")
    assert img.get_attribute("src").endswith("/images/1-actual.png")
    body = browser.find_element(By.TAG_NAME, "body")
    body.send_keys("b")
    assert img.get_attribute("src").endswith("/images/1-expected.png")
    assert text(browser, "caption-actual") == "reference (blink)"
    browser.find_element(By.ID, "blink").click()
    assert img.get_attribute("src").endswith("/images/1-actual.png")
    assert text(browser, "caption-actual") == "actual"


def test_zoom_magnifies_with_crisp_pixels(browser, report):
    open_scene(browser, report, 1)
    img = browser.find_element(By.CSS_SELECTOR, "#view-expected img")
    assert browser.execute_script("return getComputedStyle(arguments[0]).imageRendering", img) == "pixelated"
    width = img.size["width"]
    assert width % 8 == 0 and width > 8  # an integer magnification of the 8-pixel-wide image
    browser.find_element(By.TAG_NAME, "body").send_keys("+")
    assert img.size["width"] == width + 8
    browser.find_element(By.ID, "zoom-out").click()
    browser.find_element(By.ID, "zoom-out").click()
    assert img.size["width"] == width - 8 and text(browser, "zoom-label") == f"{width // 8 - 1}\u00d7"


def test_keys_step_through_failures(browser, report):
    open_page(browser, report)
    body = browser.find_element(By.TAG_NAME, "body")
    # worst first: the new failure lines/b (1), the error triangles/t1 (4), the expected failure (3); the URL
    # names the open result by backend and scene id
    body.send_keys("n")
    WebDriverWait(browser, 5).until(lambda d: open_result(d) == ("mesa", "lines/b"))
    body.send_keys("n")
    WebDriverWait(browser, 5).until(lambda d: open_result(d) == ("evil", "triangles/t1"))
    WebDriverWait(browser, 5).until(lambda d: "GL_OUT_OF_MEMORY" in d.find_element(By.ID, "panel").text)
    assert "</script><b>x</b>" in browser.find_element(By.CSS_SELECTOR, "pre.error-output").text
    assert browser.find_element(By.ID, "no-images").is_displayed()  # the error left no image
    body.send_keys("b")  # blink and zoom keys do nothing here, and break nothing
    body.send_keys("+")
    body.send_keys("n")
    WebDriverWait(browser, 5).until(lambda d: open_result(d) == ("mesa", EVIL_ID))
    # the panel's title is rebuilt when the scene's data arrives: read it in the page, where it cannot go stale
    WebDriverWait(browser, 5).until(lambda d: d.execute_script(
        "var t = document.querySelector('#panel-title .scene-id'); return t && t.textContent;") == EVIL_ID)
    body.send_keys("p")
    WebDriverWait(browser, 5).until(lambda d: open_result(d) == ("evil", "triangles/t1"))
    body.send_keys("\ue00c")  # Escape
    WebDriverWait(browser, 5).until(lambda d: not d.find_element(By.ID, "panel").is_displayed())


def test_results_of_one_scene_come_from_its_one_data_file(browser, report):
    """lines/a on mesa (identical) and on evil (endpoint moved) are two results of one scene: the page loads the
    scene's data file once and each panel shows its own result."""
    browser.get("about:blank")  # a fresh document: no data file loaded yet
    open_page(browser, report, "#open=lines/a&on=mesa")
    WebDriverWait(browser, 5).until(lambda d: "identical" in d.find_element(By.ID, "panel").text)
    browser.execute_script("location.hash = 'open=lines/a&on=evil';")
    WebDriverWait(browser, 5).until(lambda d: "endpoint moved" in d.find_element(By.ID, "panel").text)
    loaded = browser.execute_script("return Array.from(document.querySelectorAll('script[src*=\"/data/\"]'))"
                                    ".map(s => s.getAttribute('src'));")
    assert len(loaded) == 1, loaded
    held = details(report.parent / unquote(loaded[0]))
    assert sorted((d["result"]["scene_id"], d["result"]["backend"]) for d in held.values()) == \
        [("lines/a", "evil"), ("lines/a", "mesa")]


def test_comparison_page(browser, tmp_path):
    run_a, run_b = two_runs(tmp_path)
    page = build_comparison(run_a, run_b, tmp_path / "cmp")
    browser.get(page.as_uri())
    WebDriverWait(browser, 10).until(lambda d: d.execute_script(
        "return document.body.getAttribute('data-ready') === 'true'"))
    counts = browser.execute_script(
        "return Object.fromEntries(Array.from(document.querySelectorAll('#summary .kind')).map("
        "  a => [a.dataset.kind, +a.dataset.count]));")
    assert counts == {"regression": 1, "fix": 1, "tolerance changed": 0, "expectation changed": 0,
                      "image changed": 1, "enabled": 0, "disabled": 1, "added": 1, "removed": 1, "unchanged": 1}
    browser.find_element(By.ID, "c-search").send_keys("lines/d")
    assert text(browser, "c-count") == "showing 1 of 4 changes"
    # the link into report B opens that scene's panel
    browser.find_element(By.CSS_SELECTOR, 'tr.change[data-id="lines/d"] a[href^="b/"]').click()
    WebDriverWait(browser, 10).until(lambda d: d.execute_script(
        "var t = document.querySelector('#panel-title .scene-id'); return t && t.textContent === 'lines/d';"))


def test_long_lists_are_listed_a_page_at_a_time(browser, tmp_path):
    results = [(result(f"lines/p{n:03d}", "mesa", FAIL if n % 3 == 0 else PASS), {}) for n in range(450)]
    open_page(browser, build_report(write_run(tmp_path / "run", results)))
    assert text(browser, "f-count") == "showing 450 of 450"
    assert len(visible_rows(browser)) == 200
    more = browser.find_element(By.ID, "more-rows")
    assert more.text == "show 200 more (250 not listed yet)"
    browser.execute_script("arguments[0].click()", more)
    assert len(visible_rows(browser)) in (400, 450)  # scrolling to the button may list the last page too
    # filters and search look at every result, listed or not
    browser.find_element(By.ID, "f-search").send_keys("p449")
    assert visible_rows(browser) == [("lines/p449", "pass")]
    browser.find_element(By.ID, "f-search").clear()
    browser.find_element(By.ID, "f-failures").click()
    assert text(browser, "f-count") == "showing 150 of 450" and len(visible_rows(browser)) == 150
    assert not browser.find_element(By.ID, "results-more").is_displayed()


def test_a_real_run_reads_right_in_the_page(browser, tmp_path):
    # the whole chain: glconform.run on the example scenes (reference and Bresenham) -> report -> page
    import json

    from glconform.run.golden import default_references_dir
    from glconform.run import run_suite, suite_scenes
    run_dir = tmp_path / "real"
    summary = run_suite(suite_scenes(["examples"]), ["reference", "bresenham"], run_dir, default_references_dir())
    page = build_report(run_dir)
    open_page(browser, page)
    cells = browser.execute_script("""
        return Array.from(document.querySelectorAll('#matrix tbody tr:not(.sub) td.cell')).filter(td => td.dataset.backend)
          .map(td => [td.dataset.backend, ['pass', 'allowed', 'fail', 'error', 'skip'].map(
            k => { var s = td.querySelector('[data-verdict="' + k + '"]'); return s ? +s.textContent : 0; })]);""")
    want = {}
    for r in summary.results:
        row = want.setdefault(r.backend, [0] * 5)
        row[["pass", "pass (allowed deviation)", "fail", "error", "skip"].index(r.verdict)] += 1
    assert {b: c for b, c in cells} == want
    # the counted fan on Bresenham's edge walking: the verdict's worst pixel reads the same in the inspector
    data = json.loads((run_dir / "results.json").read_text())
    n, fan = next((i, r) for i, r in enumerate(data["results"])
                  if r["backend"] == "bresenham" and r["scene_id"] == "examples/watertight-fan")
    worst = fan["worst"]
    assert worst["category"] == "double hit"
    open_scene(browser, page, n)
    hover_pixel(browser, "actual", worst["x"], worst["y"], height=64)
    assert text(browser, "insp-xy") == f"x {worst['x']}, y {worst['y']}"
    assert text(browser, "insp-actual") == ", ".join(str(v) for v in worst["actual"])
    assert text(browser, "insp-expected") == ", ".join(str(v) for v in worst["expected"])
    assert text(browser, "insp-category") == "double hit"
    # the scene's JSON is written once per scene and linked from each of its results
    href = browser.find_element(By.CSS_SELECTOR, ".scene-json a").get_attribute("href")
    from urllib.parse import unquote, urlparse
    assert json.loads(Path(unquote(urlparse(href).path)).read_text())["id"] == "examples/watertight-fan"
