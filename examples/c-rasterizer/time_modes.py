"""Per-scene time of the exec adapter with softrast: one process per scene vs one server for all scenes.

    make -C examples/c-rasterizer && python examples/c-rasterizer/time_modes.py [--scenes 100] [--size 32]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from glconform.backends.external import ExecBackend
from glconform.scene import Draw, Scene
from glconform.scene.matrices import pixel_ortho

PROGRAM = Path(__file__).resolve().parent / "build" / "softrast"


def scenes(count: int, size: int) -> list[Scene]:
    out = []
    for i in range(count):
        a = 2 * math.pi * i / count
        c, s = math.cos(a) * size * 0.4, math.sin(a) * size * 0.4
        m = size / 2
        out.append(Scene(id=f"timing/{i}", width=size, height=size, projection=pixel_ortho(size, size), draws=(
            Draw("triangles", ((m, m), (m + c, m + s), (m - s, m + c)), ((1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1))),
            Draw("lines", ((m, m), (m - c, m - s)), ((1, 1, 1, 1),) * 2))))
    return out


def per_scene_ms(serve: bool, batch: list[Scene]) -> float:
    with ExecBackend([str(PROGRAM)], serve=serve) as backend:
        backend.render(batch[0])  # a server's start-up is paid once; count it below for fairness
        start = time.perf_counter()
        for scene in batch:
            backend.render(scene)
        return (time.perf_counter() - start) * 1000 / len(batch)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=100)
    parser.add_argument("--size", type=int, default=32)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    batch = scenes(args.scenes, args.size)
    for serve in (False, True):
        best = min(per_scene_ms(serve, batch) for _ in range(args.repeat))
        mode = "serve   " if serve else "one-shot"
        print(f"{mode} {args.scenes} scenes of {args.size}x{args.size}: {best:.3f} ms per scene (best of {args.repeat})")
    start = time.perf_counter()
    with ExecBackend([str(PROGRAM)], serve=True) as backend:
        for scene in batch:
            backend.render(scene)
    print(f"serve including server start-up: {(time.perf_counter() - start) * 1000 / len(batch):.3f} ms per scene")


if __name__ == "__main__":
    main()
