"""A Draw's vertex attributes as float64 arrays, made once per Draw and shared by everything that needs arrays.

A Draw is immutable once made (validated and normalized at construction), so its arrays are computed the first time
anyone asks and cached for the Draw's lifetime: the reference's vertex pipeline, the GL renderers, the worker
transport and the exec protocol's binary payload all read the same read-only arrays, and a run that renders a scene
with the reference and several backends converts its tuples once. float64 holds every Python float, so the numbers
are exactly the Scene's.
"""

from __future__ import annotations

import itertools
import weakref

import numpy as np

ATTRIBUTES = (("positions", 4), ("colors", 4), ("normals", 3))  # a Draw's vertex attributes and their widths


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


def vertex_arrays(draw) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(positions, colors, normals) of a Draw as read-only float64 arrays (colors, normals None where the Draw has
    none), made on the first call and kept while the Draw lives."""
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


def read_only_view(array: np.ndarray) -> np.ndarray:
    """A read-only view of an array the caller does not own. The compiled kernels take their arrays this way, as the
    memoized ones (these vertex arrays, the window primitives) are: numba compiles and caches a kernel apart for
    read-only and writeable arguments, and one kind per argument lets the cache that python -m glconform.compile
    fills serve every caller."""
    view = array.view()
    view.flags.writeable = False
    return view
