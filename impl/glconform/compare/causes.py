"""Causes: name the GL mistake whose rendering explains a backend's failing pixels.

When a comparison has failing pixels (or colour differences that an allowed deviation was credited with), the
reference is re-rendered under each plausible GL mistake the scene can show, and the backend's image is compared
with each such rendering under the same gates. The alternative that explains (nearly) all of those pixels where it
changes the reference, without breaking pixels the reference already matched, names the cause: its category replaces
theirs and a finding says what the backend appears to do; failing pixels it does not touch keep their categories.
As the fill-convention probe does for tie rules, the alternatives are the reference itself with one rule changed,
mostly as a transformed scene (another depth function, blending off, vertex colours moved to the first vertex,
w = 1), else through a render option (window-linear interpolation, t from a line's other end).

Only alternatives whose rendering differs from the reference are candidates, and they are rendered only when there
is something to explain.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Iterator

import numpy as np

from ..objectmemo import ObjectMemo
from ..reference import render
from ..reference.triangles import TIE_RULES
from ..scene import Draw, Scene
from ..scene.model import LINE_MODES
from .pixels import PixelFacts, category_mask, packed_rgba8, rgba8_difference
from .verdict import CATEGORY_INDEX, Finding, Tolerance

# An alternative explains the pixels to explain where it changes the reference when it accounts for at least this
# share of them there, and breaks (fails where the reference matched) at most the complement's share as many others.
EXPLAINED_FRACTION = 0.95
MAX_FINDING_PIXELS = 1000

# glDepthFunc mistakes, most plausible first: the scene's function with equality flipped, then reversed
_EQUALITY_FLIP = {"less": "lequal", "lequal": "less", "greater": "gequal", "gequal": "greater",
                  "equal": "notequal", "notequal": "equal", "never": "always", "always": "never"}
_REVERSED = {"less": "greater", "lequal": "gequal", "greater": "less", "gequal": "lequal"}
_DEPTH_ORDER = ("less", "lequal", "greater", "gequal", "equal", "notequal", "always", "never")


@dataclass(frozen=True)
class Alternative:
    """One GL mistake: the scene as the mistaken implementation would draw it (and a render option)."""

    category: str
    rule: str      # a short name for the mistake, e.g. "GL_LEQUAL"
    appears: str   # what the backend appears to do, said to a driver engineer
    scene: Scene
    interpolation: str = "perspective"


@dataclass
class Cause:
    """The alternative that explains the pixels, and the pixels it explains (flat pixel ids y * W + x)."""

    category: str
    mask: np.ndarray  # (N,) bool
    finding: Finding
    note: str         # for the verdict message


def _gl(func: str) -> str:
    return "GL_" + func.upper()


def _depth_alternatives(scene: Scene) -> Iterator[Alternative]:
    cat, used = "depth test", scene.depth_func
    if not scene.depth_test:
        return
    flip = _EQUALITY_FLIP[used]
    order = [flip, "disabled"] + ([_REVERSED[used]] if used in _REVERSED else [])
    order += [f for f in _DEPTH_ORDER if f not in order and f != used]
    for func in order:
        if func == "disabled":
            yield Alternative(cat, "depth test off", f"depth test ignored: every fragment passes (GL_DEPTH_TEST "
                              f"disabled or GL_ALWAYS), the scene uses {_gl(used)}", replace(scene, depth_test=False))
            continue
        if func == flip and used in _REVERSED:
            what = "equal depths pass" if func in ("lequal", "gequal") else "equal depths fail"
        elif func == _REVERSED.get(used):
            what = "depth comparison reversed"
        else:
            what = "wrong depth function"
        yield Alternative(cat, _gl(func), f"{what}: looks like {_gl(func)}, the scene uses {_gl(used)}",
                          replace(scene, depth_func=func))
    if scene.clear_depth != 1.0:
        yield Alternative(cat, "glClearDepth ignored", f"the depth buffer looks cleared to 1, not to "
                          f"{scene.clear_depth:g} (glClearDepth ignored)", replace(scene, clear_depth=1.0))


def _first_vertex_triangles(draw: Draw) -> Draw:
    """The draw's triangles as separate triangles, each rotated cyclically (same edges, same orientation, so the
    same fragments) so that its first vertex by GL 4.6 Table 13.2's first-vertex convention comes last, where the
    reference takes the flat colour: independent triangles 3i, strips i, fans i+1."""
    n = len(draw.positions)
    k = np.arange(max(n - 2, 0))
    if draw.mode == "triangles":
        i = np.arange(n // 3) * 3
        idx = np.stack([i + 1, i + 2, i], axis=1)
    elif draw.mode == "triangle_strip":
        # GL assembles odd strip triangles as (k+1, k, k+2) to keep the orientation; rotate that triple
        odd = k % 2 == 1
        idx = np.stack([np.where(odd, k + 2, k + 1), np.where(odd, k + 1, k + 2), k], axis=1)
    else:  # triangle_fan: (0, k+1, k+2)
        idx = np.stack([k + 2, np.zeros_like(k), k + 1], axis=1)
    flat = idx.reshape(-1).tolist()

    def pick(values):
        return None if values is None else tuple(values[j] for j in flat)
    return Draw(mode="triangles", positions=pick(draw.positions), colors=pick(draw.colors),
                normals=pick(draw.normals))


def _first_vertex_lines(draw: Draw) -> Draw:
    """Each segment's colour and normal moved to its last vertex from its first (lines 2i, strips i, loops i):
    the same segments, drawn in the same direction. Exact without lighting; lit segments are lit at the other end's
    position (exact for directional lights and a non-local viewer)."""
    n = len(draw.positions)
    src = np.arange(n)
    if draw.mode == "lines":
        src[1::2] = np.arange(0, n - 1, 2)
    else:  # line_strip and line_loop: segment i ends at vertex i+1 (the loop's last segment at vertex 0)
        src = np.roll(np.arange(n), 1)
        if draw.mode == "line_strip":
            src[0] = 0
    order = src.tolist()

    def pick(values):
        return None if values is None else tuple(values[j] for j in order)
    return replace(draw, colors=pick(draw.colors), normals=pick(draw.normals))


def _provoking_alternatives(scene: Scene) -> Iterator[Alternative]:
    if scene.shade_model != "flat":
        return
    draws = tuple(_first_vertex_lines(d) if d.mode in LINE_MODES else _first_vertex_triangles(d)
                  for d in scene.draws)
    yield Alternative("provoking vertex", "first vertex", "flat colour from the first vertex: the provoking vertex "
                      "is the first, GL uses the last (GL 4.6 section 14.6, Table 13.2)", replace(scene, draws=draws))


def _blend_alternatives(scene: Scene) -> Iterator[Alternative]:
    if scene.blend == "additive":
        yield Alternative("blending", "blending off", "blending ignored: drawn opaque where the scene adds "
                          "(glBlendFunc(GL_ONE, GL_ONE))", replace(scene, blend="none"))


def _unit_w(scene: Scene) -> bool:
    """Whether every vertex has object w = 1."""
    found = _renderings.get(scene, "unit w")
    if found is None:
        found = all(np.all(np.asarray(d.positions, dtype=np.float64).reshape(-1, 4)[:, 3] == 1.0)
                    for d in scene.draws)
        _renderings.put(scene, "unit w", found)
    return found


def _w_varies(scene: Scene) -> bool:
    """Whether clip w can differ between vertices (else window-linear interpolation is perspective-correct)."""
    last = (np.asarray(scene.projection) @ np.asarray(scene.modelview))[3]
    return not np.array_equal(last, [0.0, 0.0, 0.0, 1.0]) or not _unit_w(scene)


def _interpolation_alternatives(scene: Scene) -> Iterator[Alternative]:
    if scene.shade_model != "smooth":
        return
    if _w_varies(scene):
        yield Alternative("interpolation", "window-linear", "colours interpolated linearly in window space, not "
                          "perspective-correct (GL 4.6 section 14.6.1, eq. 14.9)", scene, "window-linear")
    if any(d.mode in LINE_MODES for d in scene.draws):
        yield Alternative("interpolation", "line t reversed", "line colour from the wrong end: t runs from the "
                          "second vertex, GL measures it from the first (GL 4.6 section 14.5.1, eq. 14.5)",
                          scene, "lines-reversed")


def _w_alternatives(scene: Scene) -> Iterator[Alternative]:
    if _unit_w(scene):
        return
    draws = tuple(replace(d, positions=tuple((x, y, z, 1.0) for x, y, z, _ in d.positions)) for d in scene.draws)
    yield Alternative("w ignored", "w = 1", "object w ignored: drawn as if every vertex had w = 1",
                      replace(scene, draws=draws))


def alternatives(scene: Scene) -> list[Alternative]:
    """The GL mistakes this scene can show, most plausible first (on equal evidence the first is named)."""
    out: list[Alternative] = []
    for make in (_depth_alternatives, _provoking_alternatives, _blend_alternatives, _interpolation_alternatives,
                 _w_alternatives):
        out += list(make(scene))
    return out


# a scene's renderings under each tie rule and GL mistake (and what decides its alternatives), kept per process while
# the scene lives: every failing backend's comparison of a scene asks for the same ones
RENDER_MEMO_BYTES = 64 << 20
_renderings = ObjectMemo(RENDER_MEMO_BYTES)


def _rendering(scene: Scene, bits: int, rule: str, alt: Alternative | None = None) -> np.ndarray:
    """render(scene at `bits` with tie rule `rule`, or, with `alt`, the alternative's scene and interpolation)
    (read-only)."""
    key = (bits, rule) + ((alt.category, alt.rule) if alt is not None else ())
    image = _renderings.get(scene, key)
    if image is None:
        image = render(scene, bits, rule) if alt is None else render(alt.scene, bits, rule,
                                                                     interpolation=alt.interpolation)
        image.setflags(write=False)
        _renderings.put(scene, key, image, image.nbytes)
    return image


def _reproduce(scene: Scene, expected: np.ndarray, bits: int) -> tuple[str, np.ndarray]:
    """The tie rule whose reference rendering is the expected image, with that rendering (top-left and its own
    rendering when none is: alternatives are then applied as changes to the expected image)."""
    first = None
    for rule in TIE_RULES:
        image = _rendering(scene, bits, rule)
        if np.array_equal(image, expected):
            return rule, image
        first = (rule, image) if first is None else first
    return first


def _grow(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool grown by one pixel in the 8 directions."""
    h, w = mask.shape
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out |= padded[dy:dy + h, dx:dx + w]
    return out


def _rgba(v) -> str:
    return "(" + ",".join(str(int(c)) for c in v) + ")"


Judge = Callable[..., object]  # compare() itself: (scene, expected, actual, tolerance, bits, ref bits, ...)


@dataclass
class _Case:
    """What one comparison asks the alternatives to explain, and how to judge them."""

    expected: np.ndarray
    actual: np.ndarray
    failing: np.ndarray   # (N,) bool, pixels in failing categories
    credited: np.ndarray  # (N,) bool, allowed-deviation pixels whose colours differ beyond the gate
    failing_ids: list[int]
    allowed_ids: list[int]
    tolerance: Tolerance
    subpixel_bits: int
    reference_bits: int
    judge: Judge
    limit: np.ndarray     # (N,) the magnitude gate per pixel (with the line-gradient allowance)

    @property
    def target(self) -> np.ndarray:
        return self.failing | self.credited


def _evidence(case: _Case, alt: Alternative, image: np.ndarray, base: np.ndarray) -> tuple[int, np.ndarray] | None:
    """(score, pixels explained) when the alternative explains the case, else None."""
    H, W = image.shape[:2]
    # per pixel, only where the alternative changes the reference (the candidate is the expected image elsewhere)
    image4, expected4 = image.reshape(-1, 4), case.expected.reshape(-1, 4)
    changed = packed_rgba8(image4) != packed_rgba8(base.reshape(-1, 4))
    at = np.flatnonzero(changed)
    # evidence only where the mistake changes the reference by more than the gates could blur; the mistake
    # answers for the pixels it changes (and their edges): failing pixels elsewhere keep their categories, so a
    # second defect (edge walking's coverage beside its affine colours) stays visible
    distinct = np.zeros(H * W, bool)
    distinct[at] = rgba8_difference(image4[at], expected4[at]) > case.tolerance.shading_lsb
    zone = _grow(distinct.reshape(H, W)).reshape(-1) & case.target
    # the full comparison is the costly step: skip it where the alternative's colours do not even come near the
    # backend's on most of the pixels it should explain (a pixel explained as an allowed deviation is rare)
    z = np.flatnonzero(zone)
    colours = np.where(changed[z, None], image4[z], expected4[z])
    near = rgba8_difference(colours, case.actual.reshape(-1, 4)[z]) <= case.limit[z]
    if not len(z) or near.sum() < 0.5 * len(z):
        return None
    candidate = case.expected.copy()
    candidate.reshape(-1, 4)[at] = image4[at]
    inner = case.judge(alt.scene, candidate, case.actual, case.tolerance, case.subpixel_bits, case.reference_bits,
                       flip="never", causes=False)
    icats = inner.category_map.reshape(-1)
    ok = icats == CATEGORY_INDEX["match"]
    allowed = category_mask(icats, case.allowed_ids)
    # a credited pixel counts only when it matches with no deviation around it: a line moved by an allowed step
    # off a crossing also leaves the crossing with one fragment, and then its neighbours differ
    clean = ~_grow((~ok).reshape(H, W)).reshape(-1)
    explained = ((case.failing & (ok | allowed)) | (case.credited & ok & clean)) & distinct
    broken = category_mask(icats, case.failing_ids) & ~case.target
    explained &= zone
    n_zone, n_explained, n_broken = int(zone.sum()), int(explained.sum()), int(broken.sum())
    if not n_zone or n_explained < EXPLAINED_FRACTION * n_zone or n_broken > (1 - EXPLAINED_FRACTION) * n_zone:
        return None
    return n_explained - n_broken, explained


def _cause(alt: Alternative, explained: np.ndarray, equivalent: list[str], facts: PixelFacts,
           n_target: int) -> Cause:
    p = np.flatnonzero(explained)
    worst = int(p[np.argmax(facts.diff[p])])
    x, y = worst % facts.width, worst // facts.width
    message = (f"{alt.category}: {alt.appears}; e.g. ({x}, {y}) reads {_rgba(facts.actual[worst])}, GL gives "
               f"{_rgba(facts.expected[worst])}")
    if equivalent:
        message += f" ({', '.join(equivalent)} would give the same pixels here)"
    message += f"; explains {len(p)} of {n_target} px"
    finding = Finding(alt.category, alt.rule, message,
                      tuple((int(q % facts.width), int(q // facts.width)) for q in p[:MAX_FINDING_PIXELS]))
    return Cause(alt.category, explained, finding, message)


def explain_causes(scene: Scene, expected: np.ndarray, actual: np.ndarray, facts: PixelFacts, cats: np.ndarray,
                   allowance: np.ndarray, tolerance: Tolerance, subpixel_bits: int, reference_bits: int, judge: Judge,
                   failing_categories: tuple[str, ...], allowed_categories: tuple[str, ...]) -> Cause | None:
    """The cause whose alternative rendering explains the pixels to explain, or None.

    Pixels to explain, where the comparison fails: those in failing categories, and those an allowed deviation was
    credited with although both images cover them and their colours differ beyond the magnitude gate. A comparison
    without failing pixels has nothing to explain: an image the rules accept (a crossing of additive lines read as
    one fragment at a segment's end is rule 2's allowance) is never failed for a cause.
    judge: the comparator, called with causes=False on the alternative rendering; failing_categories and
    allowed_categories: its categories that fail a scene and those that are allowed deviations."""
    failing_ids = [CATEGORY_INDEX[c] for c in failing_categories]
    allowed_ids = [CATEGORY_INDEX[c] for c in allowed_categories]
    failing = category_mask(cats, failing_ids)
    if not failing.any():  # a cause names why a scene fails; it never fails an image the rules accept
        return None
    limit = tolerance.shading_lsb + np.floor(allowance)
    credited = category_mask(cats, allowed_ids) & facts.covered_e & facts.covered_a & (facts.diff > limit)
    case = _Case(expected, actual, failing, credited, failing_ids, allowed_ids, tolerance, subpixel_bits,
                 reference_bits, judge, limit)
    candidates = alternatives(scene)
    if not candidates:  # nothing this scene could show: no rendering at all
        return None
    rule, base = _reproduce(scene, expected, reference_bits)
    best, seen = None, []
    for alt in candidates:
        image = _rendering(scene, reference_bits, rule, alt)
        if np.array_equal(image, base):
            continue  # the mistake does not show in this scene
        same = next((s for s in seen if np.array_equal(s[1], image)), None)
        if same is not None:
            same[2].append(alt.rule)  # another mistake with the same pixels: named beside the first
            continue
        seen.append((alt, image, []))
        found = _evidence(case, alt, image, base)
        if found is not None and (best is None or found[0] > best[0]):
            best = (found[0], alt, found[1], seen[-1][2])
    if best is None:
        return None
    _, alt, explained, equivalent = best
    return _cause(alt, explained, equivalent, facts, int(case.target.sum()))
