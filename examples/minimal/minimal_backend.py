"""A complete glconform backend: triangles by point sampling at pixel centres (GL 4.6 section 14.6.1)."""
import numpy as np

from glconform.backends.base import BackendInfo


class MinimalBackend:
    name = "minimal"

    def describe(self):
        return BackendInfo(name=self.name, kind="plugin", renderer="numpy point sampling", subpixel_bits=8,
                           features=frozenset({"triangles", "flat_shading", "additive_blend"}))

    def render(self, scene):
        w, h = scene.width, scene.height
        image = np.tile(np.asarray(scene.clear_color, float), (h, w, 1))
        px, py = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)  # pixel centres; row 0 is the bottom row
        mvp = np.asarray(scene.projection) @ np.asarray(scene.modelview)
        for draw in scene.draws:
            clip = np.array([tuple(p) + (0.0, 1.0)[len(p) - 2:] for p in draw.positions]) @ mvp.T
            x, y = ((clip[:, :2] / clip[:, 3:] + 1) / 2 * (w, h)).T  # viewport transform
            color = np.array([tuple(c) + (1.0,)[len(c) - 3:] for c in draw.colors or [(1, 1, 1, 1)] * len(x)])
            n = len(x)
            tris = {"triangles": [(i, i + 1, i + 2) for i in range(0, n - 2, 3)],
                    "triangle_strip": [(i + i % 2, i + 1 - i % 2, i + 2) for i in range(n - 2)],
                    "triangle_fan": [(0, i + 1, i + 2) for i in range(n - 2)]}.get(draw.mode, [])
            for a, b, c in tris:
                e = [(x[k] - x[j]) * (py - y[j]) - (y[k] - y[j]) * (px - x[j]) for j, k in ((b, c), (c, a), (a, b))]
                area = (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])  # 2x signed area
                inside = np.all([ei * area > 0 for ei in e], axis=0)  # strict: centres on an edge are not drawn
                weights = np.stack(e, axis=-1)[inside] / area  # barycentric coordinates
                value = color[c] if scene.shade_model == "flat" else weights @ color[[a, b, c]]  # flat: last vertex
                image[inside] = value + image[inside] * (scene.blend == "additive")  # glBlendFunc(GL_ONE, GL_ONE)
        return np.rint(np.clip(image, 0, 1) * 255).astype(np.uint8)

    def close(self):
        pass
