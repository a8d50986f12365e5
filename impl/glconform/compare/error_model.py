"""The error model of shading: for every covered pixel an interval [lo, hi] of RGBA8 values a conforming
implementation may produce, as dEQP derives its bounds instead of one constant per test family.

Three sources of legitimate difference, each a term of the bound (the verdict reports what each contributed):

- **lighting**: the lighting equation of GL 2.1 section 2.14.1 evaluated in float32 instead of the reference's
  float64. `vertex_bounds` evaluates it in interval arithmetic: every normalized vector and dot product carries an
  absolute error of a few DELTA, pow() a relative error growing with its exponent, attenuation the error of the
  distance. The intervals widen by themselves where the equation is ill-conditioned: a steep pow() near n.h = 1
  (shininess 128 multiplies the error of n.h by 128), pow(0, s) with a small s, a halfway vector of a light nearly
  opposite the viewer, a vertex near the spot cone (the cone test may go either way: spot in [0, hi]) and a vertex
  where n.VP changes sign (f_i may be 0 or 1, so the highlight is in [0, hi]).
- **vertex colour conversion and interpolation**: GL 2.1 section 2.14.9 lets an implementation convert each vertex
  colour to fixed point with m >= 8 bits (+-1/2 LSB); the backend snaps vertices to its own subpixel grid and the
  reference to its grid, so a pixel centre's barycentrics differ: moving the vertices by at most d pixels per axis
  changes an interpolated value by at most d x |grad c|_1 (the weights sum to 1); float32 barycentrics add a
  relative 2^-21 of the plane equation's terms.
- **unorm conversion**: the framebuffer value is round(c x 255) or trunc(c x 255) (an implementation may truncate),
  so the lowest acceptable value is floor(lo x 255) and the highest round(hi x 255).

The pixel intervals follow the reference's own fragments (the same snapping, both tie rules) and its framebuffer
operations (depth test, last-wins, additive blending sum the intervals), so a pixel's bound is the interval of the
fragment that shows there.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..objectmemo import ObjectMemo
from ..reference.framebuffer import compose
from ..reference.geometry import Primitives, window_primitives
from ..reference.lighting import _dot, _normalize, _toward, light_positions, shade, shared_terms
from ..reference.renderer import line_fragment_weights
from ..reference.triangles import TIE_RULES
from ..scene import Lighting, Scene
from .keys import unique
from .pixels import LineRaster, TriangleRaster
from .proximity import boxes_holding, near_any

# Relative accuracy of one float32 operation of the lighting equation, with room for the approximations GL
# implementations use (rsqrt, exp2/log2 for pow): 2^-20, about 16 float32 ulps. (GL 2.1 section 2.1.1 asks for
# "about 1 part in 10^5"; real implementations are far better, and a bound that loose would hide real errors.)
DELTA = 2.0 ** -20
DOT_ERROR = 8 * DELTA          # absolute error of a dot product of two normalized vectors (each carries ~3 DELTA)
BARYCENTRIC_ERROR = 2.0 ** -21  # relative error of float32 plane equations / barycentrics
VERTEX_FIXED_POINT = 0.5       # LSB: GL 2.1 section 2.14.9, vertex colours in fixed point with m >= 8 bits
TERMS = ("lighting", "vertex fixed point", "interpolation", "barycentric", "unorm", "line gradient")


@dataclass
class Interval:
    lo: np.ndarray
    hi: np.ndarray

    def __add__(self, other: "Interval") -> "Interval":
        return Interval(self.lo + other.lo, self.hi + other.hi)

    def scale(self, k: np.ndarray) -> "Interval":
        """Times a constant k (any sign), broadcasting."""
        a, b = self.lo * k, self.hi * k
        return Interval(np.minimum(a, b), np.maximum(a, b))

    def times(self, other: "Interval") -> "Interval":
        """Product of two intervals whose values are >= 0 (factors of the lighting equation), where a zero factor
        keeps the product zero even against an infinite one (attenuation with a zero denominator, as the reference)."""
        with np.errstate(invalid="ignore"):
            lo = np.where((self.lo == 0) | (other.lo == 0), 0.0, self.lo * other.lo)
            hi = np.where((self.hi == 0) | (other.hi == 0), 0.0, self.hi * other.hi)
        return Interval(lo, hi)

    @classmethod
    def around(cls, value: np.ndarray, error: np.ndarray) -> "Interval":
        return cls(value - error, value + error)

    def clip(self, lo: float, hi: float) -> "Interval":
        return Interval(np.clip(self.lo, lo, hi), np.clip(self.hi, lo, hi))


def _pow(base: Interval, exponent: float) -> Interval:
    """base^exponent for base in [0, 1]-ish intervals (monotone), with pow's own relative error; 0^0 = 1."""
    lo = np.maximum(base.lo, 0.0) ** exponent
    hi = np.maximum(base.hi, 0.0) ** exponent
    rel = DELTA * (1.0 + exponent)
    return Interval(lo * (1 - rel), hi * (1 + rel))


