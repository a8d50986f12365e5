"""The lighting equation judged per vertex, apart from rasterization, and which term a wrong one gets wrong.

The run layer's probe (run.lighting_probe) reads the lit colour of every vertex as the backend computes it; here
those colours meet the reference's float32 bound (compare.error_model.vertex_bounds). When vertices fall outside,
the reference's lighting is evaluated again with each term of GL 2.1 section 2.14.1 changed (left out, or the
alternative an implementation may have used: the reflection vector for the halfway vector, a local viewer for an
infinite one, ...) and the terms whose change explains the backend's colours are named.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..reference.lighting import DEFAULT_READING, Reading, eye_normals, shade
from ..scene import Lighting, Scene
from ..objectmemo import ObjectMemo
from .error_model import vertex_bounds, vertex_rgba8
from .verdict import FAIL, Finding, Verdict

BLACK = (0.0, 0.0, 0.0, 1.0)
EXPLAINS = 0.5  # a variant explains the difference when it leaves at most this share of the excess


@dataclass
class VertexInputs:
    """The lighting inputs of each distinct vertex of a scene, in eye coordinates, and which face is lit."""

    object_position: np.ndarray  # (N, 4)
    object_normal: np.ndarray    # (N, 3)
    eye: np.ndarray              # (N, 4)
    normal: np.ndarray           # (N, 3) eye-space normal as the lighting equation uses it (2.11.3)
    colour: np.ndarray           # (N, 4) current colour (for GL_COLOR_MATERIAL)
    back: np.ndarray             # (N,) bool: the back face's colour (two-sided lighting)

    def take(self, keep: np.ndarray) -> "VertexInputs":
        return VertexInputs(*(getattr(self, f.name)[keep] for f in dataclasses.fields(self)))


def scene_vertices(scene: Scene) -> VertexInputs:
    """Every distinct (position, normal, colour) of the scene's draws; twice with two-sided lighting (front, back)."""
    rows = []
    for draw in scene.draws:
        n = len(draw.positions)
        pos = np.asarray(draw.positions, dtype=np.float64)
        nor = np.asarray(draw.normals if draw.normals is not None else [(0.0, 0.0, 1.0)] * n, dtype=np.float64)
        col = np.asarray(draw.colors if draw.colors is not None else [(1.0, 1.0, 1.0, 1.0)] * n, dtype=np.float64)
        rows.append(np.concatenate([pos, nor, col], axis=1))
    table = np.unique(np.concatenate(rows), axis=0)
    mv = np.asarray(scene.modelview, dtype=np.float64)
    pos, nor, col = table[:, 0:4], table[:, 4:7], table[:, 7:11]
    eye, normal = pos @ mv.T, eye_normals(scene.lighting, mv, nor)
    sides = (False, True) if scene.lighting.two_side else (False,)
    k = len(sides)
    return VertexInputs(np.tile(pos, (k, 1)), np.tile(nor, (k, 1)), np.tile(eye, (k, 1)), np.tile(normal, (k, 1)),
                        np.tile(col, (k, 1)), np.repeat(np.array(sides), len(table)))


_RGBA8 = ObjectMemo(64 << 20)  # VertexInputs -> reference_rgba8 per (lighting, reading), while they live


def reference_rgba8(lighting: Lighting, v: VertexInputs, reading: Reading = DEFAULT_READING
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lo, hi, nominal) RGBA8 per vertex: the float32 bound and the reference's own value under the reading; the
    bound always holds the nominal value (a reading GL 2.1 admits is never outside it). Kept (read-only) while v
    lives where v's arrays are read-only: a run's probe reads the same VertexInputs object on every backend."""
    found = _RGBA8.get(v, (lighting, reading))
    if found is None:
        found = _reference_rgba8(lighting, v, reading)
        if not any(getattr(v, f.name).flags.writeable for f in dataclasses.fields(v)):
            for array in found:
                array.flags.writeable = False
            _RGBA8.put(v, (lighting, reading), found, sum(a.nbytes for a in found))
    return found


def _reference_rgba8(lighting: Lighting, v: VertexInputs, reading: Reading
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo = np.zeros((len(v.eye), 4), np.int64)
    hi, nominal = lo.copy(), lo.copy()
    for back in (False, True):
        sel = v.back == back
        if not sel.any():
            continue
        bound = vertex_bounds(lighting, v.eye[sel], v.normal[sel], v.colour[sel], back)
        lo[sel], hi[sel] = vertex_rgba8(bound)
        c = np.clip(sum(shade(lighting, v.eye[sel], v.normal[sel], v.colour[sel], back, reading=reading)), 0.0, 1.0)
        nominal[sel] = np.floor(c * 255.0 + 0.5)
    return np.minimum(lo, nominal), np.maximum(hi, nominal), nominal


def _excess(actual: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N,) largest LSB by which a vertex's channels lie outside [lo, hi]."""
    return np.maximum(np.maximum(lo - actual, actual - hi), 0).max(axis=1)


