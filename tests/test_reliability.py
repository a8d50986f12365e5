"""Faults injected where they happen: a full or read-only file system (a small tmpfs), SIGINT and kill -9 of real
`glconform run` processes, an adapter writing without end, hostile ids and files, two pytest workers updating
goldens at once. Each checks a promise of the README's Reliability section."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from glconform.atomic import AtomicBatch, atomic_write_text
from glconform.cli import main
from glconform.imagefile import read_image, write_image
from glconform.run.golden import GoldenStore, golden_path
from glconform.run.ids import IdError, contained
from glconform.run.manifest import lock_manifest
from glconform.run.store import RESULTS_LOG, ResultLog, create_run_dir, new_run_id
from glconform.scene import SceneError, load_scene
from glconform.scene.model import MAX_VIEWPORT, Draw, Light, Material, Scene

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "impl") + os.pathsep + os.environ.get("PYTHONPATH", "")}
LINE = (Draw("lines", ((-0.5, -0.5), (0.5, 0.5))),)


def one_error_line(err: str) -> str:
    """The stderr of a failed command: exactly one `glconform: ...` line and no traceback."""
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("glconform: ")]
    assert len(lines) == 1, err
    return lines[0]


def _mount(path: Path, options: str) -> None:
    path.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or 'mount refused'}); needs root")


@pytest.fixture
def full_fs(tmp_path):
    """A 64 KiB file system, almost filled."""
    mnt = tmp_path / "small"
    _mount(mnt, "size=64k")
    try:
        (mnt / "filler").write_bytes(b"\0" * 56 * 1024)
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


@pytest.fixture
def read_only_fs(tmp_path):
    mnt = tmp_path / "ro"
    _mount(mnt, "ro,size=64k")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


# ------------------------------------------------------------------------------------------- 1. containment


@pytest.mark.parametrize("run_id", ["../../x", "/tmp/abs", "a/b", "..", ".hidden", ""])
def test_run_ids_that_leave_out_are_refused(tmp_path, capsys, run_id):
    out = tmp_path / "reports"
    assert main(["run", "--family", "examples", "--backend", "reference", "--out", str(out),
                 "--run-id", run_id]) == 2
    assert "run id" in one_error_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["reports"] or not out.exists()


@pytest.mark.parametrize("scene_id", ["/etc/passwd", "a/../../x", "a//b", "a\\b", "x/", "-x"])
def test_scene_ids_outside_the_pattern_are_refused_at_load_and_in_python(tmp_path, scene_id):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"id": scene_id, "width": 4, "height": 4,
                                "draws": [{"mode": "lines", "positions": [[0, 0], [1, 1]]}]}))
    with pytest.raises(SceneError, match=r"id: .* is not allowed; allowed: segments of letters"):
        load_scene(path)
    with pytest.raises(SceneError, match="id: "):
        Scene(id=scene_id, width=4, height=4, draws=LINE)


def test_golden_paths_stay_inside_the_references_even_through_a_link(tmp_path):
    root = tmp_path / "refs"
    (root / "8bit").mkdir(parents=True)
    assert golden_path(root, "lines/a", 8) == root / "8bit" / "lines" / "a.png"
    with pytest.raises(IdError):
        golden_path(root, "../../escape", 8)
    (tmp_path / "elsewhere").mkdir()
    (root / "8bit" / "lines").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(IdError, match="outside"):
        golden_path(root, "lines/a", 8)
    with pytest.raises(IdError):
        contained(root, "/abs/path")
    # a link as the last component, out and in; links inside the root that stay inside; a root that is a link
    (root / "4bit").mkdir()
    (root / "4bit" / "out.png").symlink_to(tmp_path / "elsewhere" / "x.png")
    with pytest.raises(IdError, match="outside"):
        golden_path(root, "out", 4)
    (root / "4bit" / "in").symlink_to(root / "8bit")
    assert golden_path(root, "in/lines", 4) == root / "4bit" / "in" / "lines.png"
    (tmp_path / "alias").symlink_to(root)
    assert golden_path(tmp_path / "alias", "a/b", 4) == tmp_path / "alias" / "4bit" / "a" / "b.png"
    with pytest.raises(IdError, match="outside"):
        golden_path(tmp_path / "alias", "lines/a", 8)


# -------------------------------------------------------------------------------------- 2. atomic writes


def test_a_full_disk_leaves_no_empty_or_partial_png(full_fs):
    rng = np.random.default_rng(1)
    noise = rng.integers(0, 255, (64, 64, 4), dtype=np.uint8)  # ~16 KiB of PNG: more than the space left
    with pytest.raises(OSError, match=r"a\.png: cannot write"):
        write_image(full_fs / "a.png", noise)
    assert sorted(p.name for p in full_fs.iterdir()) == ["filler"]  # no a.png, no temporary file
    small = np.zeros((4, 4, 4), np.uint8)
    write_image(full_fs / "b.png", small)  # what fits is written whole
    assert np.array_equal(read_image(full_fs / "b.png")[0], small)


def test_a_full_disk_keeps_the_previous_results_json(full_fs):
    target = full_fs / "results.json"
    atomic_write_text(target, '{"old": true}')
    with pytest.raises(OSError, match="No space left"):
        atomic_write_text(target, "x" * 100_000)
    assert target.read_text() == '{"old": true}'
    assert sorted(p.name for p in full_fs.iterdir()) == ["filler", "results.json"]


def test_a_failed_fsync_or_close_is_an_error_and_removes_the_temporary_file(tmp_path, monkeypatch):
    target = tmp_path / "manifest.json"
    target.write_text("old")

    def failing_fsync(fd):
        raise OSError(5, "Input/output error")
    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match=f"cannot write {target}: Input/output error"):
        atomic_write_text(target, "new")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["manifest.json"]


def test_a_batch_changes_nothing_before_it_commits_then_everything(tmp_path):
    old = tmp_path / "a" / "old.txt"
    old.parent.mkdir()
    old.write_text("old")
    batch = AtomicBatch()
    batch.write_text(old, "new")
    batch.write_bytes(tmp_path / "b" / "c.bin", b"\x00\x01")
    write_image(tmp_path / "b" / "d.png", np.full((3, 2, 4), 7, np.uint8), batch=batch)
    assert old.read_text() == "old" and not (tmp_path / "b" / "c.bin").exists()
    assert not (tmp_path / "b" / "d.png").exists()
    written = batch.commit()
    assert written == [old, tmp_path / "b" / "c.bin", tmp_path / "b" / "d.png"] and len(batch) == 0
    assert old.read_text() == "new" and (tmp_path / "b" / "c.bin").read_bytes() == b"\x00\x01"
    assert np.array_equal(read_image(tmp_path / "b" / "d.png")[0], np.full((3, 2, 4), 7, np.uint8))
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["c.bin", "d.png", "old.txt"]


def test_a_batch_fsyncs_each_file_and_each_directory_once(tmp_path, monkeypatch):
    """The batched flush is still every file's own fsync (before its rename), plus one per directory, not one per
    file; the real fsync runs, its calls are only recorded (by path, from /proc/self/fd)."""
    synced = []
    real = os.fsync

    def recording(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)
    monkeypatch.setattr(os, "fsync", recording)
    with AtomicBatch() as batch:
        for k in range(40):
            batch.write_text(tmp_path / f"d{k % 4}" / f"{k}.js", f"x{k}")
    files = [p for p in synced if p.endswith(".tmp")]
    dirs = [p for p in synced if not p.endswith(".tmp")]
    assert len(files) == len(set(files)) == 40  # the temporary names: each fsync'd before it was renamed
    assert sorted(dirs) == sorted(str(tmp_path / f"d{k}") for k in range(4))


def test_an_interrupted_batch_leaves_no_file_and_no_temporary_file(tmp_path):
    keep = tmp_path / "keep.txt"
    keep.write_text("before")
    with pytest.raises(KeyboardInterrupt):
        with AtomicBatch() as batch:
            batch.write_text(keep, "after")
            batch.write_text(tmp_path / "sub" / "new.txt", "new")
            raise KeyboardInterrupt
    assert keep.read_text() == "before"
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["keep.txt"]


def test_a_batch_on_a_full_disk_names_the_file_and_leaves_nothing(full_fs):
    rng = np.random.default_rng(2)
    with pytest.raises(OSError, match=r"big\.png: cannot write"):
        with AtomicBatch() as batch:
            batch.write_text(full_fs / "small.txt", "fits")
            write_image(full_fs / "big.png", rng.integers(0, 255, (64, 64, 4), dtype=np.uint8), batch=batch)
    assert sorted(p.name for p in full_fs.iterdir()) == ["filler"]  # not even the file that fitted


def test_a_failed_fsync_in_a_batch_changes_no_destination(tmp_path, monkeypatch):
    (tmp_path / "a.txt").write_text("old")

    def failing_fsync(fd):
        raise OSError(5, "Input/output error")
    batch = AtomicBatch()
    batch.write_text(tmp_path / "a.txt", "new")
    batch.write_text(tmp_path / "b.txt", "new")
    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match=r"cannot write .*[ab]\.txt: Input/output error"):
        batch.commit()
    assert (tmp_path / "a.txt").read_text() == "old" and not (tmp_path / "b.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_a_run_on_a_full_disk_is_one_line(full_fs, capsys):
    rc = main(["run", "--family", "examples", "--backend", "reference", "--out", str(full_fs / "reports"),
               "--jobs", "1"])
    assert rc == 2
    line = one_error_line(capsys.readouterr().err)
    assert "No space left" in line or "truncated (disk full?)" in line
    empty = [p for p in full_fs.rglob("*") if p.is_file() and p.stat().st_size == 0]
    assert empty == []  # no 0-byte PNG or results.json renamed into place


# -------------------------------------------------------------------------------------- 3. exclusive runs


def test_run_directories_are_exclusive_unless_forced(tmp_path, capsys):
    args = ["run", "--family", "examples", "--backend", "reference", "--out", str(tmp_path), "--run-id", "r"]
    assert main(args) == 0
    capsys.readouterr()
    assert main(args) == 2
    assert "run directory exists" in one_error_line(capsys.readouterr().err)
    assert main(args + ["--force"]) == 0


def test_default_run_ids_are_unique_within_one_second(tmp_path):
    ids = {new_run_id() for _ in range(50)}
    assert len(ids) == 50
    dirs = {create_run_dir(tmp_path) for _ in range(20)}
    assert len(dirs) == 20 and all(d.is_dir() for d in dirs)


# ----------------------------------------------------------------------------------- 4. interrupted runs


def _start_run(tmp_path, *extra) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "glconform.cli", "run", "--family", "lines", "--out", str(tmp_path),
           "--run-id", "r", "--expectations", str(tmp_path / "exp"), *extra]
    # Ctrl-C's default action in the run even where these tests were started with SIGINT ignored (a background job
    # of a shell without job control), which the run would inherit and never see the Ctrl-C
    return subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_results(log: Path, count: int, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if log.is_file() and log.read_bytes().count(b'"result"') >= count:
            return
        time.sleep(0.05)
    raise AssertionError("the run did not get going")


def _pool_workers(proc: subprocess.Popen) -> list[int]:
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    return [int(c) for c in children if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]


def test_kill_9_of_a_worker_then_sigint_then_resume(tmp_path):
    """One real run, two faults: kill -9 of one backend's worker costs that backend's scene in flight only; Ctrl-C
    keeps every result so far, writes the report, says so on one line and exits 130; --resume finishes the run.
    A third of the lines (one shard) leaves 5x the results the faults need still to come, and the resume must keep
    the shard."""
    from glconform.run import suite_scenes
    from glconform.run.shard import Shard
    n_lines = len(Shard.parse("1/3").select(suite_scenes(["lines"])))
    assert n_lines >= 150
    # paced backends (the reference, 40 ms a scene) so that the faults land while the run still has seconds to
    # go however fast the machine or however loaded by other tests: the unpaced run ends within 2 s of the kill;
    # the resume, with no fault to land, goes unpaced (PACE_S=0)
    plugin = tmp_path / "paced.py"
    plugin.write_text("import os, time\nfrom glconform.backends.reference_backend import ReferenceBackend\n"
                      "class Paced(ReferenceBackend):\n    def render(self, scene):\n"
                      "        time.sleep(float(os.environ.get('PACE_S', '0.04')))\n"
                      "        return super().render(scene)\n"
                      "def PacedA():\n    backend = Paced()\n    backend.name = 'paced-a'\n    return backend\n"
                      "def PacedB():\n    backend = Paced()\n    backend.name = 'paced-b'\n    return backend\n")
    proc = _start_run(tmp_path, "--backend", f"{plugin}:PacedA", "--backend", f"{plugin}:PacedB", "--jobs", "2",
                      "--shard", "1/3")
    run_dir = tmp_path / "r"
    _wait_for_results(run_dir / RESULTS_LOG, 20, proc)
    workers = _pool_workers(proc)
    assert len(workers) == 2
    os.kill(workers[0], signal.SIGKILL)
    _wait_for_results(run_dir / RESULTS_LOG, 60, proc)
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole process group
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    line = one_error_line(err)
    assert line.startswith("glconform: interrupted: ") and f"--resume {run_dir}" in line
    kept = json.loads((run_dir / "results.json").read_text())["results"]
    assert 60 <= len(kept) < 2 * n_lines
    assert (run_dir / "index.html").is_file()
    assert json.loads((run_dir / "run.json").read_text())["state"] == "interrupted"
    died = [r for r in kept if r["verdict"] == "error"]
    assert len(died) == 1 and "died on this scene (killed by signal SIGKILL)" in died[0]["message"]
    # resume: only what is missing is run, and the run ends complete with every pair once
    done = subprocess.run([sys.executable, "-m", "glconform.cli", "run", "--resume", str(run_dir), "--jobs", "2"],
                          cwd=ROOT, env={**ENV, "PACE_S": "0"}, capture_output=True, text=True, timeout=180)
    assert done.returncode in (0, 1) and "Traceback" not in done.stderr, done.stderr
    results = json.loads((run_dir / "results.json").read_text())["results"]
    pairs = [(r["scene_id"], r["backend"]) for r in results]
    assert len(pairs) == len(set(pairs)) == 2 * n_lines
    assert {(r["scene_id"], r["backend"]) for r in kept} <= set(pairs)
    assert [r["scene_id"] for r in results if r["verdict"] == "error"] == [died[0]["scene_id"]]
    assert json.loads((run_dir / "run.json").read_text())["state"] == "complete"


def test_a_worker_dying_costs_the_scene_it_was_on_not_the_ones_it_had_not_logged(tmp_path):
    """Results are logged a few at a time; a worker that dies (here: the backend exits the process on its fifth
    scene) is known by the log's "started" record to have died on that scene: it alone is an error, and the
    scenes it had finished but not logged run again in a fresh worker."""
    from glconform.run import run_suite, suite_scenes
    scenes = suite_scenes(["lines"])[:12]
    crash = scenes[4].id
    plugin = tmp_path / "crasher.py"
    plugin.write_text("import os\nfrom glconform.backends.reference_backend import ReferenceBackend\n"
                      "class Crasher(ReferenceBackend):\n    def render(self, scene):\n"
                      f"        if scene.id == {crash!r}:\n            os._exit(9)\n"
                      "        return super().render(scene)\n")
    spec = f"{plugin}:Crasher"
    summary = run_suite(scenes, [spec, "dda"], tmp_path / "run", jobs=2)
    mine = [r for r in summary.results if r.backend in ("reference", spec)]
    assert sorted(r.scene_id for r in mine) == sorted(s.id for s in scenes)  # each once
    errors = [r for r in mine if r.verdict == "error"]
    assert [r.scene_id for r in errors] == [crash] and "died on this scene" in errors[0].message
    assert all(r.verdict == "pass" for r in mine if r.scene_id != crash)


def test_a_line_cut_short_by_a_kill_is_skipped_on_reading(tmp_path):
    log = ResultLog(tmp_path)
    log.opened("reference", "reference", None, "", "top-left")
    with open(tmp_path / RESULTS_LOG, "a") as f:
        f.write('{"spec": "reference", "result": {"scene_id": "lines/a", "sce')
    assert ResultLog(tmp_path).read().results == {}


def test_a_log_read_again_parses_only_what_was_appended_and_equals_one_whole_read(tmp_path):
    """A run reads its log while its last worker is busy, then the rest; a line being written at the first read
    (no newline yet) is read whole the second time."""
    from glconform.run.result import SceneResult
    log = ResultLog(tmp_path)
    log.opened("dda", "dda", None, "", "top-left")
    log.started("dda", "lines/a")
    log.result("dda", SceneResult(scene_id="lines/a", scene_hash="h", family="lines", backend="dda", verdict="pass",
                                  message="pass: identical"))
    text = '{"spec":"dda","result":{"scene_id":"lines/b","scene_hash":"h","family":"lines","backend":"dda",' \
           '"verdict":"fail","message":"fail: x"}}\n'
    with open(tmp_path / RESULTS_LOG, "a") as f:
        f.write(text[:40])  # half written
    early = log.read()
    assert [r.scene_id for r in early.results["dda"]] == ["lines/a"] and early.started == {"dda": "lines/a"}
    with open(tmp_path / RESULTS_LOG, "a") as f:
        f.write(text[40:])
    log.started("dda", "lines/c")
    later = log.read(early)
    whole = log.read()
    assert [r.scene_id for r in later.results["dda"]] == [r.scene_id for r in whole.results["dda"]] == \
        ["lines/a", "lines/b"]
    assert later.started == whole.started == {"dda": "lines/c"} and later.backends == whole.backends
    assert later.read_to == whole.read_to == (tmp_path / RESULTS_LOG).stat().st_size


# -------------------------------------------------------------------------------------- 5. bounded memory


def test_an_endless_exec_writer_is_stopped_at_the_image_size(tmp_path):
    from glconform.backends.base import BackendError, BackendUnavailable
    from glconform.backends.external import DESCRIBE_LIMIT, ExecBackend, max_reply_bytes
    endless = "b = b'x' * 65536\nwhile True:\n    sys.stdout.buffer.write(b)\n"
    program = tmp_path / "endless.py"
    program.write_text("#!/usr/bin/env python3\nimport sys\nif '--describe' in sys.argv:\n"
                       "    print('{\"protocol\": 1, \"name\": \"endless\"}')\n    sys.exit()\n"
                       "sys.stdin.read()\n" + endless)
    program.chmod(0o755)
    scene = Scene(id="big/one", width=16, height=16, draws=LINE)
    backend = ExecBackend([str(program)], timeout=20)
    start = time.monotonic()
    with pytest.raises(BackendError, match=f"wrote more than {max_reply_bytes(scene)} bytes on stdout"):
        backend.render(scene)
    assert time.monotonic() - start < 10  # stopped at the cap, not at the timeout
    backend.close()
    chatty = tmp_path / "chatty.py"
    chatty.write_text("#!/usr/bin/env python3\nimport sys\n" + endless)
    chatty.chmod(0o755)
    with pytest.raises(BackendUnavailable, match=f"--describe printed more than {DESCRIBE_LIMIT} bytes"):
        ExecBackend([str(chatty)])


def test_viewports_past_the_memory_budget_are_refused_before_rendering():
    with pytest.raises(SceneError, match=f"width: {MAX_VIEWPORT + 1} is out of range; allowed: 1 to {MAX_VIEWPORT}"):
        Scene(id="big/w", width=MAX_VIEWPORT + 1, height=4, draws=LINE)


# ---------------------------------------------------------------------------------- 6. one line, never a traceback


def test_out_naming_a_file_and_a_read_only_out_are_one_line(tmp_path, read_only_fs, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    assert main(["run", "--family", "examples", "--backend", "reference", "--out", str(afile)]) == 2
    assert "--out names a file" in one_error_line(capsys.readouterr().err)
    assert main(["run", "--family", "examples", "--backend", "reference", "--out", str(read_only_fs / "r")]) == 2
    assert "Read-only file system" in one_error_line(capsys.readouterr().err)


def test_deeply_nested_json_is_one_line(tmp_path, capsys):
    path = tmp_path / "deep.json"
    path.write_text('{"id": "a", "width": 4, "height": 4, "draws": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert main(["render", str(path), "--out", str(tmp_path / "x.png")]) == 2
    assert "nested too deeply" in one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("error, code, words", [(MemoryError(), 3, "out of memory"),
                                                (KeyboardInterrupt(), 130, "interrupted"),
                                                (RecursionError(), 2, "nested too deeply"),
                                                (PermissionError(13, "Permission denied"), 2, "Permission denied")])
def test_errors_from_anywhere_are_one_line(monkeypatch, capsys, error, code, words):
    import glconform.run as run

    def fail(*args, **kwargs):
        raise error
    monkeypatch.setattr(run, "suite_scenes", fail)
    assert main(["references", "update", "--family", "examples"]) == code
    assert words in one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("manifest, words", [
    ('[1, 2]', 'expected an object with "references"'),
    ('{"references": {"8bit": []}}', "references.8bit: expected an object"),
    ('{"references": {"8bit": {"examples/line": {"file": 3, "scene_hash": "x"}}}}', "examples/line.file"),
    ('{"references": {"8bit": {"a": {"file": "x"}}}}', "expected an object with keys file, scene_hash"),
    ('{"references": {}, "references": {}}', "given twice"),
    ('{"refer', "not valid JSON")])
def test_a_bad_manifest_is_one_line_and_its_suggested_fix_works(tmp_path, capsys, manifest, words):
    refs = tmp_path / "refs"
    refs.mkdir()
    (refs / "manifest.json").write_text(manifest)
    base = ["references", "update", "--family", "examples", "--references", str(refs)]
    assert main(base) == 2
    line = one_error_line(capsys.readouterr().err)
    assert words in line and line.endswith("rebuild it with: glconform references update --all")
    assert main(base + ["--all"]) == 0
    entries = GoldenStore(refs).read_manifest()
    assert len(entries) == 4 and all(len(e) == 6 for e in entries.values())


@pytest.mark.parametrize("text, words", [("lines/*  #\n", "'#' with no reason"),
                                         ("lines/a b  # two\n", "a pattern has no spaces"),
                                         ("lines\\x  # r\n", "not a scene-id pattern"),
                                         ("# ok\nlines/\xff  # r\n".encode("latin-1"), "2: not UTF-8")])
def test_bad_expectations_files_name_the_file_and_line(tmp_path, capsys, text, words):
    exp = tmp_path / "exp"
    exp.mkdir()
    path = exp / "reference.txt"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    assert main(["run", "--family", "examples", "--backend", "reference", "--out", str(tmp_path / "o"),
                 "--expectations", str(exp)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert f"{path}:" in line and words in line


def test_an_error_in_a_worker_process_is_one_line(tmp_path, capsys):
    exp = tmp_path / "exp"
    exp.mkdir()
    (exp / "dda.txt").write_text("lines/*  #\n")
    assert main(["run", "--family", "examples", "--backend", "reference", "--backend", "dda", "--jobs", "2",
                 "--out", str(tmp_path / "o"), "--expectations", str(exp)]) == 2
    assert f"{exp / 'dda.txt'}:1:" in one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_a_timeout_must_be_positive_seconds(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as stop:
        main(["run", "--family", "examples", "--out", str(tmp_path), "--timeout", value])
    assert stop.value.code == 2
    assert "argument --timeout" in capsys.readouterr().err


def test_an_unknown_backend_is_one_usage_error(tmp_path, capsys):
    assert main(["run", "--family", "examples", "--backend", "reference", "--backend", "nosuch",
                 "--out", str(tmp_path)]) == 2
    assert "unknown backend 'nosuch'" in one_error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []  # refused before a run directory was made


@pytest.mark.parametrize("option", [["--family", "quads"], ["--backend", "nosuch"]])
def test_pytest_unknown_family_or_backend_is_a_usage_error(option):
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "conformance/test_examples.py", *option], cwd=ROOT, env=ENV, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 4, done.stdout + done.stderr  # pytest's usage-error status, not an all-skipped 0
    assert f"glconform: unknown {option[0][2:]} '{option[1]}'" in done.stderr


# ---------------------------------------------------------------------------------- 7. every way into a Scene


@pytest.mark.parametrize("build, words", [
    (lambda: Scene(id="a", width=-5, height=4, draws=LINE), "width: -5 is out of range"),
    (lambda: Material(shininess=500), "shininess: 500 is out of range; allowed: [0, 128]"),
    (lambda: Light(index=0, spot_cutoff=120), "spot_cutoff: 120 is out of range; allowed: [0, 90] or exactly 180"),
    (lambda: Scene(id="a", width=4, height=4, draws=LINE, clear_color=(1, 0, float("nan"))), "not finite"),
    (lambda: Scene(id="a", width=4, height=4, draws=LINE, shade_model="phong"), "'phong' is not allowed"),
    (lambda: Draw("lines", ((0, 0), (1, "x"))), "positions[1][1]: expected a number")])
def test_scenes_built_in_python_are_validated_like_json(build, words):
    with pytest.raises(SceneError) as caught:
        build()
    assert words in str(caught.value)


def test_python_scenes_are_normalized_like_json():
    scene = Scene(id="a", width=4, height=4, draws=(Draw("lines", ((0, 0), (1, 1)), colors=((1, 0, 0),) * 2),))
    assert scene.draws[0].positions[0] == (0.0, 0.0, 0.0, 1.0) and scene.draws[0].colors[0] == (1.0, 0.0, 0.0, 1.0)


def test_duplicate_json_keys_and_scene_ids_are_refused(tmp_path):
    from glconform.run import run_suite
    path = tmp_path / "dup.json"
    path.write_text('{"id": "a", "width": 4, "width": 8, "height": 4, '
                    '"draws": [{"mode": "lines", "positions": [[0, 0], [1, 1]]}]}')
    with pytest.raises(SceneError, match="key 'width' is given twice"):
        load_scene(path)
    twice = [Scene(id="a/b", width=4, height=4, draws=LINE)] * 2
    with pytest.raises(IdError, match="'a/b' is used by two scenes"):
        run_suite(twice, ["reference"], tmp_path / "run")


def test_error_messages_quote_at_most_about_80_characters(tmp_path):
    path = tmp_path / "huge.json"
    path.write_text(json.dumps({"id": "a", "width": 4, "height": 4, "clear_color": [0.5] * 200_000,
                                "draws": [{"mode": "lines", "positions": [[0, 0], [1, 1]]}]}))
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    assert len(caught.value.message) < 160 and "clear_color" in str(caught.value)


# -------------------------------------------------------------------------------------------- 8. pytest-xdist


def test_manifest_updates_wait_for_the_lock(tmp_path):
    """The manifest's read-change-write happens under the lock: an update started while another holds it waits,
    then adds its entries to what the other wrote."""
    refs = tmp_path / "refs"
    store = GoldenStore(refs)
    scene = Scene(id="locked/a", width=4, height=4, draws=LINE)
    with lock_manifest(refs):
        worker = threading.Thread(target=store.update, args=([scene], "all", (8,), ("top-left",)))
        worker.start()
        time.sleep(0.5)
        assert worker.is_alive() and not (refs / "manifest.json").exists()
        store.write_manifest({"4bit": {"other/b": {"file": "4bit/other/b.png", "scene_hash": "h"}}})
    worker.join(10)
    assert set(store.read_manifest()) == {"4bit", "8bit"}


def test_update_references_under_xdist_lists_every_scene(tmp_path):
    pytest.importorskip("xdist")
    refs = tmp_path / "refs"
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "2",
                           "--pyargs", "glconform.conformance.test_examples", "--glconform-backend", "reference",
                           "--glconform-backend", "dda", "--glconform-references", str(refs),
                           "--glconform-update-references"],
                          cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=180)
    assert "Traceback" not in done.stdout + done.stderr
    manifest = GoldenStore(refs).read_manifest()
    assert len(manifest) == 4 and all(len(entries) == 6 for entries in manifest.values()), manifest
    assert not [p for p in refs.rglob("*.tmp")]


def test_banded_rendering_equals_the_whole_image(monkeypatch):
    """The reference's bands (bounded memory for large viewports) change no pixel: depth test and blending are per
    pixel. Forced to a few rows per band, a sample of every family renders exactly as in one piece."""
    import glconform.reference.renderer as renderer
    from glconform.run import suite_scenes
    scenes = [s for s in suite_scenes() if s.depth_test or s.blend != "none"][:6] + suite_scenes()[::40]
    whole = [renderer.render(s, 8) for s in scenes]
    monkeypatch.setattr(renderer, "BAND_PIXELS", 700)
    assert all(np.array_equal(renderer.render(s, 8), w) for s, w in zip(scenes, whole))