def _unlit_where(lit_side: Interval, value: Interval) -> Interval:
    """f_i of 2.14.1: the value where n.VP > 0, 0 where n.VP <= 0, either where the interval straddles 0."""
    sure = lit_side.lo > 0
    never = lit_side.hi <= 0
    return Interval(np.where(sure, value.lo, 0.0), np.where(never, 0.0, value.hi))


def _attenuation(light, to_light: np.ndarray, finite: np.ndarray) -> Interval:
    """1 / (k0 + k1 d + k2 d^2) is decreasing in d >= 0: evaluate at d (1 -+ 2 DELTA), then the arithmetic's error."""
    n = len(to_light)
    if not light.positional:
        return Interval(np.ones(n), np.ones(n))
    k0, k1, k2 = light.attenuation
    d = np.where(finite, np.sqrt(_dot(to_light, to_light)), np.inf)

    def att(dist):
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            den = k0 + (k1 * dist if k1 else 0.0) + (k2 * dist * dist if k2 else 0.0)
            return 1.0 / den
    return Interval(att(d * (1 + 2 * DELTA)) * (1 - 4 * DELTA), att(d * (1 - 2 * DELTA)) * (1 + 4 * DELTA))


def _spot(light, to_light: np.ndarray) -> Interval:
    """spot_i in [0, hi] near the cone (the test may go either way), (cos +- e)^exp inside, 0 outside."""
    n = len(to_light)
    if not light.is_spot:
        return Interval(np.ones(n), np.ones(n))
    cosine = _dot(_normalize(-to_light), _normalize(light.spot_direction[None, :]))
    c = Interval.around(np.maximum(cosine, 0.0), DOT_ERROR)  # (.) clamps at 0 (2.14.1)
    cut = light.spot_cos_cutoff
    value = _pow(c.clip(0.0, 1.0), light.spot_exponent)
    # inside only where the cosine clears the cutoff beyond rounding; at cutoff 90 nothing is forced outside: GL 2.1
    # reads the test with the clamped product (behind the light passes, 0 >= cos 90) or the plain one (it fails),
    # and float32 cos 90 may fall on either side of 0 (both readings are accepted, run.convention)
    inside = c.lo >= cut + DELTA
    outside = (c.hi < cut - DELTA) & (cut > 0.0)
    return Interval(np.where(inside, value.lo, 0.0), np.where(outside, 0.0, value.hi))


def _halfway_dot(normal: np.ndarray, vp: np.ndarray, to_eye: np.ndarray, n_len: np.ndarray) -> Interval:
    """n . h with h = normalize(VP + V): the sum's error is amplified by 1 / |VP + V| (a light nearly opposite
    the viewer has an ill-defined halfway vector: then anything in [0, |n|])."""
    s = vp + to_eye
    length = np.sqrt(_dot(s, s))
    with np.errstate(divide="ignore"):
        error = n_len * (4 * DELTA + 16 * DELTA / length)
    value = _dot(normal, _normalize(s))
    error = np.where(length > 64 * DELTA, error, np.inf)
    return Interval(np.maximum(value - error, 0.0), np.minimum(value + error, n_len))