# ------------------------------------------------------------------------------------------ variants

def _materials(lighting: Lighting, **changes) -> Lighting:
    return dataclasses.replace(lighting, front_material=dataclasses.replace(lighting.front_material, **changes),
                               back_material=dataclasses.replace(lighting.back_material, **changes))


def _lights(lighting: Lighting, **changes) -> Lighting:
    return dataclasses.replace(lighting, lights=tuple(dataclasses.replace(l, **changes) for l in lighting.lights))


def _no_diffuse(lighting: Lighting) -> Lighting:
    def strip(m):
        return dataclasses.replace(m, diffuse=(0.0, 0.0, 0.0, m.diffuse[3]))  # the diffuse alpha is the lit alpha
    return dataclasses.replace(lighting, front_material=strip(lighting.front_material),
                               back_material=strip(lighting.back_material))


@dataclass(frozen=True)
class Variant:
    term: str          # the term named in verdicts
    change: str        # what the variant does, as the finding says it
    apply: Callable[[Lighting], Lighting]
    relevant: Callable[[Lighting], bool] = lambda lighting: True


VARIANTS = (
    Variant("emission", "emission left out", lambda l: _materials(l, emission=BLACK)),
    Variant("ambient", "ambient terms left out (light model and lights)",
            lambda l: _lights(dataclasses.replace(l, model_ambient=BLACK), ambient=BLACK)),
    Variant("diffuse", "diffuse term left out", _no_diffuse, lambda l: bool(l.lights)),
    Variant("specular", "specular term left out", lambda l: _materials(l, specular=BLACK), lambda l: bool(l.lights)),
    Variant("specular", "the reflection vector (r . v)^s instead of the halfway vector (n . h)^s",
            lambda l: dataclasses.replace(l, specular_model="phong" if l.specular_model == "blinn" else "blinn"),
            lambda l: bool(l.lights)),
    Variant("local viewer", "the viewer toggled between local and infinite",
            lambda l: dataclasses.replace(l, local_viewer=not l.local_viewer), lambda l: bool(l.lights)),
    Variant("attenuation", "attenuation left out",
            lambda l: _lights(l, constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.0),
            lambda l: any(x.position[3] != 0 for x in l.lights)),
    Variant("spot", "spot cone and exponent left out", lambda l: _lights(l, spot_cutoff=180.0),
            lambda l: any(x.spot_cutoff != 180.0 for x in l.lights)),
    Variant("spot", "spot exponent left out", lambda l: _lights(l, spot_exponent=0.0),
            lambda l: any(x.spot_cutoff != 180.0 and x.spot_exponent for x in l.lights)),
    Variant("two-sided back material", "the front material on back faces",
            lambda l: dataclasses.replace(l, back_material=l.front_material), lambda l: l.two_side),
    Variant("colour material", "GL_COLOR_MATERIAL ignored", lambda l: dataclasses.replace(l, color_material=None),
            lambda l: l.color_material is not None),
    Variant("separate specular", "the colour control toggled (single colour / separate specular)",
            lambda l: dataclasses.replace(l, color_control="single_color" if l.color_control != "single_color"
                                          else "separate_specular_color"), lambda l: bool(l.lights)),
)


@dataclass
class Explanation:
    term: str
    change: str
    remaining: float  # share of the reference's excess this variant leaves (0: explains every vertex)
    wrong: int        # vertices still outside the variant's bound


def explain(lighting: Lighting, v: VertexInputs, actual: np.ndarray) -> list[Explanation]:
    """The variants that explain the backend's vertex colours, best first (empty when none does)."""
    lo, hi, _ = reference_rgba8(lighting, v)
    base = float(_excess(actual, lo, hi).sum())
    if base == 0:
        return []
    out = []
    for variant in VARIANTS:
        if not variant.relevant(lighting):
            continue
        changed = variant.apply(lighting)
        vlo, vhi, _ = reference_rgba8(changed, v)
        if np.array_equal(vlo, lo) and np.array_equal(vhi, hi):
            continue  # the change does nothing in this scene
        e = _excess(actual, vlo, vhi)
        out.append(Explanation(variant.term, variant.change, float(e.sum()) / base, int((e > 0).sum())))
    out.sort(key=lambda x: x.remaining)
    return [x for x in out if x.remaining <= EXPLAINS]


