"""The comparator: (scene, expected image, actual image, tolerance) -> verdict and per-pixel category map.

A pure function: it never renders. It reads the scene's geometry (the reference vertex pipeline's window-space
primitives, diamond-exit fragments) to know which rule a differing pixel involves.

Dispatch: line pixels go to the line rules (compare.lines), triangle pixels to the coverage classifier
(compare.coverage); in a scene with both, pixels inside the reference's triangle footprint (grown by one pixel)
are triangle pixels and the rest line pixels. What neither claims, covered in both images, meets the shading gates
(compare.shading).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from ..reference.geometry import window_primitives
from ..scene import Scene
from . import shading
from .causes import explain_causes
from .coverage import classify_triangles, triangle_edges
from .lines import classify_lines
from .pixels import (LineRaster, PixelFacts, TriangleRaster, category_mask, channel_max, pixel_facts,
                     reference_coverage)
from .proximity import near_any
from .tolerance import default_tolerance, tie_band
from .verdict import (CATEGORIES, CATEGORY_INDEX, CAUSE_CATEGORIES, FAIL, PASS, PASS_ALLOWED, Finding, PixelReport,
                      Tolerance, Verdict)

INTERIOR_MARGIN_PX = 1.0  # tolerance.interior_only: shading is not judged this close to an edge
# categories that fail a scene (coverage and shading beyond their count gates)
FAILING = ("diamond-exit: violation", "gap", "double hit", "coverage", "shading") + CAUSE_CATEGORIES
ALLOWED = ("diamond-exit: allowed", "edge ownership")
# when the FLIP statistic (stats["flip_mean"], never part of a verdict; the slowest step) is computed:
# "failing" (runs' default) only for failing verdicts, where it helps triage; "always"; "never"
FLIP_POLICIES = ("failing", "always", "never")


@dataclass
class Comparison:
    verdict: Verdict
    category_map: np.ndarray  # (H, W) uint8 indices into CATEGORIES, row 0 at the bottom
    difference: np.ndarray    # (H, W) uint8 max per-channel absolute difference


def _rgba(v) -> tuple[int, int, int, int]:
    return tuple(int(c) for c in v)  # type: ignore[return-value]


def _tuple(v) -> str:
    return "(" + ",".join(str(int(c)) for c in v) + ")"


def _bad_input(scene: Scene, expected, actual, tolerance: Tolerance) -> Comparison | None:
    """Size, shape or dtype problems: a failure that says what is wrong, never a pass."""
    want = (scene.height, scene.width, 4)
    problems = []
    for label, img in (("expected", expected), ("actual", actual)):
        if not isinstance(img, np.ndarray):
            problems.append(f"{label} image is {type(img).__name__}, not a numpy array")
        elif img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 4:
            problems.append(f"{label} image is {img.dtype} {img.shape}; expected uint8 (height, width, 4)")
        elif img.shape != want:
            problems.append(f"{label} image is {img.shape[1]}x{img.shape[0]}; the scene is "
                            f"{scene.width}x{scene.height}")
    if not problems:
        return None
    message = "fail: size mismatch: " + "; ".join(problems)
    cmap = np.full((scene.height, scene.width), CATEGORY_INDEX["coverage"], np.uint8)
    return Comparison(Verdict(FAIL, message, {"coverage": int(cmap.size)}, None, tolerance,
                              [Finding("coverage", "size", message)], {}),
                      cmap, np.full((scene.height, scene.width), 255, np.uint8))


def _flip_policy(flip: str | bool) -> str:
    if flip is True or flip is False:  # the former bool argument
        return "always" if flip else "never"
    if flip not in FLIP_POLICIES:
        raise ValueError(f"flip={flip!r}: expected one of {', '.join(FLIP_POLICIES)}")
    return flip


def _identical_flip(stats: dict, flip: str) -> None:
    """Identical images: FLIP is 0 without computing it."""
    if flip == "never":
        stats["flip_computed"] = 0.0
    elif shading.flip_available():
        stats["flip_mean"] = 0.0


def _flip_stat(stats: dict, flip: str, verdict: str, expected, actual, diff2d) -> None:
    """stats["flip_mean"] by the policy, once the verdict is known; else stats["flip_computed"] = 0 (stats are
    numbers: the policy, or an OpenImageIO without FLIP_diff, is the reason)."""
    value = None
    if flip == "always" or (flip == "failing" and verdict == FAIL):
        value = shading.flip_mean(expected, actual, diff2d)
    if value is None:
        stats["flip_computed"] = 0.0
    else:
        stats["flip_mean"] = value


def _worst(facts: PixelFacts, cats: np.ndarray, failing: list[str], differing: np.ndarray) -> PixelReport | None:
    """The pixel with the largest difference among those that failed the scene (else among all differing
    pixels, differing: their sorted flat ids); ties go to the first in row order from the bottom row (np.argmax on
    the (H, W) difference)."""
    diff = facts.diff
    ids = differing  # the pool among the differing pixels: the same first largest, fewer pixels
    if not len(ids):
        return None
    if failing:
        wanted = [CATEGORY_INDEX[c] for c in failing]
        in_pool = category_mask(cats[ids], wanted)
        if in_pool.any():
            ids = ids[in_pool]
        elif (pool := category_mask(cats, wanted)).any():  # failing only where the images agree: the first
            ids = np.flatnonzero(pool)[:1]
    p = int(ids[np.argmax(diff[ids])])
    return PixelReport(x=p % facts.width, y=p // facts.width, expected=_rgba(facts.expected[p]),
                       actual=_rgba(facts.actual[p]), difference=int(diff[p]), category=CATEGORIES[int(cats[p])])


def _message(verdict: str, counts: dict[str, int], rules: list[str], worst: PixelReport | None,
             tolerance: Tolerance, notes: list[str], stats: dict, bound: dict | None = None) -> str:
    parts = []
    for name in CATEGORIES[1:]:
        n = counts.get(name, 0)
        if not n:
            continue
        label = name
        if name == "diamond-exit: violation" and rules:
            label += f" ({', '.join(rules)})" if len(rules) == 1 else f" (rules {', '.join(r[5:] for r in rules)})"
        text = f"{label} {n} px"
        if name == "shading" and n <= tolerance.shading_count:
            text += f" (within the count gate of {tolerance.shading_count})"
        if name == "coverage" and n <= tolerance.coverage_count:
            text += f" (within the count gate of {tolerance.coverage_count})"
        parts.append(text)
    if worst is None:
        body = "identical"
    elif not parts:
        body = f"within tolerance (max difference {worst.difference} on {int(stats.get('differing_pixels', 0))} px" \
               + (f"; at the worst, {shading.bound_text(bound, tolerance)}" if bound else "") + ")"
    else:
        body = ", ".join(parts)
    if worst is not None:
        body += (f"; worst ({worst.x}, {worst.y}) expected {_tuple(worst.expected)} actual {_tuple(worst.actual)} "
                 f"diff {worst.difference}")
        if worst.category == "shading":
            body += f": {shading.bound_text(bound, tolerance)}"
        else:
            body += " (within tolerance)" if worst.category == "match" else f" ({worst.category})"
    if not tolerance.line_deviations and counts.get("diamond-exit: allowed"):
        body += " (this tolerance does not accept the allowed line deviations)"
    for note in notes:
        body += f" [{note}]"
    return f"{verdict}: {body}"


def compare(scene: Scene, expected: np.ndarray, actual: np.ndarray, tolerance: Tolerance | None = None,
            subpixel_bits: int = 8, reference_bits: int | None = None, flip: str | bool = "failing",
            causes: bool = True, alpha_bits: int = 8) -> Comparison:
    """Compare a backend's image with the expected (reference) image of the same scene.

    subpixel_bits: the backend's GL_SUBPIXEL_BITS (for the tie band); reference_bits: the bits the expected image
    was rendered with (default: the same, as runs render the reference at the backend's bits). tolerance: None
    means default_tolerance(scene). flip: when to compute the FLIP statistic, one of FLIP_POLICIES (True means
    "always", False "never"); where it is not computed stats["flip_computed"] is 0 and flip_mean absent.
    causes: name the GL mistake that explains failing pixels (compare.causes; it re-renders the reference).
    alpha_bits: the backend's destination alpha bits; with 0 its alpha is not compared."""
    tolerance = default_tolerance(scene) if tolerance is None else tolerance
    flip = _flip_policy(flip)
    reference_bits = subpixel_bits if reference_bits is None else reference_bits
    bad = _bad_input(scene, expected, actual, tolerance)
    if bad is not None:
        return bad
    band = tie_band(tolerance, subpixel_bits, reference_bits)
    tolerance = dataclasses.replace(tolerance, tie_band_px=band)  # the verdict records the band actually used
    W, H = scene.width, scene.height
    if np.array_equal(expected, actual):  # most results of a conforming implementation: no per-pixel work
        stats = {"mean_error": 0.0, "max_error": 0.0, "mse": 0.0, "differing_pixels": 0.0,
                 "subpixel_bits": float(subpixel_bits), "reference_bits": float(reference_bits)}
        _identical_flip(stats, flip)
        return Comparison(Verdict(PASS, "pass: identical", {}, None, tolerance, [], stats),
                          np.zeros((H, W), np.uint8), np.zeros((H, W), np.uint8))
    facts = pixel_facts(scene, expected, actual, alpha_bits=alpha_bits)
    cats = np.zeros(W * H, np.uint8)
    differing = np.flatnonzero(facts.diff > 0)
    # with alpha compared, a pixel differs in the difference exactly where its RGBA8 values differ
    stats = shading.statistics(expected, actual, facts.diff, differing if facts.alpha_compared else None)
    stats["subpixel_bits"] = float(subpixel_bits)
    stats["reference_bits"] = float(reference_bits)
    diff2d = facts.diff.reshape(H, W).astype(np.uint8)
    if not len(differing):
        _identical_flip(stats, flip)
        return Comparison(Verdict(PASS, "pass: identical", {}, None, tolerance, [], stats),
                          cats.reshape(H, W), diff2d)

    lines, tris, layout = window_primitives(scene, reference_bits)
    has_lines, has_tris = len(lines.order) > 0, len(tris.order) > 0
    raster = TriangleRaster(tris.vertices, reference_bits, W, H)  # the triangles' fragments, rasterized once
    line_raster = LineRaster(scene, lines, reference_bits)  # the segments' fragments, rasterized once
    covered, tri_foot = reference_coverage(scene, facts.covered_e, line_raster, tris, raster, facts.differs)
    facts = dataclasses.replace(facts, covered_e=covered)  # covered: the reference's fragments, never values
    findings: list[Finding] = []
    notes: list[str] = []
    # empty output is a message, not a category: triangles go through their rules (a mesh whose every centre is on
    # a shared edge is a gap), a scene of lines only through the line rules (rule 2 allows one fragment fewer and
    # names the count otherwise, 14.5.1); what neither claims is coverage
    empty = bool(facts.covered_e.any() and not facts.covered_a.any())
    lines_only = all(d.is_line for d in scene.draws)
    if empty and not has_tris and not lines_only:
        cats[facts.covered_e] = CATEGORY_INDEX["coverage"]
        n = int(facts.covered_e.sum())
        findings.append(Finding("coverage", "empty", f"the actual image holds only the clear colour; the expected "
                                                     f"image covers {n} px"))
        counts = {"coverage": n}
        worst = _worst(facts, cats, ["coverage"], differing)
        message = f"fail: empty image (only the clear colour) where {n} px are expected; " + \
            _message(FAIL, counts, [], worst, tolerance, [], stats).split(": ", 1)[1]
        return Comparison(Verdict(FAIL, message, counts, worst, tolerance, findings, stats),
                          cats.reshape(H, W), diff2d)

    line_region = np.zeros(W * H, bool)
    tri_region = np.zeros(W * H, bool)
    if has_lines and has_tris:
        # the triangles' footprint in the reference, grown by a pixel to hold their edges' differences
        foot = np.zeros((H + 2, W + 2), bool)
        foot[1:-1, 1:-1] = tri_foot.reshape(H, W)
        grown = np.zeros((H, W), bool)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                grown |= foot[dy:dy + H, dx:dx + W]
        tri_region = grown.reshape(-1)
        line_region = ~tri_region
    elif has_lines:
        line_region[:] = True
    else:
        tri_region[:] = True

    handled = np.zeros(W * H, bool)
    allowance = None  # (N,) extra LSB of the magnitude gate, per pixel (line colour gradients): lines only
    rules: set[str] = set()
    if has_lines:
        lr = classify_lines(scene, facts, line_raster, layout, line_region, tolerance.shading_lsb,
                            tolerance.line_t_px)
        cats[lr.allowed] = CATEGORY_INDEX["diamond-exit: allowed"]
        cats[lr.violation] = CATEGORY_INDEX["diamond-exit: violation"]
        cats[lr.coverage] = CATEGORY_INDEX["coverage"]
        handled |= lr.handled
        findings += lr.findings
        notes += lr.notes if lr.violation.size or lr.allowed.size else []
        rules = {f.rule for f in lr.findings if f.category == "diamond-exit: violation"}
        if lr.allowance is not None:
            allowance = lr.allowance
    if has_tris:
        tr = classify_triangles(scene, facts, tris, layout, band, tri_region, tolerance.shading_lsb,
                                reference_bits, raster)
        cats[tr.gap] = CATEGORY_INDEX["gap"]
        cats[tr.double] = CATEGORY_INDEX["double hit"]
        cats[tr.ownership] = CATEGORY_INDEX["edge ownership"]
        cats[tr.coverage] = CATEGORY_INDEX["coverage"]
        handled |= tr.handled
        findings += tr.findings
        notes += tr.notes
    # no geometry at all claims a differing pixel: coverage if coverage differs
    stray = facts.differs & ~handled & (facts.covered_e != facts.covered_a)
    if not has_lines and not has_tris:
        cats[stray] = CATEGORY_INDEX["coverage"]
        handled |= stray

    # shading: covered in both, not categorized above
    candidates = facts.differs & ~handled & facts.covered_e & facts.covered_a
    if tolerance.interior_only and has_tris:
        p0, p1, _ = triangle_edges(tris)
        asked = np.flatnonzero(candidates)
        candidates[asked[near_any(asked, p0, p1, INTERIOR_MARGIN_PX, W, H)]] = False
    limits = shading.bounds(scene, facts.expected, tolerance, reference_bits, subpixel_bits, allowance,
                            np.flatnonzero(candidates), raster, (lines, tris, layout), line_raster)  # where asked
    outside = channel_max(shading.excess(facts.actual, limits))
    over_rows = shading.gate(facts.actual, limits)
    over_ids = limits.ids[over_rows]
    cats[over_ids] = CATEGORY_INDEX["shading"]
    judged = facts.diff[limits.ids]
    if judged.size:
        stats["shading_max_error"] = float(judged.max())
    stats["shading_over_gate"] = float(len(over_ids))
    pool = np.flatnonzero(over_rows) if len(over_ids) else np.arange(len(limits.ids))
    at = int(limits.ids[pool[np.argmax(outside[pool] if len(over_ids) else judged[pool])]]) if len(pool) else None
    bound = shading.bound_at(limits, facts.actual, at, W) if at is not None else None
    stats.update(shading.bound_stats(bound))
    if len(over_ids):
        p = over_ids
        findings.append(Finding("shading", "shading",
                                f"shading: {len(p)} covered pixel(s) outside their bound "
                                f"(count gate {tolerance.shading_count}), up to {int(outside[over_rows].max())} LSB "
                                f"outside; at ({bound['x']}, {bound['y']}) {shading.bound_text(bound, tolerance)}",
                                tuple((int(q % W), int(q // W)) for q in p[:1000])))

    if causes:  # the GL mistake whose rendering explains the failing pixels takes them over
        cause = explain_causes(scene, expected, actual, facts, cats,
                               np.zeros(W * H) if allowance is None else allowance, tolerance, subpixel_bits,
                               reference_bits, functools.partial(compare, alpha_bits=alpha_bits), FAILING, ALLOWED)
        if cause is not None:
            cats[cause.mask] = CATEGORY_INDEX[cause.category]
            findings.append(cause.finding)
            notes.append(cause.note)
    per_category = np.bincount(cats[cats != 0], minlength=len(CATEGORIES))  # "match" (0) not counted
    counts = {CATEGORIES[i]: int(c) for i, c in enumerate(per_category) if i > 0 and c > 0}
    failing = []
    for name in FAILING:
        n = counts.get(name, 0)
        gate = {"coverage": tolerance.coverage_count, "shading": tolerance.shading_count}.get(name, 0)
        if n > gate:
            failing.append(name)
    if "diamond-exit: violation" not in failing and any(f.category == "diamond-exit: violation" for f in findings):
        failing.append("diamond-exit: violation")
    if not tolerance.line_deviations and counts.get("diamond-exit: allowed"):
        failing.append("diamond-exit: allowed")
    if failing:
        verdict = FAIL
    elif any(counts.get(name) for name in ALLOWED):
        verdict = PASS_ALLOWED
    else:
        verdict = PASS
    _flip_stat(stats, flip, verdict, expected, actual, diff2d)
    worst = _worst(facts, cats, failing, differing)
    if worst is not None and worst.category == "shading":
        bound = shading.bound_at(limits, facts.actual, worst.y * W + worst.x, W)
    message = _message(verdict, counts, sorted(rules), worst, tolerance, notes, stats, bound)
    if empty:
        message = f"{verdict}: empty image (only the clear colour) where {int(facts.covered_e.sum())} px are " \
                  f"expected; " + message.split(": ", 1)[1]
    return Comparison(Verdict(verdict, message, counts, worst, tolerance, findings, stats, bound), cats.reshape(H, W),
                      diff2d)