def vertex_bounds(lighting: Lighting, eye_position: np.ndarray, eye_normal: np.ndarray, vertex_color: np.ndarray,
                  back: bool, stage_normalize: bool = False) -> Interval:
    """The interval (N,4 each) of the lit colour sum c_pri + c_sec (each clamped to [0, 1], the sum not yet) of N
    points evaluated in float32, with the arguments of reference.lighting.shade (whose float64 result lies inside)."""
    terms = shared_terms(lighting, eye_position, eye_normal, vertex_color, back, stage_normalize)
    position, normal, m, shininess, separate, to_eye, base = (terms.position, terms.normal, terms.material,
                                                               terms.shininess, terms.separate, terms.to_eye,
                                                               terms.base)
    n_len = np.sqrt(_dot(normal, normal))
    primary = Interval(base.copy(), base.copy())
    secondary = Interval(np.zeros_like(base), np.zeros_like(base))
    magnitude = np.abs(base)  # sum of |terms|, for the accumulation's rounding
    for light in light_positions(lighting):
        to_light, finite = _toward(position, light.position)
        vp = _normalize(to_light)
        n_vp = Interval.around(_dot(normal, vp), DOT_ERROR * np.maximum(n_len, 1.0))
        if lighting.specular_model == "phong":
            reflected = 2.0 * _dot(normal, vp)[:, None] * normal - vp
            r_e = _dot(reflected, to_eye)
            err = 3 * DOT_ERROR * np.maximum(n_len, 1.0) ** 2
            dot = Interval(np.maximum(r_e - err, 0.0), np.maximum(r_e + err, 0.0))
        else:
            dot = _halfway_dot(normal, vp, to_eye, n_len)
        highlight = _unlit_where(n_vp, _pow(dot, shininess))
        scale = _attenuation(light, to_light, finite).times(_spot(light, to_light))
        diffuse = Interval(np.maximum(n_vp.lo, 0.0), np.maximum(n_vp.hi, 0.0))
        ambient_term = m["ambient"][:, :3] * light.ambient[:3]
        diffuse_ambient = _diffuse_ambient(ambient_term, diffuse, m["diffuse"][:, :3] * light.diffuse[:3])
        specular = _column(highlight).scale(m["specular"][:, :3] * light.specular[:3])
        lit_da = _column(scale).times_signed(diffuse_ambient)
        lit_s = _column(scale).times_signed(specular)
        magnitude = magnitude + np.maximum(np.abs(lit_da.lo), np.abs(lit_da.hi)) + np.maximum(
            np.abs(lit_s.lo), np.abs(lit_s.hi))
        if separate:
            primary, secondary = primary + lit_da, secondary + lit_s
        else:
            primary = primary + lit_da + lit_s
    with np.errstate(invalid="ignore"):
        rounding = np.nan_to_num(DELTA * magnitude, nan=np.inf)
    primary = Interval(primary.lo - rounding, primary.hi + rounding).clip(0.0, 1.0)
    secondary = secondary.clip(0.0, 1.0)
    total = primary + secondary  # the colour sum is clamped per fragment, after interpolation (3.9)
    alpha = np.clip(m["diffuse"][:, 3:4], 0.0, 1.0)  # the lit alpha is the diffuse alpha (2.14.1): exact
    return Interval(np.concatenate([total.lo, alpha], axis=1), np.concatenate([total.hi, alpha], axis=1))


def _column(x: Interval) -> "_Col":
    return _Col(x.lo[:, None], x.hi[:, None])


class _Col(Interval):
    """An (N,1) interval of a non-negative factor (attenuation x spot, a highlight) times (N,3) terms."""

    def times_signed(self, term: Interval) -> Interval:
        """Non-negative self times a term of any sign; a zero term stays zero against an infinite factor."""
        with np.errstate(invalid="ignore"):
            c = [np.where(t == 0, 0.0, f * t) for f in (self.lo, self.hi) for t in (term.lo, term.hi)]
        return Interval(np.minimum.reduce(c), np.maximum.reduce(c))


def _diffuse_ambient(ambient: np.ndarray, diffuse: Interval, colour: np.ndarray) -> Interval:
    d = Interval(diffuse.lo[:, None], diffuse.hi[:, None]).scale(colour)
    return Interval(ambient + d.lo, ambient + d.hi)


# ---------------------------------------------------------------------------------------------- pixels

_SIDES = 2  # vertex tables hold [front lo, front hi, front nominal, back lo, back hi, back nominal], 4 columns each


