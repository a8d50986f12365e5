"""Check that a change to the comparator leaves every verdict as it was: record the verdicts (and category maps) of
a fixed set of differing image pairs, then check a later version of the package against the record.

    python bench/compare_identity.py record before.json     # on the version before the change
    python bench/compare_identity.py check before.json      # on the version after it: names every pair that differs

The pairs: every lines, triangles, lighting and examples scene of the suite, the reference (8 subpixel bits,
top-left) against the textbook backends' and (where available) llvmpipe's and softpipe's images, the reference at 4
subpixel bits and with the bottom-left tie rule, scattered small errors and a one-pixel shift (these three also
compared as from a backend of 4 subpixel bits: a wider position uncertainty); and bench.py's 1024^2 x 2000 random
scenes with 3% differing. The pairs are made by the version that runs, so run both versions with the
same reference (a comparator change only). A speed change must keep this check at zero differences; a rule change
shows here which verdicts it changes."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_scenes import random_scene  # noqa: E402
from glconform.atomic import atomic_write_text  # noqa: E402
from glconform.backends.base import BackendError  # noqa: E402
from glconform.classic.backends import BresenhamBackend, DDABackend  # noqa: E402
from glconform.compare import compare, default_tolerance  # noqa: E402
from glconform.reference import render  # noqa: E402
from glconform.run import suite_scenes  # noqa: E402

BITS = 8
COARSE_BITS = 4  # a backend snapping to a coarser grid than the reference's
COARSE_LABELS = ("bottom-left", "scattered", "shifted")


def gl_backends() -> list:
    from glconform.backends.registry import available_backends, open_backend
    names = {e.name for e in available_backends(["gl"])}
    missing = sorted({"osmesa-llvmpipe", "osmesa-softpipe"} - names)
    if missing:
        print(f"not available here, left out: {', '.join(missing)}")
    return [open_backend(n) for n in ("osmesa-llvmpipe", "osmesa-softpipe") if n in names]


def differing_images(scene, expected, gl):
    """(label, image) of the images compared with the reference's `expected` for one scene."""
    for backend in (DDABackend(), BresenhamBackend(), *gl):
        try:
            yield backend.name, backend.render(scene)
        except BackendError:
            pass
    yield "reference-4-bits", render(scene, 4)
    yield "bottom-left", render(scene, BITS, "bottom-left")
    scattered = expected.copy()
    scattered[::7, ::5, 0] ^= 3
    yield "scattered", scattered
    yield "shifted", np.roll(expected, 1, axis=1)


def pairs():
    """(key, scene, expected, actual, the backend's subpixel bits) of every pair, the identical ones left out."""
    gl = gl_backends()
    for scene in suite_scenes(["lines", "triangles", "lighting", "examples"]):
        expected = render(scene, BITS)
        for label, actual in differing_images(scene, expected, gl):
            if not np.array_equal(expected, actual):
                yield f"{scene.id} {label}", scene, expected, actual, BITS
                if label in COARSE_LABELS:
                    yield f"{scene.id} {label} @{COARSE_BITS}", scene, expected, actual, COARSE_BITS
    for kind in ("lines", "triangles"):
        scene = random_scene(kind, 1024, 2000)
        expected = render(scene, BITS)
        actual = expected.copy()
        actual[::7, ::5, 0] ^= 3
        yield f"{scene.id} 3%", scene, expected, actual, BITS
    for backend in gl:
        backend.close()


def digest(scene, expected, actual, bits) -> str:
    result = compare(scene, expected, actual, default_tolerance(scene), bits, reference_bits=BITS, flip="never")
    h = hashlib.sha256(json.dumps(result.verdict.to_dict(), sort_keys=True, default=str).encode())
    h.update(result.category_map.tobytes())
    return h.hexdigest()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=("record", "check"))
    parser.add_argument("file", type=Path)
    args = parser.parse_args()
    want = None
    if args.mode == "check":  # read first: a bad record is said before minutes of comparing
        try:
            want = json.loads(args.file.read_text())
        except (OSError, ValueError) as e:
            print(f"{args.file}: not a record of compare_identity.py ({e})")
            return 2
    got = {key: digest(scene, e, a, bits) for key, scene, e, a, bits in pairs()}
    if want is None:
        atomic_write_text(args.file, json.dumps(got, indent=0, sort_keys=True))
        print(f"recorded {len(got)} verdicts in {args.file}")
        return 0
    differ = sorted(k for k in want.keys() | got.keys() if want.get(k) != got.get(k))
    for key in differ:
        print(f"differs: {key}")
    print(f"{len(got)} pairs, {len(differ)} differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
