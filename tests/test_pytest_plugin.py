"""The pytest plugin end to end, in a separate pytest process: parametrization, verdicts as outcomes,
expectations as xfail, reports merged across xdist workers, JUnit XML."""

import json
import xml.etree.ElementTree as ET

import pytest

from glconform.run import suite_scenes

pytest_plugins = ["pytester"]

MODULE = '''
FAMILY = "examples"


def test_scene(glconform_case):
    glconform_case.check()
'''
EXAMPLES = {s.id for s in suite_scenes(["examples"])}
# Drawn by hand from the example scenes: Bresenham and edge walking get the filled triangle and the counted fan
# wrong (inclusive spans), the two lit scenes need lighting, which the classic backends lack; both lines pass with
# allowed deviations (Bresenham's extra endpoint is rule 2's one fragment).
BRESENHAM_FAILS = {"examples/unlit-triangle", "examples/watertight-fan"}
BRESENHAM_SKIPS = {"examples/lit-surface", "examples/spot-light"}


@pytest.fixture
def project(pytester):
    pytester.makepyfile(test_examples=MODULE)
    return pytester


# plugins the inner runs do not use, left out for their start-up time (hypothesis imports itself at the summary)
UNUSED_PLUGINS = ("-p", "no:cacheprovider", "-p", "no:hypothesispytest")


def _pytest(project, *args):
    """pytest in a separate process, in the project's directory."""
    return project.runpytest_subprocess(*UNUSED_PLUGINS, *args)


def _args(project, *extra):
    from glconform.run.golden import default_references_dir
    return ["--glconform-references", str(default_references_dir()), "--glconform-expectations",
            str(project.path / "exp"), *extra]


def test_outcomes_and_ids(project):
    result = _pytest(project, *_args(project, "--glconform-backend", "reference", "--glconform-backend", "bresenham",
                                     "-v"))
    n = len(EXAMPLES)
    result.assert_outcomes(passed=n + n - len(BRESENHAM_FAILS) - len(BRESENHAM_SKIPS),
                           failed=len(BRESENHAM_FAILS), skipped=len(BRESENHAM_SKIPS))
    out = result.stdout.str()
    assert "test_scene[reference:examples/line] PASSED" in out
    assert "test_scene[bresenham:examples/watertight-fan] FAILED" in out
    # the failure message names the categories and the worst pixel
    assert "double hit" in out and "worst (" in out


def test_expectations_turn_known_failures_into_xfail(project):
    (project.path / "exp").mkdir()
    (project.path / "exp" / "bresenham.txt").write_text(
        "examples/unlit-triangle  # inclusive spans\nexamples/watertight-fan  # double hits on shared edges\n"
        "examples/line  # stale pattern: the line passes\n")
    result = _pytest(project, *_args(project, "--glconform-backend", "bresenham", "-rx"))
    result.assert_outcomes(passed=len(EXAMPLES) - 4, xfailed=2, skipped=2)
    # the xfail reason: the expectations file's reason, then the verdict
    assert "test_scene[bresenham:examples/unlit-triangle] - known failure (inclusive spans): fail: " \
        in result.stdout.str()


def test_report_merged_across_xdist_workers_and_junit(project, tmp_path):
    report = tmp_path / "report"
    junit = tmp_path / "junit.xml"
    result = _pytest(project, *_args(project, "--glconform-backend", "reference", "--glconform-backend", "bresenham",
                                     "--glconform-report", str(report), "-n", "2", f"--junitxml={junit}"))
    result.assert_outcomes(passed=2 * len(EXAMPLES) - 4, failed=2, skipped=2)
    data = json.loads((report / "results.json").read_text())
    assert {(r["backend"], r["scene_id"]) for r in data["results"]} == \
        {(b, s) for b in ("reference", "bresenham") for s in EXAMPLES}
    assert {b["name"] for b in data["backends"]} == {"reference", "bresenham"}
    assert (report / "index.html").is_file()
    cases = ET.parse(junit).getroot().iter("testcase")
    names = {c.get("name") for c in cases}
    assert "test_scene[bresenham:examples/line]" in names and len(names) == 2 * len(EXAMPLES)


def test_tolerance_override_is_recorded(project, tmp_path):
    report = tmp_path / "r"
    result = _pytest(project, *_args(project, "--glconform-backend", "reference", "--glconform-shading-lsb", "7",
                                     "--glconform-report", str(report)))
    result.assert_outcomes(passed=len(EXAMPLES))
    data = json.loads((report / "results.json").read_text())
    assert {r["tolerance"]["shading_lsb"] for r in data["results"]} == {7}


def test_update_expectations_writes_the_failures(project):
    result = _pytest(project, *_args(project, "--glconform-backend", "bresenham", "--glconform-update-expectations"))
    result.assert_outcomes(passed=len(EXAMPLES) - 4, failed=2, skipped=2)
    lines = [ln.split()[0] for ln in (project.path / "exp" / "bresenham.txt").read_text().splitlines()
             if ln and not ln.startswith("#")]
    assert set(lines) == BRESENHAM_FAILS


def test_short_option_names_work_where_free(project):
    result = _pytest(project, "--references", str(_args(project)[1]), "--backend", "reference", "--family", "examples")
    result.assert_outcomes(passed=len(EXAMPLES))


def test_a_short_name_another_plugin_owns_is_left_to_it(project):
    # a conftest that registers --backend for itself: both load; --backend is its, --glconform-backend ours
    project.makeconftest("""
def pytest_addoption(parser):
    parser.addoption("--backend", default="theirs")


def pytest_report_header(config):
    return "their backend: " + config.getoption("--backend")
""")
    result = _pytest(project, *_args(project, "--glconform-backend", "reference", "--backend", "mine"))
    result.assert_outcomes(passed=len(EXAMPLES))
    assert "their backend: mine" in result.stdout.str()
    assert "--backend" in _pytest(project, "--help").stdout.str()


def test_a_family_that_matches_nothing_is_a_usage_error(project):
    result = _pytest(project, *_args(project, "--glconform-family", "quads"))
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert "glconform: unknown family 'quads'; allowed values:" in result.stderr.str()
    # updating goldens where there is no store is as wrong
    result = _pytest(project, "--glconform-update-references")
    assert result.ret == pytest.ExitCode.USAGE_ERROR and "no golden store" in result.stderr.str()


def test_without_a_golden_store_the_reference_renders_live(project):
    # no [tool.glconform] above pytester's directory and no --glconform-references: rendered live, same verdicts
    result = _pytest(project, "--glconform-backend", "reference", "--glconform-backend", "bresenham")
    n = len(EXAMPLES)
    result.assert_outcomes(passed=2 * n - len(BRESENHAM_FAILS) - len(BRESENHAM_SKIPS), failed=len(BRESENHAM_FAILS),
                           skipped=len(BRESENHAM_SKIPS))