@dataclass
class TermParts:
    """What varies between fragments in the terms of their intervals, written out for one fragment at a time: the
    lighting interval's width, and the interpolation and barycentric errors added on each side (_widen)."""

    fragments: "_Fragments"
    position_px: float
    size: int

    def __len__(self) -> int:
        return len(self.fragments.lo)

    def at(self, row: int, channel: int) -> list[float]:
        """The LSB each of TERMS adds to the width of one fragment's interval, in one channel (the line gradient
        is the pixel's, not the fragment's: 0 here)."""
        from . import interpolation_kernels  # numba: imported on first use, not with the package
        f = self.fragments
        lighting = float(f.hi[row, channel] - f.lo[row, channel])
        interp, bary = interpolation_kernels.interval_terms(float(f.gradient[row, channel]),
                                                            float(f.nominal[row, channel]), self.position_px,
                                                            self.size, BARYCENTRIC_ERROR)
        return [lighting * 255.0, 2 * VERTEX_FIXED_POINT, 2 * interp * 255.0, 2 * bary * 255.0, 1.0, 0.0]


@dataclass
class PixelBounds:
    """Per pixel (flat ids y * W + x) the lowest and highest acceptable RGBA8 value, and the terms of the bound."""

    lo: np.ndarray       # (N, 4) int64
    hi: np.ndarray       # (N, 4) int64
    covered: np.ndarray  # (N,) bool: a reference fragment lies here
    pixel: np.ndarray    # (k,) pixel id of each reference fragment (first tie rule), for terms_at
    order: np.ndarray    # (k,) submission order of each fragment
    terms: list[TermParts]  # the fragments' terms, part after part (their rows follow pixel and order)
    line_gradient: np.ndarray | None = None  # (N,) LSB per side from the line-gradient allowance

    def terms_at(self, pixel: int, channel: int) -> dict[str, float]:
        """What each term added to the width of [lo, hi] at one pixel and channel, in LSB (the fragment that shows
        there: the last one submitted)."""
        at = np.flatnonzero(self.pixel == pixel)
        out = {name: 0.0 for name in TERMS}
        if len(at):
            f = int(at[np.argmax(self.order[at])])
            for part in self.terms:  # the part holding row f
                if f < len(part):
                    out.update({name: round(v, 3) for name, v in zip(TERMS, part.at(f, channel))})
                    break
                f -= len(part)
        if self.line_gradient is not None:
            out["line gradient"] = float(2 * self.line_gradient[pixel])
        return out


_models = ObjectMemo()  # scene -> its _model_scene, one object while the scene lives (its primitives are memoized)


def _model_scene(scene: Scene) -> Scene:
    """The scene whose window primitives carry each vertex's lighting inputs (eye position, normal, colour):
    per-fragment staging of the same geometry. Geometry and facing do not depend on lighting."""
    if scene.lighting is None:
        return scene
    model = _models.get(scene)
    if model is None:
        model = scene.replace(shade_model="smooth", lighting=dataclasses.replace(scene.lighting, stage="fragment"))
        _models.put(scene, (), model)
    return model


LIT_TABLE_MEMO_BYTES = 128 << 20
_lit_tables = ObjectMemo(LIT_TABLE_MEMO_BYTES)  # a primitives' attribute array -> its lit table, while it lives


def _memoized_lit_table(lighting: Lighting, inputs: np.ndarray, two_side: bool) -> np.ndarray:
    """_lit_table, kept while `inputs` lives when it is read-only (window_primitives' arrays are, memoized per
    scene object): every backend's comparison of a lit scene reads the same table."""
    key = (lighting, two_side)
    table = _lit_tables.get(inputs, key)
    if table is None:
        table = _lit_table(lighting, inputs, two_side)
        if not inputs.flags.writeable:  # nothing changes a read-only array's values under the memo
            table.flags.writeable = False
            _lit_tables.put(inputs, key, table, table.nbytes)
    return table


def _lit_table(lighting: Lighting, inputs: np.ndarray, two_side: bool, stage_normalize: bool = False) -> np.ndarray:
    """(..., 11) lighting inputs -> (..., 24) [front lo, hi, nominal, back lo, hi, nominal]."""
    flat = inputs.reshape(-1, inputs.shape[-1])
    eye, normal, colour = flat[:, 0:4], flat[:, 4:7], flat[:, 7:11]
    parts = []
    for back in (False, True):
        if back and not two_side:
            parts += parts[:3]
            break
        bound = vertex_bounds(lighting, eye, normal, colour, back, stage_normalize)
        nominal = sum(shade(lighting, eye, normal, colour, back, stage_normalize))
        parts += [bound.lo, bound.hi, nominal]
    return np.concatenate(parts, axis=1).reshape(inputs.shape[:-1] + (24,))


