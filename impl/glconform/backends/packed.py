"""A Scene's vertex attributes as float64 arrays, made once per Draw and shared by everything that needs arrays.

A Draw is immutable once made (validated and normalized at construction), so the arrays are computed the first time
anyone asks and cached for the Draw's lifetime: the GL renderers called in-process, the worker transport and the exec
protocol's binary payload (version 3) all read the same read-only arrays, and a run that renders a scene with several
backends converts its tuples once. float64 holds every Python float, so the numbers are exactly the Scene's.

The packed layout (pack_draws) is one fact used twice: the worker's shared block and protocol 3's payload both hold,
draw after draw, positions (N, 4), then colors (N, 4) and normals (N, 3) where the draw has them, contiguous and
without gaps; each draw's descriptor gives every attribute's byte offset.
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass

import numpy as np

from ..scene.model import LINE_MODES

ATTRIBUTES = (("positions", 4), ("colors", 4), ("normals", 3))  # the order in every packed layout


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


def vertex_array(values, width: int, dtype=np.float64) -> np.ndarray:
    """A tuple of vertex tuples as an (N, width) array. np.fromiter over the flattened tuples is ~5x faster than
    np.asarray, which must discover the nesting; arrays (and ragged input, which then raises) go to np.asarray."""
    if isinstance(values, np.ndarray):
        return np.ascontiguousarray(values, dtype=dtype)
    try:
        flat = np.fromiter(itertools.chain.from_iterable(values), dtype, count=len(values) * width)
    except (ValueError, TypeError):
        return np.asarray(values, dtype=dtype)
    return flat.reshape(len(values), width)


_ARRAYS: dict[int, tuple] = {}  # id(draw) -> its arrays; an entry leaves with its Draw (weakref.finalize)


def draw_arrays(draw) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(positions, colors, normals) of a Draw or PackedDraw as read-only float64 arrays (colors, normals may be None).
    A Draw's arrays are made on the first call and kept while the Draw lives; a PackedDraw's are its own."""
    if isinstance(draw, PackedDraw):
        return draw.positions, draw.colors, draw.normals
    key = id(draw)
    arrays = _ARRAYS.get(key)
    if arrays is None:
        arrays = tuple(None if values is None else _read_only(vertex_array(values, width))
                       for values, width in ((getattr(draw, name), width) for name, width in ATTRIBUTES))
        _ARRAYS[key] = arrays
        # The callback runs before the Draw's memory (and so its id) can be reused.
        weakref.finalize(draw, _ARRAYS.pop, key, None).atexit = False
    return arrays


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False  # shared by every caller: nobody may change a Scene's numbers
    return array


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


def write_payload(arrays: list[np.ndarray], buffer, offset: int = 0) -> None:
    """Copy pack_draws' arrays into `buffer` (a writable buffer) from byte `offset` on, back to back."""
    for array in arrays:
        np.copyto(np.ndarray(array.shape, np.float64, buffer=buffer, offset=offset), array)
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
