"""glconform benchmarks: one command, one table per section, ratios measured side by side in the same run.

    python bench/bench.py                          # every section (many minutes on 2 cores)
    python bench/bench.py --quick                  # smaller sweeps
    python bench/bench.py --section targets        # only the performance targets' reference figures

Sections: examples (one scene at a time), suite (reference vs llvmpipe on the default suite), targets (the
reference against llvmpipe called in-process at 1024^2 x 10k and 2048^2 x 100k, target <= 3x), scaling (time per
primitive and per pixel), transport (every GL backend in-process vs through its worker, and the exec backend:
bench_transport.py, target <= 10 %), compare (the comparator's pixel rate), run (the whole default `glconform run`,
target < 30 s), tests (the README's test command, target < 2 min). Every section prints the load average when it
starts: the machine may be shared. Nothing here is asserted anywhere.
"""

from __future__ import annotations

import argparse
import copy
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import bench_transport  # noqa: E402
from bench_scenes import random_scene, row, timed  # noqa: E402

from glconform.compare import compare, default_tolerance  # noqa: E402
from glconform.reference import render  # noqa: E402
from glconform.run import example_scenes, suite_scenes  # noqa: E402

SECTIONS = ("examples", "suite", "targets", "scaling", "transport", "compare", "run", "tests")
REFERENCE_TARGET = 3.0  # reference time / in-process llvmpipe time
TARGET_CASES = (("triangles", 1024, 10000), ("lines", 1024, 10000), ("triangles", 2048, 100000),
                ("lines", 2048, 100000))
RUN_TARGET_S = 30.0
TESTS_TARGET_S = 120.0
ROOT = Path(__file__).resolve().parent.parent
GL_ENV = ("PYOPENGL_PLATFORM", "GALLIUM_DRIVER")  # set in this process for in-process llvmpipe only


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def section(title: str) -> None:
    print(f"\n== {title} ({load()}) ==", flush=True)


def open_llvmpipe():
    from glconform.backends.registry import open_backend
    try:
        return open_backend("osmesa-llvmpipe")
    except Exception as e:
        print(f"osmesa-llvmpipe unavailable: {e}", file=sys.stderr)
        return None


def in_process_llvmpipe():
    """Mesa llvmpipe through OSMesa called in this process (no worker): the issue's yardstick for the reference.
    Sets PYOPENGL_PLATFORM for this process; subprocesses started here get an environment without it."""
    from glconform.backends.osmesa import osmesa_library
    if osmesa_library() is None:
        return None
    os.environ.update(PYOPENGL_PLATFORM="osmesa", GALLIUM_DRIVER="llvmpipe")
    from glconform.backends.osmesa import OSMesaRenderer
    return OSMesaRenderer("llvmpipe")


def clean_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in GL_ENV}


def targets(gl, bits: int, repeat: int) -> None:
    section(f"reference vs in-process llvmpipe, best of {repeat} (target reference <= {REFERENCE_TARGET:g}x)")
    row("scene", "reference s", "llvmpipe s", "ratio", "target")
    for kind, size, count in TARGET_CASES:
        scene = random_scene(kind, size, count)
        # a new Scene object each time: the vertex pipeline is timed, not window_primitives' memo (per object)
        fresh = iter([copy.copy(scene) for _ in range(repeat)])
        t_ref, _ = timed(lambda: render(next(fresh), bits), repeat)
        t_gl = timed(lambda: gl.render(scene), repeat)[0] if gl else float("nan")
        row(f"{kind} {size}^2 x{count}", f"{t_ref:.3f}", f"{t_gl:.3f}", f"{t_ref / t_gl:.1f}x",
            f"<= {REFERENCE_TARGET:g}x")
    jit_cache_times()


# A new process renders one small scene of each kind: the first render compiles the reference's kernels (numba) or
# loads them from numba's cache
JIT_PROBE = """
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {bench!r})
from bench_scenes import random_scene
from glconform.reference import render
times = [time.perf_counter() - t0]
for kind in ("triangles", "lines"):
    scene = random_scene(kind, 64, 10)
    t = time.perf_counter()
    render(scene)
    times.append(time.perf_counter() - t)
print(*times)
"""


def jit_cache_times() -> None:
    """The reference's compile cost: a new process with an empty numba cache (cold), then another one with the
    cache the first wrote (warm). NUMBA_CACHE_DIR keeps the checkout's own cache (reference/__pycache__) out."""
    print("  compiled kernels, one new process each (numba cache in a fresh NUMBA_CACHE_DIR):")
    row("  cache", "import s", "1st triangles s", "1st lines s", "process s", "process cpu s")
    with tempfile.TemporaryDirectory() as cache:
        for label in ("cold (empty)", "warm (filled)"):
            t, cpu = time.perf_counter(), _children_cpu()
            proc = subprocess.run([sys.executable, "-c", JIT_PROBE.format(bench=str(ROOT / "bench"))],
                                  capture_output=True, text=True, env={**clean_env(), "NUMBA_CACHE_DIR": cache})
            wall, cpu = time.perf_counter() - t, _children_cpu() - cpu
            if proc.returncode:
                row(f"  {label}", f"failed: {proc.stderr.strip().splitlines()[-1:]}")
                continue
            row(f"  {label}", *(f"{float(x):.2f}" for x in proc.stdout.split()), f"{wall:.2f}", f"{cpu:.2f}")