def _colour_table(colours: np.ndarray) -> np.ndarray:
    """Unlit (..., 8) front and back colours -> the same 24 columns (exact: lo = hi = nominal)."""
    f, b = colours[..., 0:4], colours[..., 4:8]
    return np.concatenate([f, f, f, b, b, b], axis=-1)


def _interpolate(prims: Primitives, table: np.ndarray, index: np.ndarray, weights: np.ndarray,
                 columns: np.ndarray | None = None) -> np.ndarray:
    """Perspective-correct interpolation (14.6.1 eq. 14.9) of a per-vertex table ((n, k, m)) at window weights,
    at the given columns (default all)."""
    from . import interpolation_kernels  # numba: imported on first use, not with the package
    columns = np.arange(table.shape[-1]) if columns is None else np.asarray(columns, np.int64)
    return interpolation_kernels.interpolate(prims.inv_w, table, np.asarray(index, np.int64),
                                             np.asarray(weights, np.float64), columns)


def _barycentric(v: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Window-space barycentrics (n, 3) of points p (n, 2) in triangles v (n, 3, 2), any p (extrapolated outside)."""
    def cross(a, b):
        return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    area = cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    l0 = cross(v[:, 1] - p, v[:, 2] - p) / area
    l1 = cross(v[:, 2] - p, v[:, 0] - p) / area
    return np.stack([l0, l1, 1.0 - l0 - l1], axis=1)


@dataclass
class _Fragments:
    pixel: np.ndarray
    depth: np.ndarray
    order: np.ndarray
    lo: np.ndarray       # (k, 4) colour units: the lighting interval
    hi: np.ndarray
    nominal: np.ndarray
    gradient: np.ndarray  # (k, 4) |d c / d x| + |d c / d y| per pixel


NOMINAL_COLUMNS = [8, 9, 10, 11, 20, 21, 22, 23]  # front and back nominal colours of a 24-column table


def _shows_back(front: np.ndarray, two_side: bool) -> np.ndarray:
    return ~front if two_side else np.zeros(len(front), bool)


def _side(front: np.ndarray, two_side: bool, values: np.ndarray) -> np.ndarray:
    """(k, 24) -> (k, 12): the front or back columns each fragment shows (lines and front faces: front)."""
    return np.where(_shows_back(front, two_side)[:, None], values[:, 12:24], values[:, 0:12])


def _interpolated_side(prims: Primitives, table: np.ndarray, index: np.ndarray, weights: np.ndarray,
                       front: np.ndarray, two_side: bool) -> np.ndarray:
    """_side of the interpolated 24-column table; one-sided, only the front columns are interpolated."""
    if two_side:
        return _side(front, two_side, _interpolate(prims, table, index, weights))
    return _interpolate(prims, table, index, weights, np.arange(12))


def _fragment_values(scene: Scene, prims: Primitives, table: np.ndarray, flat: np.ndarray, index: np.ndarray,
                     xy: np.ndarray, weights: np.ndarray, bits: int, lines: bool) -> _Fragments:
    two_side = scene.lighting is not None and scene.lighting.two_side
    front = prims.front[index]
    fragment_stage = scene.lighting is not None and scene.lighting.stage == "fragment" and \
        scene.shade_model == "smooth"
    if scene.shade_model == "flat":
        values = _side(front, two_side, flat[index])
        gradient = np.zeros((len(index), 4))
    elif fragment_stage:
        inputs = _interpolate(prims, table, index, weights)
        values = _side(front, two_side, _lit_table(scene.lighting, inputs, two_side, stage_normalize=True))
        gradient = _gradient(scene, prims, table, index, xy, weights, bits, lines, values[:, 8:12], inputs_stage=True)
    else:
        values = _interpolated_side(prims, table, index, weights, front, two_side)
        gradient = _gradient(scene, prims, table, index, xy, weights, bits, lines, values[:, 8:12])
    depth = np.einsum("nk,nk->n", weights, prims.window[index, :, 2])
    return _Fragments(xy[:, 1] * scene.width + xy[:, 0], depth, prims.order[index], values[:, 0:4], values[:, 4:8],
                      values[:, 8:12], gradient)


def _gradient(scene, prims, table, index, xy, weights, bits, lines, nominal, inputs_stage=False) -> np.ndarray:
    """|grad c|_1 of the nominal interpolated colour at each fragment, in colour units per pixel."""
    two_side = scene.lighting is not None and scene.lighting.two_side
    front = prims.front[index]
    if lines:
        v = prims.vertices[index].astype(np.float64) / float(1 << bits)
        length = np.maximum(np.sqrt(((v[:, 1] - v[:, 0]) ** 2).sum(axis=1)), 1e-9)
        ends = [_side(front, two_side, table[index, k])[:, 8:12] for k in (0, 1)] if not inputs_stage else None
        if ends is None:  # per-fragment lighting on a line: the lit colour at both ends
            lit = [_side(front, two_side, _lit_table(scene.lighting, table[index, k], two_side, True))[:, 8:12]
                   for k in (0, 1)]
            ends = lit
        return 2.0 * np.abs(ends[1] - ends[0]) / length[:, None]
    total = np.zeros_like(nominal)
    if not inputs_stage:  # the nominal colours only, in the compiled kernel
        from . import interpolation_kernels  # numba: imported on first use, not with the package
        nominal_table = np.ascontiguousarray(table[..., NOMINAL_COLUMNS])
        back = _shows_back(front, two_side)
        x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
        for step in ((1.0, 0.0), (0.0, 1.0)):
            interpolation_kernels.shifted_difference(prims.vertices, float(1 << bits), prims.inv_w, nominal_table,
                                                     np.asarray(index, np.int64), x, y, back,
                                                     np.ascontiguousarray(nominal), *step, total)
        return total
    v = prims.vertices[index].astype(np.float64) / float(1 << bits)
    centre = xy + 0.5
    for step in ((1.0, 0.0), (0.0, 1.0)):
        w = _barycentric(v, centre + np.asarray(step))
        shifted = _side(front, two_side, _lit_table(scene.lighting, _interpolate(prims, table, index, w),
                                                    two_side, True))[:, 8:12]
        total += np.abs(np.nan_to_num(shifted - nominal))
    return total


def _widen(f: _Fragments, position_px: float, size: int) -> tuple[np.ndarray, np.ndarray, TermParts]:
    """Fragment intervals in RGBA8 (lo, hi) and what each term adds to their width."""
    from . import interpolation_kernels  # numba: imported on first use, not with the package
    # one layout for every caller (the values are views of the tables or fresh arrays): numba compiles, and caches,
    # a kernel per array layout, and python -m glconform.compile fills the cache with one
    lo, hi, nominal, gradient = (np.require(a, np.float64, ("C", "W")) for a in (f.lo, f.hi, f.nominal, f.gradient))
    lo8, hi8 = interpolation_kernels.widened_rgba8(lo, hi, nominal, gradient, float(position_px), int(size),
                                                   BARYCENTRIC_ERROR, VERTEX_FIXED_POINT / 255.0)
    return lo8, hi8, TermParts(f, float(position_px), int(size))


def _grown(ids: np.ndarray, width: int, height: int) -> np.ndarray:
    """The sorted pixel ids of `ids` and their 4-neighbours inside the viewport."""
    x, y = ids % width, ids // width
    out = [ids]
    for dx, dy in _STEPS:
        ok = (x + dx >= 0) & (x + dx < width) & (y + dy >= 0) & (y + dy < height)
        out.append(ids[ok] + dy * width + dx)
    return unique(np.concatenate(out))


_STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def _edge_union(ids: np.ndarray, on_edge: np.ndarray, need: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                covered: np.ndarray, W: int, H: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A pixel centre within the position uncertainty of a triangle edge (a tie included; on_edge, rows of ids) may
    belong to the triangle on either side (each implementation snaps the edge to its own grid and picks its own tie
    rule): its bound also holds its covered 4-neighbours' bounds, which show the colour across the edge (flat
    shading, a silhouette), and such a pixel that no reference fragment covers gets theirs as well as the clear
    colour. lo, hi, covered: rows of the sorted pixel ids `need` (ids, and the 4-neighbours of those on an edge);
    returns the rows of ids."""
    at = np.searchsorted(need, ids)
    out_lo, out_hi, out_cov = lo[at], hi[at], covered[at]
    rows = np.flatnonzero(on_edge)
    edge_ids = ids[rows]
    x, y = edge_ids % W, edge_ids // W
    edge_lo, edge_hi, edge_cov = out_lo[rows], out_hi[rows], out_cov[rows]
    # uncovered pixels start from the clear colour (the backend may leave them uncovered too)
    for dx, dy in _STEPS:
        inside = (x + dx >= 0) & (x + dx < W) & (y + dy >= 0) & (y + dy < H)
        src = np.searchsorted(need, np.where(inside, edge_ids + dy * W + dx, edge_ids))
        take = inside & covered[src]
        edge_lo = np.where(take[:, None], np.minimum(edge_lo, lo[src]), edge_lo)
        edge_hi = np.where(take[:, None], np.maximum(edge_hi, hi[src]), edge_hi)
        edge_cov |= take
    out_lo[rows], out_hi[rows], out_cov[rows] = edge_lo, edge_hi, edge_cov
    return out_lo, out_hi, out_cov


def position_uncertainty(backend_bits: int | None, reference_bits: int) -> float:
    """Pixels per axis a vertex may sit apart in the backend and the reference: the backend snaps to its grid by
    rounding or truncation (up to one step; None: no snapping), the reference rounds (half a step)."""
    backend = 0.0 if backend_bits is None else 2.0 ** -backend_bits
    return backend + 2.0 ** -(reference_bits + 1)


def pixel_bounds(scene: Scene, reference_bits: int, backend_bits: int | None,
                 allowance: np.ndarray | None = None, ids: np.ndarray | None = None,
                 raster: TriangleRaster | None = None, primitives: tuple | None = None,
                 line_raster: LineRaster | None = None) -> PixelBounds:
    """The acceptable RGBA8 interval of every pixel of the scene (see the module docstring), or with `ids` (sorted
    flat pixel ids) of those pixels only: rows of lo, hi and covered follow ids. A pixel's bound depends on its own
    fragments and its 4-neighbours' only, so only the fragments there are evaluated.

    backend_bits: the subpixel precision the backend snaps to (None: it does not snap); allowance: (N,) extra LSB
    per side granted to line pixels (the line-gradient allowance of compare.lines); raster: the comparison's
    triangle fragments, when they are these triangles'; primitives: window_primitives(scene, reference_bits),
    when the caller has them; line_raster: the comparison's line fragments, used when its lines are these."""
    W, H = scene.width, scene.height
    ids = np.arange(W * H) if ids is None else np.asarray(ids, np.int64)
    line_gradient = np.floor(allowance) if allowance is not None and np.any(allowance > 0) else None
    if not len(ids):  # no pixel asked: no fragment to evaluate
        none = np.zeros((0, 4), np.int64)
        return PixelBounds(none, none.copy(), np.zeros(0, bool), np.zeros(0, np.int64), np.zeros(0, np.int64), [],
                           line_gradient=line_gradient)
    model = _model_scene(scene)
    lines, tris, layout = primitives if primitives is not None and model is scene else \
        window_primitives(model, reference_bits)
    union = len(tris.order) > 0 and scene.blend == "none"
    if union:  # only a pixel on an edge takes its neighbours' bounds (_edge_union), so only theirs are evaluated
        w = tris.window[:, :, :2]
        on_edge = near_any(ids, w[:, [0, 1, 2]].reshape(-1, 2), w[:, [1, 2, 0]].reshape(-1, 2),
                           position_uncertainty(backend_bits, reference_bits) * np.sqrt(2.0), W, H)
        need = unique(np.concatenate([ids, _grown(ids[on_edge], W, H)]))
    else:
        need = ids
    wanted = np.zeros(W * H, bool)
    wanted[need] = True
    if raster is None or not raster.holds(tris.vertices, reference_bits):
        raster = TriangleRaster(tris.vertices, reference_bits, W, H)
    if line_raster is None or line_raster.lines is not lines:
        line_raster = LineRaster(scene, lines, reference_bits)
    sets = _fragment_sets(scene, lines, tris, layout, raster, line_raster, backend_bits, need, wanted)
    clear = np.floor(np.clip(np.asarray(scene.clear_color, np.float64), 0, 1) * 255 + 0.5).astype(np.int64)
    lo = np.broadcast_to(clear, (len(need), 4)).copy()
    hi = lo.copy()
    covered = np.zeros(len(need), bool)
    line_parts = sets.pop(None, [])
    first = None
    for rule in (TIE_RULES if sets else (None,)):
        parts = sets.get(rule, []) + line_parts
        if not parts:
            continue
        cat = {name: np.concatenate([getattr(p[0], name) for p in parts]) for name in ("pixel", "depth", "order")}
        row = np.searchsorted(need, cat["pixel"])  # compose over the asked pixels only: it acts per pixel
        images = [compose(len(need), 1, scene.clear_color, row, cat["depth"], np.concatenate([p[j] for p in parts]),
                          cat["order"], scene.blend, scene.depth_test, scene.depth_func,
                          scene.clear_depth).reshape(-1, 4).astype(np.int64)
                  for j in (1, 2)]
        here = np.bincount(row, minlength=len(need)) > 0
        lo = np.where((here & ~covered)[:, None], images[0], np.where(here[:, None], np.minimum(lo, images[0]), lo))
        hi = np.where((here & ~covered)[:, None], images[1], np.where(here[:, None], np.maximum(hi, images[1]), hi))
        covered |= here
        if first is None:
            first = (cat["pixel"], cat["order"], [p[3] for p in parts])
    if first is None:
        first = (np.zeros(0, np.int64), np.zeros(0, np.int64), [])
    if union:
        lo, hi, covered = _edge_union(ids, on_edge, need, lo, hi, covered, W, H)
    if line_gradient is not None:
        lo = np.clip(lo - line_gradient[ids][:, None].astype(np.int64), 0, 255)
        hi = np.clip(hi + line_gradient[ids][:, None].astype(np.int64), 0, 255)
    return PixelBounds(lo, hi, covered, *first, line_gradient=line_gradient)


def _fragment_sets(scene: Scene, lines: Primitives, tris: Primitives, layout, raster: TriangleRaster,
                   line_raster: LineRaster, backend_bits: int | None, need: np.ndarray, wanted: np.ndarray) -> dict:
    """Per tie rule (None for lines) the reference's fragments at the wanted pixels (sorted ids `need`, and as
    an (N,) bool mask) with their intervals: [(fragments, lo8, hi8, terms)]."""
    W, H = scene.width, scene.height
    reference_bits = raster.bits
    # the triangles that may cover a wanted pixel: their bounding boxes hold it (snapping moves less than a pixel)
    w = tris.window[:, :, :2]
    near = boxes_holding(need, w.min(axis=1) - 1.0, w.max(axis=1) + 1.0, W, H) if len(tris.order) else None
    position = position_uncertainty(backend_bits, reference_bits)
    lit_vertex = scene.lighting is not None and layout.stage == "fragment" and scene.lighting.stage != "fragment"
    sets: dict = {}
    for kind, prims in (("lines", lines), ("tris", tris)):
        if len(prims.order) == 0:
            continue
        if scene.lighting is None:
            table, flat = _colour_table(prims.attributes), _colour_table(prims.flat)
        elif lit_vertex or scene.shade_model == "flat":
            two = scene.lighting.two_side
            table = _memoized_lit_table(scene.lighting, prims.attributes, two)
            flat = _memoized_lit_table(scene.lighting, prims.flat, two)
        else:
            table, flat = prims.attributes, prims.flat  # per-fragment lighting: the inputs themselves
        # ties: with blending every tie rule's fragments (sums differ); otherwise one rule, and the edge union
        # lets pixels on an edge take the triangle across it
        rules = (TIE_RULES if scene.blend != "none" else TIE_RULES[:1]) if kind == "tris" else (None,)
        for rule in rules:
            if kind == "tris":
                index, xy, weights = raster.fragments(near, rule, need)
                index = near[index]
            else:
                index, xy = line_raster.fragments()
                inside, pid = line_raster.pixel_ids()
                keep = np.flatnonzero(inside & wanted[pid])
                index, xy, weights = line_fragment_weights(scene, prims, reference_bits, index[keep], xy[keep])
            if len(index):
                f = _fragment_values(scene, prims, table, flat, index, xy, weights, reference_bits, kind == "lines")
                sets.setdefault(rule, []).append((f, *_widen(f, position, W + H)))
    return sets


def vertex_rgba8(bound: Interval) -> tuple[np.ndarray, np.ndarray]:
    """The RGBA8 values a lit vertex colour may be written as (a one-pixel flat-shaded probe): its float32 interval,
    +-1/2 LSB of vertex fixed point (2.14.9), then truncated or rounded."""
    fixed = VERTEX_FIXED_POINT / 255.0
    lo = np.clip(bound.lo - fixed, 0.0, 1.0)
    hi = np.clip(bound.hi + fixed, 0.0, 1.0)
    return np.floor(lo * 255.0).astype(np.int64), np.floor(hi * 255.0 + 0.5).astype(np.int64)
