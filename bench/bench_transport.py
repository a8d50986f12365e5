"""Transport overhead: every GL backend's renderer called in-process against the same renderer through its worker,
and the exec backend (examples/c-rasterizer's softrast, which this bench builds) against the same program run alone
on the same request bytes, side by side.

    python bench/bench_transport.py             # 1024^2 x 10k triangles and lines
    python bench/bench_transport.py --quick     # 256^2 x 1000 instead

Overhead = (through glconform - alone) / alone; the target is <= 10 % at 1024^2 x 10k. The two paths alternate in
one process, so both see the same load, and each figure is the best of its runs. Two clocks: wall time (what a run
waits for; on a shared machine it carries the other processes' load) and CPU time (this process and the worker or
server, all threads: what the transport itself costs, whatever the load). Both paths read a Scene's vertex data from
the same arrays, made once per Draw (backends.packed), so the comparison is like with like; what making them costs,
once per scene whichever backends render it, is printed beside. Nothing here is asserted anywhere.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_scenes import random_scene, row, timed  # noqa: E402

TARGET = 0.10
CASES = (("triangles", 1024, 10000), ("lines", 1024, 10000))
QUICK_CASES = (("triangles", 256, 1000), ("lines", 256, 1000))
ROUNDS = 5  # alternations per --repeat
BUDGET_S = 20.0  # per case and path: a slow renderer (softpipe) stops after --repeat alternations past this
BATCH = 10  # exec: scenes per timed batch
C_EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "c-rasterizer"


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def cpu_seconds(pids=()) -> float:
    """CPU time of this process and of processes `pids`, all their threads (Linux's schedstat, in nanoseconds;
    nan where there is no /proc)."""
    total = time.process_time()
    for pid in pids:
        try:
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/schedstat") as f:
                    total += int(f.read().split()[0]) / 1e9
        except OSError:
            return float("nan")
    return total


def minor_faults(pids=()) -> int:
    """Minor page faults so far of this process and of processes `pids` (a fresh page touched, or a page mapped
    again): what an allocator that hands back memory and maps it anew costs; -1 where there is no /proc."""
    total = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                total += int(f.read().rsplit(")", 1)[1].split()[7])  # field 10, minflt
        except OSError:
            return -1
    return total


def measured(fn, pids=()) -> tuple[float, float]:
    """(wall seconds, CPU seconds of this process and `pids`) of one call of fn."""
    cpu, wall = cpu_seconds(pids), time.perf_counter()
    fn()
    return time.perf_counter() - wall, cpu_seconds(pids) - cpu


def alternate(first, second, repeat: int, most: int) -> tuple[list, list]:
    """Call first() and second() in turn, `most` times or until BUDGET_S has passed per function (at least `repeat`
    times); returns the values they return."""
    a, b = [], []
    start = time.perf_counter()
    while len(a) < most and (len(a) < repeat or time.perf_counter() - start < 2 * BUDGET_S):
        a.append(first())
        b.append(second())
    return a, b


def best(pairs: list) -> tuple[float, float]:
    """The least wall time and the least CPU time of (wall, CPU) pairs."""
    return min(w for w, _ in pairs), min(c for _, c in pairs)


def overhead(through: float, alone: float) -> str:
    return f"{(through - alone) / alone:+.1%}"


# ---------------------------------------------------------------------------------------------------- GL workers


def gl_backends() -> list:
    from glconform.backends.registry import available_backends
    return [e.name for e in available_backends(["gl"])]


def side_by_side(name: str, cases, repeat: int) -> dict:
    """Run in a fresh process per backend (its PyOpenGL platform is process-wide): the backend's renderer built here
    directly and the same backend through its worker, rendering each scene alternately. Per case: best in-process
    and worker (wall, CPU) times, the best transport time (a worker render's wall time minus the renderer's own time
    inside the worker, which the worker reports with each image), what packing the scene's vertex data costs the
    first time (a fresh, equal scene), and the median minor page faults per scene of each path."""
    from glconform.backends.packed import pack_draws
    from glconform.backends.registry import open_backend
    backend = open_backend(name)
    spec = backend.spec  # a WorkerBackend: build its renderer here as well
    os.environ.update(spec.env)
    module_name, _, attr = spec.renderer.partition(":")
    renderer = getattr(importlib.import_module(module_name), attr)(**spec.options)
    out = {}
    try:
        for kind, size, count in cases:
            scene = random_scene(kind, size, count)
            fresh = random_scene(kind, size, count)  # equal to scene, but its arrays are not made yet
            t_pack = timed(lambda: pack_draws(fresh.draws))[0]
            renderer.render(scene), backend.render(scene)  # warm-up: context resize, shader compile, packing
            transport, faults_in, faults_out = [], [], []

            def in_process():
                faults = minor_faults()
                times = measured(lambda: renderer.render(scene))
                faults_in.append(minor_faults() - faults)
                return times

            def through_worker():
                pids = (backend._proc.pid,)
                faults = minor_faults(pids)
                times = measured(lambda: backend.render(scene), pids)
                faults_out.append(minor_faults(pids) - faults)
                transport.append(times[0] - backend.last_render_seconds)
                return times
            inner, outer = alternate(in_process, through_worker, repeat, ROUNDS * repeat)
            out[f"{kind}/{size}/{count}"] = (*best(inner), *best(outer), min(transport), t_pack, len(inner),
                                             median(faults_in), median(faults_out))
    finally:
        backend.close()
        renderer.close()
    return out


def run_in_fresh_process(name: str, quick: bool, repeat: int, env: dict | None = None) -> dict:
    args = [sys.executable, os.path.abspath(__file__), "--in-process", name, "--repeat", str(repeat)]
    if quick:
        args.append("--quick")
    proc = subprocess.run(args, capture_output=True, text=True, timeout=1200, env=env)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def report(quick: bool = False, repeat: int = 3, env: dict | None = None) -> None:
    cases = QUICK_CASES if quick else CASES
    print(f"\n== transport: GL backends in-process vs through their worker (best of up to {ROUNDS * repeat}, "
          f"alternating; target overhead <= {TARGET:.0%} at 1024^2 x 10k; {load()}) ==", flush=True)
    row("backend / scene", "in-process ms", "worker ms", "wall (w-in)/in", "CPU in ms", "CPU worker ms",
        "CPU (w-in)/in", "target", "transport ms", "transport/in", "runs", "pack once ms", "faults in",
        "faults worker")
    for name in gl_backends():
        try:
            times = run_in_fresh_process(name, quick, repeat, env)
        except Exception as e:  # noqa: BLE001 - one backend failing must not hide the others
            row(name, "unavailable", str(e)[:60])
            continue
        for key, (w_in, c_in, w_out, c_out, t_transport, t_pack, runs, f_in, f_out) in times.items():
            row(f"{name} {key}", f"{w_in * 1e3:.1f}", f"{w_out * 1e3:.1f}", overhead(w_out, w_in),
                f"{c_in * 1e3:.1f}", f"{c_out * 1e3:.1f}", overhead(c_out, c_in), f"<= {TARGET:.0%}",
                f"{t_transport * 1e3:.2f}", f"{t_transport / w_in:.1%}", str(runs), f"{t_pack * 1e3:.1f}",
                f"{f_in:g}", f"{f_out:g}")
        print(f"  ({load()})", flush=True)
    print("(wall: best worker render against the best in-process render of the same renderer; CPU: the same for CPU\n"
          " time, this process and the worker, all threads; transport: a worker render's wall time minus the\n"
          " renderer's own time inside the worker (pipe, the vertices' copy into the shared block, pickling the\n"
          " scene without them; the image comes back as a view of the block); pack once: making a new scene's float64 vertex arrays, paid once per scene whichever\n"
          " backends render it, in-process or not; faults: median minor page faults per scene, this process for\n"
          " in-process, this process and the worker through it: fresh pages the allocators map and zero, which the\n"
          " worker avoids by keeping freed heap memory, backends.worker.keep_heap_memory)")


# ---------------------------------------------------------------------------------------------------- exec


def build_softrast(build: Path) -> tuple[Path | None, str]:
    """The C example built into `build` with make (or cc directly where make is missing); (None, why) if it can't
    be built here."""
    program = build / "softrast"
    make = shutil.which("make")
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        return None, "no C compiler (cc, gcc or clang) on PATH: apt-get install gcc make"
    if make:
        command = [make, "-s", "-C", str(C_EXAMPLE), f"BUILD={build}", f"CC={cc}"]
    else:
        build.mkdir(parents=True, exist_ok=True)
        command = [cc, "-O2", "-std=c99", "-o", str(program), str(C_EXAMPLE / "src" / "softrast.c"),
                   str(C_EXAMPLE / "src" / "json.c"), "-lm"]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        return None, f"{' '.join(command[:2])} failed: {(proc.stderr.strip().splitlines() or ['?'])[-1]}"
    return program, ""


def spawning_cpu() -> float:
    """CPU seconds of this process and of its children that have ended: what running a program costs."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + usage.ru_utime + usage.ru_stime


