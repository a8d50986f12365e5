"""glconform benchmarks: one command, one table, ratios measured side by side in the same run.

    python bench/bench.py            # everything (several minutes on 2 cores)
    python bench/bench.py --quick    # smaller sweeps

Measures: the reference vs osmesa-llvmpipe on the default suite (scenes per second, ratio); scaling with viewport
size and primitive count (time per primitive and per pixel, reference and llvmpipe); the comparator's pixel rate;
the example scenes one by one; the whole `glconform run` wall time. Nothing here is asserted anywhere.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

import numpy as np

from glconform.compare import compare, default_tolerance
from glconform.reference import render
from glconform.run import example_scenes, suite_scenes
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho


def timed(fn, repeat=1):
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def open_llvmpipe():
    from glconform.backends.registry import open_backend
    try:
        return open_backend("osmesa-llvmpipe")
    except Exception as e:
        print(f"osmesa-llvmpipe unavailable: {e}", file=sys.stderr)
        return None


def random_scene(kind: str, size: int, count: int, seed: int = 1) -> Scene:
    rng = np.random.default_rng(seed)
    if kind == "triangles":
        centres = rng.uniform(0, size, (count, 1, 2))
        radius = max(size / np.sqrt(count), 2.0)
        pts = centres + rng.uniform(-radius, radius, (count, 3, 2))
        mode = "triangles"
    else:
        centres = rng.uniform(0, size, (count, 1, 2))
        pts = centres + rng.uniform(-size / 8, size / 8, (count, 2, 2))
        mode = "lines"
    pts = pts.reshape(-1, 2)
    colors = rng.uniform(0.1, 1, (len(pts), 4))
    colors[:, 3] = 1
    return Scene(id=f"bench/{kind}/{size}/{count}", width=size, height=size, projection=pixel_ortho(size, size),
                 draws=(Draw(mode, tuple((float(x), float(y), 0.0, 1.0) for x, y in pts),
                             tuple(map(tuple, colors.tolist()))),))


def row(*cells):
    print("  ".join(f"{c:>14}" if i else f"{c:<34}" for i, c in enumerate(cells)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    llvm = open_llvmpipe()
    bits = llvm.describe().subpixel_bits if llvm else 8

    print("\n== examples: one scene at a time (best of 3) ==")
    row("scene", "reference ms", "llvmpipe ms")
    for scene in example_scenes():
        t_ref, _ = timed(lambda: render(scene, bits), 3)
        t_gl = timed(lambda: llvm.render(scene), 3)[0] if llvm else float("nan")
        row(scene.id, f"{t_ref * 1e3:.2f}", f"{t_gl * 1e3:.2f}")

    print("\n== default suite ==")
    scenes = suite_scenes()
    if args.quick:
        scenes = scenes[::4]
    fixed = [s for s in scenes if llvm is None or not (
        {"fragment_lighting", "phong_specular"} & set(_features(s)))]
    t_ref, _ = timed(lambda: [render(s, bits) for s in fixed])
    t_gl = timed(lambda: [llvm.render(s) for s in fixed])[0] if llvm else float("nan")
    row("scenes", "reference /s", "llvmpipe /s", "ratio ref/gl")
    row(str(len(fixed)), f"{len(fixed) / t_ref:.1f}", f"{len(fixed) / t_gl:.1f}", f"{t_ref / t_gl:.2f}")

    print("\n== scaling (time per primitive / per pixel) ==")
    row("scene", "reference s", "llvmpipe s", "ratio", "ref us/prim", "ref ns/pixel")
    sizes = (256, 1024) if args.quick else (256, 512, 1024, 2048)
    counts = (10, 1000, 10000) if args.quick else (10, 1000, 10000, 100000)
    for kind in ("triangles", "lines"):
        for size in sizes:
            for count in counts:
                if (size, count) not in {(sizes[0], c) for c in counts} | {(s, counts[-1]) for s in sizes}:
                    continue
                scene = random_scene(kind, size, count)
                t_ref, _ = timed(lambda: render(scene, bits))
                t_gl = timed(lambda: llvm.render(scene))[0] if llvm else float("nan")
                row(f"{kind} {size}^2 x{count}", f"{t_ref:.3f}", f"{t_gl:.3f}", f"{t_ref / t_gl:.2f}",
                    f"{t_ref / count * 1e6:.1f}", f"{t_ref / size ** 2 * 1e9:.1f}")

    print("\n== comparator (1024^2) ==")
    row("case", "Mpixel/s")
    for kind in ("triangles", "lines"):
        scene = random_scene(kind, 1024, 2000)
        expected = render(scene, bits)
        tol = default_tolerance(scene)
        t, _ = timed(lambda: compare(scene, expected, expected.copy(), tol, bits), 3)
        row(f"{kind}, identical", f"{1024 * 1024 / t / 1e6:.1f}")
        actual = expected.copy()
        actual[::7, ::5, 0] ^= 3  # scattered small differences: every pixel path of the comparator runs
        t, _ = timed(lambda: compare(scene, expected, actual, tol, bits, flip=False), 3)
        row(f"{kind}, 3% differ, no FLIP", f"{1024 * 1024 / t / 1e6:.1f}")
        t, _ = timed(lambda: compare(scene, expected, actual, tol, bits), 1)
        row(f"{kind}, 3% differ, FLIP", f"{1024 * 1024 / t / 1e6:.1f}")
    print("(bench/bench_compare.py: more comparator cases, e.g. edge walking and Phong vs Blinn)")
    if llvm:
        # the comparator as runs use it: every suite scene, reference vs llvmpipe's own image
        from glconform.run import OpenedBackend, detect_tie_rule
        rule = detect_tie_rule(OpenedBackend(llvm.name, llvm, llvm.describe()))
        pairs = [(s, render(s, bits, rule), llvm.render(s)) for s in fixed]
        pixels = sum(s.width * s.height for s in fixed)
        differing = sum(not np.array_equal(e, a) for _, e, a in pairs)
        t, _ = timed(lambda: [compare(s, e, a, default_tolerance(s), bits) for s, e, a in pairs])
        row(f"suite vs llvmpipe ({differing}/{len(pairs)} differ)", f"{pixels / t / 1e6:.1f}",
            f"{t / len(pairs) * 1e3:.2f} ms/scene")

    if llvm:
        llvm.close()
    print("\n== whole default run (glconform run) ==")
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "glconform", "run", "--out", out, "--run-id", "bench"],
                              capture_output=True, text=True)
        wall = time.perf_counter() - t
    row("glconform run", f"{wall:.1f} s", f"exit {proc.returncode}")
    return 0


def _features(scene):
    from glconform.scene.features import scene_features
    return scene_features(scene)


if __name__ == "__main__":
    sys.exit(main())
