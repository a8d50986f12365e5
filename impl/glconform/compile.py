"""The numba kernels (reference.kernels, compare.kernels, compare.interpolation_kernels) compiled into numba's
on-disk cache ahead of use.

numba compiles a kernel on its first call in a process and keeps it in its cache (__pycache__ beside the module, or
the user's cache directory where that is read-only); a process that finds the cache current loads the kernels in
well under a second. bootstrap.sh calls compile_kernels() once, so the test workers and the run's workers, started
side by side, load the kernels instead of each compiling them (seconds of CPU each) at the same time.
"""

from __future__ import annotations

from .compare import compare
from .reference import render
from .scene import Draw, Light, Lighting, Scene


def compile_kernels() -> None:
    """Draw small scenes of lines, a triangle and a lit triangle with the reference and compare each with a damaged
    copy of itself, which takes every kernel's path once."""
    lines = Scene(id="compile-kernels/lines", width=16, height=16,
                  draws=(Draw("lines", ((-0.9, -0.8, 0), (0.9, 0.7, 0), (-0.7, 0.9, 0), (0.6, -0.9, 0))),))
    triangles = Scene(id="compile-kernels/triangles", width=16, height=16,
                      draws=(Draw("triangles", ((-1, -1, 0), (1, -1, 0), (0, 1, 0))),))
    lit = triangles.replace(id="compile-kernels/lit", lighting=Lighting(lights=(Light(index=0),)),
                            draws=(Draw("triangles", ((-1, -1, 0), (1, -1, 0), (0, 1, 0)),
                                        normals=((0, 0, 1),) * 3),))  # the lit tables are read-only arrays
    for scene in (lines, triangles, lit):
        image = render(scene)
        damaged = image.copy()
        damaged[::3, ::2, 0] ^= 3
        compare(scene, image, damaged)


if __name__ == "__main__":
    compile_kernels()
