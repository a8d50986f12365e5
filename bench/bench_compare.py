"""Comparator throughput on 1024x1024 scenes (Mpixel/s = image pixels / compare() wall time)."""
import time
import numpy as np
from glconform.classic import BresenhamBackend, EdgeWalkBackend, DDABackend
from glconform.compare import compare
from glconform.reference import render
from glconform.scene import Draw, Light, Lighting, Material, Scene
from glconform.scene.matrices import pixel_ortho

S = 1024
GREY = (0.0625, 0.0625, 0.0625, 1.0)

def p(x, y):
    return (float(x), float(y), 0.0, 1.0)

def mesh(n=32, lighting=None):
    rng = np.random.default_rng(1)
    cell = S / n
    g = np.array([[(i * cell + (rng.uniform(-0.3, 0.3) * cell if 0 < i < n else 0),
                    j * cell + (rng.uniform(-0.3, 0.3) * cell if 0 < j < n else 0)) for i in range(n + 1)]
                  for j in range(n + 1)])
    pos = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = g[j, i], g[j, i + 1], g[j + 1, i + 1], g[j + 1, i]
            pos += [p(*a), p(*b), p(*c), p(*a), p(*c), p(*d)]
    kw = dict(blend="additive", watertight=True) if lighting is None else dict(lighting=lighting)
    normals = None if lighting is None else ((0.0, 0.0, 1.0),) * len(pos)
    return Scene(id="triangles/bench", width=S, height=S, projection=pixel_ortho(S, S),
                 draws=(Draw(mode="triangles", positions=tuple(pos), colors=(GREY,) * len(pos), normals=normals),),
                 **kw)

def lines(n=64):
    rng = np.random.default_rng(2)
    draws = []
    for k in range(n):
        pts = np.cumsum(rng.uniform(-120, 120, (8, 2)), axis=0) + rng.uniform(200, 800, 2)
        pts = np.clip(pts, 1, S - 1)
        draws.append(Draw(mode="line_strip", positions=tuple(p(*q) for q in pts), colors=((0.25, 0.25, 0.25, 1.0),) * 8))
    return Scene(id="lines/bench", width=S, height=S, projection=pixel_ortho(S, S), draws=tuple(draws),
                 blend="additive")

def timed(label, scene, expected, actual, bits=8, flip=True, reps=3):
    best = 1e9
    for _ in range(reps):
        t = time.perf_counter()
        r = compare(scene, expected, actual, None, bits, flip=flip)
        best = min(best, time.perf_counter() - t)
    mp = S * S / 1e6 / best
    print(f"{label:55s} {best * 1000:8.1f} ms  {mp:7.2f} Mpixel/s  {r.verdict.message[:90]}")

if __name__ == "__main__":
    tri = mesh()
    e = render(tri)
    timed("triangles 2048: identical", tri, e, e.copy())
    timed("triangles 2048: bottom-left tie rule", tri, e, render(tri, 8, "bottom-left"))
    ew = EdgeWalkBackend().render(tri)
    timed("triangles 2048: edge walking (double hits)", tri, e, ew, flip=False)
    timed("triangles 2048: edge walking, with FLIP", tri, e, ew)
    mat = Material(specular=(0.6, 0.6, 0.6, 1), shininess=10.0, diffuse=(0.3, 0.2, 0.1, 1.0))
    light = (Light(index=0, position=(600.0, 500.0, 400.0, 1.0)),)
    lit_b = mesh(lighting=Lighting(lights=light, front_material=mat, local_viewer=True))
    lit_p = lit_b.replace(lighting=Lighting(lights=light, front_material=mat, local_viewer=True,
                                            specular_model="phong"))
    timed("lit 2048 triangles: phong vs blinn (shading), no FLIP", lit_b, render(lit_b), render(lit_p), flip=False)
    timed("lit 2048 triangles: phong vs blinn, with FLIP", lit_b, render(lit_b), render(lit_p))
    ln = lines()
    el = render(ln)
    timed("lines 64 strips x 7: identical", ln, el, el.copy())
    timed("lines 64 strips x 7: bresenham (rule 2/4 findings)", ln, el, BresenhamBackend().render(ln), flip=False)
    timed("lines 64 strips x 7: dda", ln, el, DDABackend().render(ln), flip=False)
    timed("lines 64 strips x 7: bresenham, with FLIP", ln, el, BresenhamBackend().render(ln))
