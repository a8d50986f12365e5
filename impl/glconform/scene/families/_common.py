"""Helpers shared by the scene families: exact coordinates, readable id numbers, a portable seeded generator."""

from __future__ import annotations

import math

from ..model import Draw, Mat4, Scene

SUBPIXEL = 16  # 2-D scenes put endpoints on a 1/16-pixel grid: exact in binary, snapped unchanged at 4 or 8 bits
MASK64 = (1 << 64) - 1


def on_grid(v: float) -> float:
    """v, which must already lie on the 1/16 grid (catches a generator that drifts off it)."""
    if (v * SUBPIXEL) != math.floor(v * SUBPIXEL):
        raise ValueError(f"{v!r} is not on the 1/{SUBPIXEL} pixel grid")
    return float(v)


def snap(v: float) -> float:
    """The nearest point of the 1/16 grid."""
    return math.floor(v * SUBPIXEL + 0.5) / SUBPIXEL


def quantize(v: float, bits: int = 20) -> float:
    """Round a value computed with transcendental functions to a binary grid, so that last-ulp differences between
    maths libraries do not change a scene's content hash (and with it its golden reference)."""
    return math.floor(v * (1 << bits) + 0.5) / (1 << bits)


def qvec(v) -> tuple[float, ...]:
    return tuple(quantize(float(x)) for x in v)


def qmat(m: Mat4) -> Mat4:
    return tuple(tuple(quantize(x, 24) for x in row) for row in m)  # type: ignore[return-value]


def num(v: float) -> str:
    """A number for an id: at least two decimals, exact up to the 1/16 grid (0.5 -> 0.50, 0.0625 -> 0.0625)."""
    text = f"{v:.4f}".rstrip("0")
    whole, _, frac = text.partition(".")
    if float(f"{whole}.{frac or '0'}") != v:
        raise ValueError(f"{v!r} needs more than 4 decimals; ids must name exact values")
    return f"{whole}.{frac:0<2}"


def pos(x: float, y: float, z: float = 0.0, w: float = 1.0) -> tuple[float, float, float, float]:
    return (float(x), float(y), float(z), float(w))


def gpos(x: float, y: float) -> tuple[float, float, float, float]:
    """A 2-D position that must be on the 1/16 grid."""
    return (on_grid(x), on_grid(y), 0.0, 1.0)


def rgb(r: int, g: int, b: int, a: int = 255) -> tuple[float, float, float, float]:
    """A colour from 8-bit values: k/255 converts back to exactly k (SPEC-NOTES section 4), no rounding ties."""
    return (r / 255, g / 255, b / 255, a / 255)


def params(**values) -> tuple[tuple[str, object], ...]:
    """The parameters field, with numpy scalars turned into plain Python values."""
    out = []
    for k, v in values.items():
        if isinstance(v, bool) or isinstance(v, str):
            out.append((k, v))
        elif isinstance(v, int) or (hasattr(v, "dtype") and v.dtype.kind in "iu"):
            out.append((k, int(v)))
        else:
            out.append((k, float(v)))
    return tuple(out)


def vec_text(v) -> str:
    """A vector as a parameter value (parameters hold scalars only)."""
    return ",".join(f"{float(x):g}" for x in v)


def scene(id: str, description: str, width: int, height: int, draws, parameters, **state) -> Scene:
    return Scene(id=id, width=width, height=height, draws=tuple(draws), description=description,
                 parameters=parameters, **state)


def line_draw(mode: str, points, colors) -> Draw:
    return Draw(mode=mode, positions=tuple(points), colors=tuple(colors))


class Rng:
    """splitmix64: a few lines, identical on every platform and Python version (unlike `random` or numpy's
    generators, whose streams may change), so seeded scenes keep their content and their golden images."""

    def __init__(self, seed: int):
        self.state = (seed * 0x9E3779B97F4A7C15 + 0x632BE59BD9B4E019) & MASK64

    def next64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def integer(self, lo: int, hi: int) -> int:
        """Uniform in [lo, hi] inclusive."""
        return lo + self.next64() % (hi - lo + 1)

    def grid(self, lo: float, hi: float) -> float:
        """A uniform point of the 1/16 grid in [lo, hi] (both on the grid)."""
        return self.integer(round(lo * SUBPIXEL), round(hi * SUBPIXEL)) / SUBPIXEL

    def unit(self) -> float:
        """Uniform in [0, 1), a multiple of 2^-53 (exact)."""
        return (self.next64() >> 11) / float(1 << 53)
