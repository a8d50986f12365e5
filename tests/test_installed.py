"""The installed package is the product: build the wheel, install it into a fresh virtual environment, and from an
empty directory (no checkout, no golden store: the reference renders live) check the C example and a Python backend
with `glconform run` and with pytest through the installed suite; the verdicts equal the checkout's (which compares
with its golden references), and shards of the installed run merge to the unsharded run.

The installed kernels are the checkout's, byte for byte: they are given the checkout's numba cache (compiled by
bootstrap.sh, `python -m glconform.compile`, from scratch), so the installed runs load them instead of compiling
the same code a second time (about 20 s of CPU). Without that cache they compile, as on a user's first run."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from glconform.cli import main

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = ROOT / "examples" / "minimal" / "minimal_backend.py"


def _run(argv, cwd: Path, **kw) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the installed wheel, not this tree
    return subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=120,
                          **kw)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A fresh venv holding the wheel built from this tree; the test environment's packages lend it the
    dependencies (offline, like --system-site-packages, also when the tests themselves run in a venv)."""
    work = tmp_path_factory.mktemp("installed")
    source = work / "source"
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name if source.exists() else (source.mkdir() or source / name))
    shutil.copytree(ROOT / "impl", source / "impl", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    wheel = _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                  work / "dist", source], work)
    assert wheel.returncode == 0, wheel.stderr
    venv = work / "venv"
    assert _run([sys.executable, "-m", "venv", "--without-pip", venv], work).returncode == 0
    python = venv / "bin" / "python"
    purelib = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], work).stdout.strip()
    lend = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    Path(purelib, "lent-dependencies.pth").write_text("\n".join(sorted(lend)) + "\n")  # appended after its own
    whl = next((work / "dist").glob("glconform-*.whl"))
    install = _run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", "--no-index",
                    whl], work)
    assert install.returncode == 0, install.stderr
    where = _run([python, "-c", "import glconform; print(glconform.__file__)"], work).stdout.strip()
    assert where.startswith(purelib), where  # the wheel's copy, not this tree's
    _lend_compiled_kernels(Path(purelib))
    return venv


def _lend_compiled_kernels(purelib: Path) -> None:
    """Copy the checkout's numba cache (index and compiled code, __pycache__/*.nbi and *.nbc) beside the installed
    copies of the same modules, and give those sources the checkout's modification times: numba keeps a cache while
    its source's (mtime, size) is the one it was compiled from, and pip writes the files anew."""
    source = ROOT / "impl"
    for index in source.glob("glconform/**/__pycache__/*.nbi"):
        module = index.parent.parent / (index.name.split(".")[0] + ".py")
        installed = purelib / module.relative_to(source)
        if not installed.is_file() or installed.read_bytes() != module.read_bytes():
            continue  # only the same code shares compiled code
        for cached in index.parent.glob(index.name[:-len(".nbi")] + ".*"):
            (installed.parent / "__pycache__").mkdir(exist_ok=True)
            shutil.copy2(cached, installed.parent / "__pycache__" / cached.name)
        stat = module.stat()
        os.utime(installed, ns=(stat.st_atime_ns, stat.st_mtime_ns))


@pytest.fixture(scope="module")
def softrast(tmp_path_factory) -> Path:
    if not (shutil.which("make") and (shutil.which("cc") or shutil.which("gcc"))):
        pytest.skip("make or cc missing; apt-get install gcc make")
    build = tmp_path_factory.mktemp("softrast")
    made = subprocess.run(["make", "-C", str(ROOT / "examples" / "c-rasterizer"), f"BUILD={build}"],
                          capture_output=True, text=True)
    assert made.returncode == 0, made.stderr
    return build / "softrast"


def _verdicts(run_dir: Path) -> dict[tuple[str, str], tuple[str, dict]]:
    data = json.loads((run_dir / "results.json").read_text())
    return {(r["backend"], r["scene_id"]): (r["verdict"], r["counts"]) for r in data["results"]}


def test_installed_package_checks_third_party_backends_like_the_checkout(installed, softrast, tmp_path, capsys):
    specs = [f"exec:{softrast}", f"{MINIMAL}:MinimalBackend"]
    args = ["run", "--family", "examples", "--jobs", "1"] + [a for s in specs for a in ("--backend", s)]
    # the checkout: this tree, its golden references ([tool.glconform] of its pyproject.toml)
    from glconform.run.paths import checkout_paths
    main(args + ["--run-id", "r", "--out", str(tmp_path / "repo"), "--references", str(checkout_paths().references),
                 "--expectations", str(tmp_path / "none")])
    capsys.readouterr()
    repo = _verdicts(tmp_path / "repo" / "r")
    # the installed package from an empty directory: no store, so the reference renders live
    empty = tmp_path / "empty"
    empty.mkdir()
    glconform = installed / "bin" / "glconform"
    run = _run([glconform] + args + ["--run-id", "r", "--out", "reports"], empty)
    assert run.returncode == 1, run.stderr  # new failures: the C example's double hits (no expectations here)
    assert "references: rendered live" in run.stdout
    assert f"not in {empty / 'glconform-expectations'}/" in run.stdout
    installed_verdicts = _verdicts(empty / "reports" / "r")
    assert installed_verdicts == repo
    assert {v for v, _ in repo.values()} >= {"pass", "fail", "skip"}  # a comparison that can tell them apart

    # shards of the installed run, merged, equal it
    for k in (1, 2):
        _run([glconform] + args + ["--run-id", f"s{k}", "--out", "reports", "--shard", f"{k}/2"], empty)
    merged = _run([glconform, "merge", "reports/merged", "reports/s1", "reports/s2"], empty)
    assert merged.returncode == 0, merged.stderr
    assert _verdicts(empty / "reports" / "merged") == installed_verdicts

    # pytest through the installed suite, in the same empty directory, with the prefixed options
    tests = _run([installed / "bin" / "python", "-m", "pytest", "-q", "-p", "no:cacheprovider", "--pyargs",
                  "glconform.conformance", "--glconform-family", "examples"]
                 + [a for s in specs for a in ("--glconform-backend", s)], empty)
    counts = {word: int(n) for n, word in re.findall(r"(\d+) (passed|failed|skipped)", tests.stdout)}
    want = {"passed": sum(v in ("pass", "pass (allowed deviation)") for v, _ in repo.values()),
            "failed": sum(v in ("fail", "error") for v, _ in repo.values()),
            # the three other families' modules have no case under --glconform-family examples: skipped by pytest
            "skipped": sum(v == "skip" for v, _ in repo.values()) + 3}
    assert counts == want, tests.stdout[-2000:]