def _children_cpu() -> float:
    """User + system CPU seconds of the finished child processes (less noisy than wall time on a shared machine)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def whole_run(repeat: int) -> None:
    section(f"whole default run (glconform run), best of {repeat}")
    row("command", "wall s", "start s", "scenes s", "report s", "target", "exit")
    runs = [_timed_run() for _ in range(repeat)]
    best = min(runs)
    row("glconform run", *(f"{t:.1f}" for t in best[:4]), f"< {RUN_TARGET_S:g}", f"exit {best[4]}")
    print("  start: imports and scene generation; scenes: every scene on every backend (the run's progress "
          "clock); report: results.json and the HTML report")


def _timed_run() -> tuple[float, float, float, float, int]:
    """One `glconform run` in a fresh directory: (total, start, scenes, report, exit code), split where its
    progress lines (stderr, one per 10 %) say the scene phase ended and how long it took."""
    import re
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "glconform", "run", "--out", out, "--run-id", "bench"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=clean_env())
        scenes_end, scenes = t0, 0.0
        for line in proc.stderr:
            m = re.fullmatch(r"(\d+)/(\d+) \(([\d.]+) s\)\n?", line)
            if m and m.group(1) == m.group(2):
                scenes_end, scenes = time.perf_counter(), float(m.group(3))
        code = proc.wait()
        total = time.perf_counter() - t0
    return total, scenes_end - t0 - scenes, scenes, total - (scenes_end - t0), code


README_TESTS = ("-m", "pytest", "-n", "2", "tests", "--pyargs", "glconform.conformance")  # the README's command


def readme_tests() -> None:
    """The README's test command exactly (after ./bootstrap.sh, which is not timed), with GLCONFORM_REQUIRE_GL=1 as
    .ci/run sets it, so a missing GL library fails instead of skipping and shortening the run."""
    command = "python " + " ".join(README_TESTS)
    section(f"the README's test command, once ({command})")
    row("command", "wall s", "target", "exit")
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, *README_TESTS], cwd=ROOT, capture_output=True, text=True,
                          env={**clean_env(), "GLCONFORM_REQUIRE_GL": "1"})
    wall = time.perf_counter() - t
    tail = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    row(command, f"{wall:.1f}", f"< {TESTS_TARGET_S:g}", f"exit {proc.returncode}")
    print(f"  {tail}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=3, help="best of N for every timing (default 3)")
    parser.add_argument("--section", action="append", choices=SECTIONS, help="run only these (repeatable)")
    args = parser.parse_args()
    wanted = set(args.section or SECTIONS)
    # the allocator of the processes the product renders and compares in (a run's workers, the GL workers): every
    # in-process figure here is the renderer's own speed, not the page faults of fresh mappings
    from glconform.backends.worker import keep_heap_memory
    keep_heap_memory()
    print(f"bench: {load()}, {os.cpu_count()} CPUs; allocator as in glconform's workers "
          "(backends.worker.keep_heap_memory)", flush=True)
    llvm = open_llvmpipe() if wanted & {"examples", "suite", "scaling", "compare"} else None
    bits = llvm.describe().subpixel_bits if llvm else 8
    fixed = []
    if wanted & {"suite", "compare"}:
        scenes = suite_scenes()[::4] if args.quick else suite_scenes()
        fixed = [s for s in scenes if llvm is None or not (
            {"fragment_lighting", "phong_specular"} & set(_features(s)))]
    if "examples" in wanted:
        examples(llvm, bits, args.repeat)
    if "suite" in wanted:
        suite(llvm, bits, fixed)
    if wanted & {"targets", "scaling"}:
        gl = in_process_llvmpipe()
        if "targets" in wanted:
            targets(gl, bits, args.repeat)
        if "scaling" in wanted:
            scaling(gl, bits, args.quick)
        if gl:
            gl.close()
    if "transport" in wanted:
        bench_transport.report(args.quick, args.repeat, env=clean_env())
        bench_transport.report_exec(args.repeat, args.quick)
    if "compare" in wanted:
        comparator(llvm, bits, fixed, args.repeat)
    if llvm:
        llvm.close()
    if "run" in wanted:
        whole_run(args.repeat)
    if "tests" in wanted:
        readme_tests()
    return 0


def examples(llvm, bits: int, repeat: int) -> None:
    section(f"examples: one scene at a time (best of {repeat}; llvmpipe through its worker)")
    row("scene", "reference ms", "llvmpipe ms")
    for scene in example_scenes():
        # a new Scene object each time: the vertex pipeline is timed, not window_primitives' memo (per object)
        fresh = iter([copy.copy(scene) for _ in range(repeat)])
        t_ref, _ = timed(lambda: render(next(fresh), bits), repeat)
        t_gl = timed(lambda: llvm.render(scene), repeat)[0] if llvm else float("nan")
        row(scene.id, f"{t_ref * 1e3:.2f}", f"{t_gl * 1e3:.2f}")


def suite(llvm, bits: int, fixed: list) -> None:
    section("default suite (llvmpipe through its worker)")
    t_ref, _ = timed(lambda: [render(s, bits) for s in fixed])
    t_gl = timed(lambda: [llvm.render(s) for s in fixed])[0] if llvm else float("nan")
    row("scenes", "reference /s", "llvmpipe /s", "ratio ref/gl")
    row(str(len(fixed)), f"{len(fixed) / t_ref:.1f}", f"{len(fixed) / t_gl:.1f}", f"{t_ref / t_gl:.2f}")


def scaling(gl, bits: int, quick: bool) -> None:
    section("scaling, one run each (time per primitive / per pixel; llvmpipe in-process)")
    row("scene", "reference s", "llvmpipe s", "ratio", "ref us/prim", "ref ns/pixel")
    sizes = (256, 1024) if quick else (256, 512, 1024, 2048)
    counts = (10, 1000, 10000) if quick else (10, 1000, 10000, 100000)
    for kind in ("triangles", "lines"):
        for size in sizes:
            for count in counts:
                if (size, count) not in {(sizes[0], c) for c in counts} | {(s, counts[-1]) for s in sizes}:
                    continue
                scene = random_scene(kind, size, count)
                t_ref, _ = timed(lambda: render(scene, bits))
                t_gl = timed(lambda: gl.render(scene))[0] if gl else float("nan")
                row(f"{kind} {size}^2 x{count}", f"{t_ref:.3f}", f"{t_gl:.3f}", f"{t_ref / t_gl:.2f}",
                    f"{t_ref / count * 1e6:.1f}", f"{t_ref / size ** 2 * 1e9:.1f}")


def comparator(llvm, bits: int, fixed: list, repeat: int) -> None:
    section(f"comparator (1024^2 x 2000 primitives, best of {repeat}; target >= 50 Mpixel/s at 3% differing, "
            ">= 500 identical; the classifiers' cost follows the differing pixels and the primitives near them)")
    row("case", "Mpixel/s", "target", "ms")
    for kind in ("triangles", "lines"):
        scene = random_scene(kind, 1024, 2000)
        expected = render(scene, bits)
        tol = default_tolerance(scene)
        same = expected.copy()  # made before the clock starts: copying 4 MB is not the comparator's time
        t, _ = timed(lambda: compare(scene, expected, same, tol, bits), max(repeat, 5))  # the first calls fault pages in
        row(f"{kind}, identical", f"{1024 * 1024 / t / 1e6:.1f}", ">= 500", f"{t * 1e3:.1f}")
        # scattered small differences (every pixel path of the comparator runs), fewer, and one local defect
        for label, where in (("3%", np.s_[::7, ::5, 0]), ("0.3%", np.s_[::70, ::5, 0]),
                             ("32^2 px", np.s_[500:532, 500:532, 0])):
            actual = expected.copy()
            actual[where] ^= 3
            # as runs compare (causes; FLIP, OpenImageIO over the differing pixels' box, for failing verdicts: all
            # three here fail), then without FLIP, then the classifiers alone (causes re-render the reference under
            # each plausible GL mistake)
            for what, kwargs in (("as runs", {}), ("no FLIP", {"flip": "never"}),
                                 ("classifiers", {"flip": "never", "causes": False})):
                fresh = iter([copy.copy(scene) for _ in range(repeat)])  # not window_primitives' memo
                t, _ = timed(lambda: compare(next(fresh), expected, actual, tol, bits, **kwargs), repeat)
                row(f"{kind}, {label}, {what}", f"{1024 * 1024 / t / 1e6:.1f}",
                    ">= 50" if label == "3%" else "", f"{t * 1e3:.1f}")
        if kind == "lines":
            print("  (runs compare as runs; FLIP and the causes' re-rendering are whole-image work: classifiers is "
                  "the rest)")
    print("(bench/bench_compare.py: more comparator cases, e.g. edge walking and Phong vs Blinn)")
    if llvm:
        # the comparator as runs use it: every suite scene, reference vs llvmpipe's own image
        from glconform.run import OpenedBackend, detect_tie_rule
        rule = detect_tie_rule(OpenedBackend(llvm.name, llvm, llvm.describe()))
        pairs = [(s, render(s, bits, rule), llvm.render(s)) for s in fixed]
        pixels = sum(s.width * s.height for s in fixed)
        differing = sum(not np.array_equal(e, a) for _, e, a in pairs)
        t, _ = timed(lambda: [compare(s, e, a, default_tolerance(s), bits) for s, e, a in pairs])
        row(f"suite vs llvmpipe ({differing}/{len(pairs)} differ)", f"{pixels / t / 1e6:.1f}", "",
            f"{t / len(pairs) * 1e3:.2f} ms/scene")


def _features(scene):
    from glconform.scene.features import scene_features
    return scene_features(scene)


if __name__ == "__main__":
    sys.exit(main())
