"""Sets of integer keys (pixel ids, (segment, pixel) keys) by sorting: np.unique on a plain integer array hashes
before it sorts, tens of times slower than a sort for the arrays the comparator builds."""

from __future__ import annotations

import numpy as np


def run_starts(values: np.ndarray) -> np.ndarray:
    """(len(values),) bool, or (1,) for none: where a run of equal values begins (np.r_[True, v[1:] != v[:-1]],
    without np.r_'s parsing of its arguments, slow beside a small array)."""
    return np.concatenate(([True], values[1:] != values[:-1]))


def unique(keys: np.ndarray) -> np.ndarray:
    """np.unique(keys) of a 1-D integer array: the sorted distinct values."""
    s = np.sort(np.asarray(keys).reshape(-1))
    if len(s) < 2:
        return s
    return s[run_starts(s)]


def unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(rows, axis=0, return_inverse=True) of a 2-D integer array (the distinct rows in lexicographic
    order, and each row's index among them) by one lexsort, without numpy's structured-dtype detour."""
    rows = np.asarray(rows)
    if len(rows) == 0:
        return rows.copy(), np.zeros(0, np.int64)
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    starts = np.concatenate(([True], np.any(ordered[1:] != ordered[:-1], axis=1)))
    inverse = np.empty(len(rows), np.int64)
    inverse[order] = np.cumsum(starts) - 1
    return ordered[starts], inverse