def program_alone(program: Path, request: bytes, serve: bool, tmp: Path):
    """A function timing the program by itself on these request bytes (a file on stdin, its output to /dev/null),
    returning (wall, CPU) seconds per scene. Serve mode: BATCH requests through one server, less the times of a
    server given none (its start-up); one-shot: one process for one request."""
    many, none = tmp / "requests", tmp / "none"
    many.write_bytes(request * (BATCH if serve else 1))
    none.write_bytes(b"")

    def run(path, *args) -> tuple[float, float]:
        cpu, wall = spawning_cpu(), time.perf_counter()
        with open(path, "rb") as stdin:
            subprocess.run([str(program), *args], stdin=stdin, stdout=subprocess.DEVNULL, check=True)
        return time.perf_counter() - wall, spawning_cpu() - cpu
    if not serve:
        return lambda: run(many)
    start_wall, start_cpu = best([run(none, "--serve") for _ in range(3)])
    return lambda: tuple((t - s) / BATCH for t, s in zip(run(many, "--serve"), (start_wall, start_cpu)))


def through_glconform(program: Path, scene, serve: bool, shared_memory: bool = True):
    """The exec backend and a function timing BATCH renders of the scene with it (one server, or a process each),
    returning (wall, CPU of this process and the server) seconds per scene. shared_memory: False keeps the
    server's requests and images in the pipes (protocol 3's way)."""
    from glconform.backends.external import ExecBackend
    backend = ExecBackend([str(program)], serve=serve, shared_memory=shared_memory)
    backend.render(scene)  # a server starts once per run: not counted, as it is not counted alone

    def run():
        if not serve:
            cpu, wall = spawning_cpu(), time.perf_counter()
            backend.render(scene)
            return time.perf_counter() - wall, spawning_cpu() - cpu
        pids = (backend._server.proc.pid,)
        return tuple(t / BATCH for t in measured(lambda: [backend.render(scene) for _ in range(BATCH)], pids))
    return backend, run