# ------------------------------------------------------------------------------------------ judgement

@dataclass
class LightingJudgement:
    """The lighting equation judged on the backend's own vertex colours (None fields: nothing was probed)."""

    probed: int                       # vertices read
    wrong: int                        # of them outside the float32 bound
    worst: dict | None = None         # index, eye, channel, value, lo, hi, reference
    explanations: list[Explanation] = field(default_factory=list)
    error: str = ""                   # why the probe could not judge

    @property
    def ok(self) -> bool:
        return not self.error and self.wrong == 0

    def summary(self) -> str:
        if self.error:
            return f"lighting equation: not probed ({self.error})"
        if self.ok:
            return f"lighting equation: ok ({self.probed} vertices within the float32 bound)"
        terms = list(dict.fromkeys(e.term for e in self.explanations))
        named = f" ({', '.join(terms)})" if terms else " (no single term explains it)"
        w = self.worst
        return (f"lighting equation: wrong{named}: {self.wrong} of {self.probed} vertices outside the float32 bound; "
                f"worst at eye ({w['eye']}) {w['channel']} {w['value']} outside [{w['lo']}, {w['hi']}]")


def judge_vertices(lighting: Lighting, v: VertexInputs, actual: np.ndarray,
                   reading: Reading = DEFAULT_READING, alpha: bool = True) -> LightingJudgement:
    """actual: (N, 4) RGBA8 the backend lit each vertex with; reading: the backend's (Reading); alpha: whether the
    backend keeps alpha (a framebuffer without destination alpha bits has none to judge)."""
    actual = np.array(actual, dtype=np.int64)
    lo, hi, nominal = reference_rgba8(lighting, v, reading)
    if not alpha:
        actual[:, 3] = nominal[:, 3]
    e = _excess(actual, lo, hi)
    wrong = int((e > 0).sum())
    if not wrong:
        return LightingJudgement(len(actual), 0)
    i = int(np.argmax(e))
    ch = int(np.argmax(np.maximum(np.maximum(lo[i] - actual[i], actual[i] - hi[i]), 0)))
    worst = {"index": i, "eye": ", ".join(f"{c:.3g}" for c in v.eye[i, :3]), "channel": "RGBA"[ch],
             "value": int(actual[i, ch]), "lo": int(lo[i, ch]), "hi": int(hi[i, ch]),
             "reference": int(nominal[i, ch]), "back": bool(v.back[i])}
    return LightingJudgement(len(actual), wrong, worst, explain(lighting, v, actual))


def lighting_verdict(verdict: Verdict, judgement: LightingJudgement) -> Verdict:
    """The image's verdict with the lighting equation's judgement: said first, a fail when the equation is wrong,
    and, when it is right, the image's shading differences named as rasterization and interpolation."""
    findings = list(verdict.findings)
    outcome = verdict.message
    head = judgement.summary()
    if judgement.error:
        return dataclasses.replace(verdict, message=f"{outcome} [{head}]")
    if not judgement.ok:
        best = judgement.explanations[0] if judgement.explanations else None
        detail = (f"; the reference with {best.change} matches the backend "
                  f"({'every vertex' if best.wrong == 0 else f'{best.wrong} vertices still differ'})"
                  if best else "")
        findings.append(Finding("shading", f"lighting equation: {best.term if best else 'unexplained'}",
                                head + detail))
        body = outcome.split(": ", 1)[1] if ": " in outcome else outcome
        return dataclasses.replace(verdict, verdict=FAIL, findings=findings,
                                   message=f"fail: {head}{detail}; interpolation / coverage: {body}")
    if verdict.counts.get("shading"):
        findings.append(Finding("shading", "interpolation / coverage",
                                "the lit vertex colours are right; the shading differences come from rasterization: "
                                "where the vertices land (positions, subpixel snapping) and how the colour is "
                                "interpolated between them"))
    verdict_word, _, body = outcome.partition(": ")
    return dataclasses.replace(verdict, findings=findings,
                               message=f"{verdict_word}: {head}; interpolation / coverage: {body}")
