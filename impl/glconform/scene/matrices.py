"""Matrix helpers with the semantics of glOrtho, glFrustum and gluLookAt (row-major results)."""

from __future__ import annotations

import math

import numpy as np

from .model import Mat4


def _rows(m: np.ndarray) -> Mat4:
    return tuple(tuple(float(x) for x in row) for row in m)  # type: ignore[return-value]


def ortho(left: float, right: float, bottom: float, top: float, near: float = -1.0, far: float = 1.0) -> Mat4:
    return _rows(np.array([
        [2 / (right - left), 0, 0, -(right + left) / (right - left)],
        [0, 2 / (top - bottom), 0, -(top + bottom) / (top - bottom)],
        [0, 0, -2 / (far - near), -(far + near) / (far - near)],
        [0, 0, 0, 1]]))


def pixel_ortho(width: int, height: int) -> Mat4:
    """Object coordinates equal to window coordinates: x in [0, width], y in [0, height]."""
    return ortho(0.0, float(width), 0.0, float(height))


def frustum(left: float, right: float, bottom: float, top: float, near: float, far: float) -> Mat4:
    return _rows(np.array([
        [2 * near / (right - left), 0, (right + left) / (right - left), 0],
        [0, 2 * near / (top - bottom), (top + bottom) / (top - bottom), 0],
        [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0, 0, -1, 0]]))


def perspective(fovy_degrees: float, aspect: float, near: float, far: float) -> Mat4:
    top = near * math.tan(math.radians(fovy_degrees) / 2)
    return frustum(-top * aspect, top * aspect, -top, top, near, far)


def look_at(eye, center, up) -> Mat4:
    eye, center, up = (np.asarray(v, dtype=float) for v in (eye, center, up))
    f = center - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.identity(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return _rows(m)


def translate(x: float, y: float, z: float) -> Mat4:
    m = np.identity(4)
    m[:3, 3] = (x, y, z)
    return _rows(m)


def rotate(angle_degrees: float, x: float, y: float, z: float) -> Mat4:
    a = np.asarray((x, y, z), dtype=float)
    a /= np.linalg.norm(a)
    c, s = math.cos(math.radians(angle_degrees)), math.sin(math.radians(angle_degrees))
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    m = np.identity(4)
    m[:3, :3] = c * np.identity(3) + s * k + (1 - c) * np.outer(a, a)
    return _rows(m)


def multiply(*matrices: Mat4) -> Mat4:
    out = np.identity(4)
    for m in matrices:
        out = out @ np.asarray(m, dtype=float)
    return _rows(out)
