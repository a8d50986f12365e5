"""Sets of integer keys (pixel ids, (segment, pixel) keys) by sorting: np.unique on a plain integer array hashes
before it sorts, tens of times slower than a sort for the arrays the comparator builds."""

from __future__ import annotations

import numpy as np


def unique(keys: np.ndarray) -> np.ndarray:
    """np.unique(keys) of a 1-D integer array: the sorted distinct values."""
    s = np.sort(np.asarray(keys).reshape(-1))
    if len(s) < 2:
        return s
    return s[np.r_[True, s[1:] != s[:-1]]]
