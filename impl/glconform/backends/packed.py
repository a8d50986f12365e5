"""A Scene's draws packed for transport: the worker's shared block and the exec protocol's binary payload.

The arrays are each Draw's cached float64 arrays (scene.arrays), so the GL renderers called in-process, the worker
transport and protocol 3 read the same numbers, converted once per Draw. The packed layout (pack_draws) is one fact
used twice: the worker's shared block and protocol 3's payload both hold, draw after draw, positions (N, 4), then colors (N, 4) and normals (N, 3) where the draw has them, contiguous and
without gaps; each draw's descriptor gives every attribute's byte offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene.arrays import ATTRIBUTES, vertex_arrays
from ..scene.model import LINE_MODES


@dataclass(frozen=True)
class PackedDraw:
    """A Draw as renderers in a worker receive it: the same mode, its vertex attributes as float64 arrays."""

    mode: str
    positions: np.ndarray  # (N, 4)
    colors: np.ndarray | None = None  # (N, 4)
    normals: np.ndarray | None = None  # (N, 3)

    @property
    def is_line(self) -> bool:
        return self.mode in LINE_MODES


def draw_arrays(draw) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(positions, colors, normals) of a Draw or PackedDraw as read-only float64 arrays (colors, normals may be None):
    a Draw's cached arrays (scene.arrays), a PackedDraw's own."""
    if isinstance(draw, PackedDraw):
        return draw.positions, draw.colors, draw.normals
    return vertex_arrays(draw)


def pack_draws(draws) -> tuple[list, list[np.ndarray], int]:
    """(each draw's (mode, vertex count, one (offset, components) or None per attribute of ATTRIBUTES), the arrays in
    payload order, the payload's size in bytes). Offsets are bytes from the payload's start, all multiples of 8."""
    layout, arrays, offset = [], [], 0
    for draw in draws:
        attributes = draw_arrays(draw)
        places = []
        for array, (_, width) in zip(attributes, ATTRIBUTES):
            if array is None:
                places.append(None)
                continue
            places.append((offset, width))
            arrays.append(array)
            offset += array.nbytes
        layout.append((draw.mode, len(attributes[0]), places))
    return layout, arrays, offset


def write_payload(arrays: list[np.ndarray], buffer, offset: int = 0, dtype=np.float64) -> None:
    """Copy pack_draws' arrays into `buffer` (a writable buffer) from byte `offset` on, back to back, as `dtype`
    (a float64 of either byte order: the protocol's is little-endian)."""
    for array in arrays:
        np.copyto(np.ndarray(array.shape, dtype, buffer=buffer, offset=offset), array)
        offset += array.nbytes


def unpack_draws(layout: list, buffer, offset: int = 0) -> tuple[PackedDraw, ...]:
    """The other side of pack_draws: PackedDraws whose arrays are read-only views of `buffer` (no copy), valid while
    the buffer holds the payload."""
    def view(count: int, place):
        if place is None:
            return None
        start, width = place
        array = np.ndarray((count, width), np.float64, buffer=buffer, offset=offset + start)
        array.flags.writeable = False
        return array
    return tuple(PackedDraw(mode, *(view(count, place) for place in places)) for mode, count, places in layout)