def report_exec(repeat: int = 3, quick: bool = False) -> None:
    """The exec backend with the C example, in serve mode and one process per scene, against the program alone on
    the same request bytes (its own reading, rendering and writing, outside glconform), alternating."""
    from glconform.backends.external import binary_request, scene_request
    rounds = max(repeat, 3)
    print(f"\n== transport: exec backend, examples/c-rasterizer softrast, protocol 4 (serve: mean of {BATCH} scenes;"
          f" best of {rounds} alternating runs; target overhead <= {TARGET:.0%} at 1024^2 x 10k; {load()}) ==",
          flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        program, why = build_softrast(Path(tmp) / "build")
        if program is None:
            row("softrast", "not built", why)
            return
        row("scene / mode", "glconform ms", "alone ms", "wall (g-a)/a", "CPU glconform", "CPU alone",
            "CPU (g-a)/a", "target", "request ms", "v2 JSON ms")
        for kind, size, count in QUICK_CASES if quick else CASES:
            scene = random_scene(kind, size, count)
            request = binary_request(scene)
            t_request = timed(lambda: binary_request(scene), BATCH)[0]
            t_json = timed(lambda: scene_request(scene), 2)[0]
            for mode, serve, shared in (("serve", True, True), ("serve, pipes", True, False),
                                        ("one-shot", False, False)):
                alone = program_alone(program, request, serve, Path(tmp))
                backend, through = through_glconform(program, scene, serve, shared)
                with backend:
                    (w_alone, c_alone), (w_through, c_through) = map(best, alternate(alone, through, rounds, rounds))
                target = f"<= {TARGET:.0%}" if mode == "serve" else "(start-up)" if not serve else ""
                row(f"softrast {kind}/{size}/{count} {mode}", f"{w_through * 1e3:.1f}",
                    f"{w_alone * 1e3:.1f}", overhead(w_through, w_alone), f"{c_through * 1e3:.1f}",
                    f"{c_alone * 1e3:.1f}", overhead(c_through, c_alone), target, f"{t_request * 1e3:.2f}",
                    f"{t_json * 1e3:.1f}")
        print(f"  ({load()})")
    print("(alone: softrast reading the same protocol-3 request bytes from a file and writing to /dev/null; serve:\n"
          " per request through one server, its start-up subtracted on both sides, the arrays and the image in the\n"
          " shared memory (protocol 4); serve, pipes: the same server with both in its pipes (protocol 3's way);\n"
          " one-shot: a process per scene, start-up included on both sides, which the target does not cover. CPU:\n"
          " glconform's process and the program. request: building the protocol-3 request (included in glconform\n"
          " ms); v2 JSON: the version-2 JSON request of the same scene, for comparison)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--in-process", metavar="BACKEND", help=argparse.SUPPRESS)
    parser.add_argument("--exec-only", action="store_true", help="only the exec backend's table")
    args = parser.parse_args()
    # the allocator of the processes the product renders in (a run's workers, the GL workers), as bench.py does:
    # the exec backend's reply buffer is then heap memory, not a fresh mapping faulted in page by page
    from glconform.backends.worker import keep_heap_memory
    keep_heap_memory()
    if args.in_process:
        print(json.dumps(side_by_side(args.in_process, QUICK_CASES if args.quick else CASES, args.repeat)))
        return 0
    if not args.exec_only:
        report(args.quick, args.repeat)
    report_exec(args.repeat, args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
