"""A third-party backend: fills the viewport's lower-left quarter with a fixed colour (ignores the draws)."""
import numpy as np

from glconform.backends.base import BackendInfo


class SolidBackend:
    name = "testplugin-solid"

    def describe(self):
        return BackendInfo(name=self.name, kind="plugin", vendor="glconform tests", renderer="solid quarter",
                           version="1.0", features=frozenset({"triangles"}))

    def render(self, scene):
        image = np.zeros((scene.height, scene.width, 4), np.uint8)
        image[: scene.height // 2, : scene.width // 2] = (10, 20, 30, 255)
        return image

    def close(self):
        pass


def not_a_backend():
    return "a string is not a backend"
