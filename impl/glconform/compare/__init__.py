"""The comparator: pure functions of (scene, expected image, actual image, tolerance) -> verdict and category map.

Modules, one job each: pixels (coverage, difference, hit counts), proximity (pixels near segments), lines (the
allowed deviations of GL 4.6 section 14.5.1), coverage (tie band, edge ownership, gaps, double hits), shading
(gates and statistics), tolerance (per-family defaults), compare (dispatch and verdict), verdict (the records).
"""

from .compare import Comparison, compare
from .tolerance import default_tolerance, tie_band, tolerance_family
from .verdict import CATEGORIES, CATEGORY_INDEX, Finding, PixelReport, Tolerance, Verdict

__all__ = ["compare", "Comparison", "default_tolerance", "tie_band", "tolerance_family", "CATEGORIES",
           "CATEGORY_INDEX", "Finding", "PixelReport", "Tolerance", "Verdict"]
