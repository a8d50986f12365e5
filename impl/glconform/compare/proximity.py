"""Which pixel centres lie near which window-space segments (line segments, triangle edges).

Pixel (x, y) has its centre at (x + 1/2, y + 1/2) in window coordinates (GL 4.6 section 14.5.1). Two ways:
- every pixel near the segments (segment_neighbourhood, near_mask): candidates enumerated per segment along its
  major axis (a few rows per column), so the cost grows with the segments' length, never with (pixels x segments);
- given pixels only (boxes_holding, near_points, near_any: the comparator asks at the pixels that differ): the
  primitives' boxes binned into tiles, each pixel testing its tile's, so the cost grows with the pixels asked and
  the primitives near them, never with the image.
"""

from __future__ import annotations

import numpy as np



def point_segment_distance(px: np.ndarray, py: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Euclidean distance from points (px, py) to segments p0[i] -> p1[i] ((n, 2) arrays, one per point)."""
    d = p1 - p0
    length2 = (d * d).sum(axis=1)
    rx, ry = px - p0[:, 0], py - p0[:, 1]
    t = np.where(length2 > 0, (rx * d[:, 0] + ry * d[:, 1]) / np.where(length2 > 0, length2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(rx - t * d[:, 0], ry - t * d[:, 1])


def segments_near_segments(p0: np.ndarray, p1: np.ndarray, chosen: np.ndarray, radius: float) -> np.ndarray:
    """(n,) bool: the segments p0[i] -> p1[i] that come within `radius` of one of the `chosen` segments (those
    included). Pairs whose boxes grown by radius miss each other are dropped before any distance is computed; the
    rest are at the smallest of the four endpoint-to-segment distances, or 0 where they cross."""
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    lo, hi = np.minimum(p0, p1), np.maximum(p0, p1)
    c = np.asarray(chosen, np.int64)
    overlap = np.all((lo[None, :, :] <= hi[c, None, :] + radius) & (hi[None, :, :] >= lo[c, None, :] - radius), axis=2)
    i, t = np.nonzero(overlap)
    a0, a1, b0, b1 = p0[c[i]], p1[c[i]], p0[t], p1[t]
    dist = np.minimum.reduce([point_segment_distance(b0[:, 0], b0[:, 1], a0, a1),
                              point_segment_distance(b1[:, 0], b1[:, 1], a0, a1),
                              point_segment_distance(a0[:, 0], a0[:, 1], b0, b1),
                              point_segment_distance(a1[:, 0], a1[:, 1], b0, b1)])

    def side(p, q, r):  # the sign of (q - p) x (r - p)
        return np.sign((q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0]))
    crossing = (side(a0, a1, b0) * side(a0, a1, b1) < 0) & (side(b0, b1, a0) * side(b0, b1, a1) < 0)
    near = np.zeros(len(p0), bool)
    near[t[(dist <= radius) | crossing]] = True
    near[c] = True
    return near


def segment_neighbourhood(p0: np.ndarray, p1: np.ndarray, radius: float, width: int, height: int,
                          where: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixels of the viewport whose centre lies within `radius` (inclusive) of segment p0[i] -> p1[i].

    p0, p1: (n, 2) float window coordinates; where: (width * height,) bool, only those pixels (the rows at the
    others dropped before any distance is computed). Returns (segment index, x, y, distance), one row per
    (segment, pixel)."""
    walk = neighbourhood_walk(p0, p1, radius, width, height, where)
    if walk is None:
        return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    from . import kernels  # numba: imported on first use, not with the package
    return kernels.neighbourhood(*walk)


def neighbourhood_walk(p0: np.ndarray, p1: np.ndarray, radius: float, width: int, height: int,
                       where: np.ndarray | None = None) -> tuple | None:
    """The arguments of the compiled neighbourhood walks (kernels.neighbourhood, kernels.line_candidates): per
    segment its columns along the major axis and the rows of each; None where no segment has a cell in view."""
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    n = len(p0)
    if n == 0:
        return None
    d = p1 - p0
    x_major = np.abs(d[:, 0]) >= np.abs(d[:, 1])
    rows = np.arange(n)
    major = np.where(x_major, 0, 1)
    minor = 1 - major
    u0, u1 = p0[rows, major], p1[rows, major]
    v0 = p0[rows, minor]
    du, dv = u1 - u0, p1[rows, minor] - v0
    slope = np.divide(dv, du, out=np.zeros(n), where=du != 0)  # |slope| <= 1 in (major, minor) axes
    lo_u, hi_u = np.minimum(u0, u1), np.maximum(u0, u1)
    size_major = np.where(x_major, width, height)
    # columns whose centre c + 1/2 is within radius of [lo_u, hi_u] along the major axis
    c_lo = np.maximum(np.ceil(lo_u - radius - 0.5), 0).astype(np.int64)
    c_hi = np.minimum(np.floor(hi_u + radius - 0.5), size_major - 1).astype(np.int64)
    ncol = np.maximum(c_hi - c_lo + 1, 0)
    # in a column the segment is within radius of minor offsets |v - v(u)| <= radius * sqrt(1 + slope^2);
    # one more row each side covers columns past the ends, where v is taken at the clamped end
    reach = np.ceil(radius * np.sqrt(1.0 + slope * slope)).astype(np.int64) + 1
    nrow = 2 * reach + 1
    cells = ncol * nrow
    live = np.flatnonzero(cells > 0)
    if len(live) == 0:
        return None
    use_where = where is not None
    mask = np.ascontiguousarray(where, dtype=bool) if use_where else np.zeros(1, bool)
    return (live, p0, p1, x_major, c_lo, ncol, lo_u, hi_u, u0, v0, slope, reach, float(radius), int(width),
            int(height), mask, use_where)


def near_mask(p0: np.ndarray, p1: np.ndarray, radius: float, width: int, height: int) -> np.ndarray:
    """(height * width,) bool: pixel centres within radius of any of the segments."""
    _, x, y, _ = segment_neighbourhood(p0, p1, radius, width, height)
    mask = np.zeros(width * height, bool)
    mask[y * width + x] = True
    return mask


TILE = 16  # pixels per side of the tiles boxes are binned into for point queries
SMALL_PAIRS = 1 << 14  # below this many (pixel, box) pairs every pair is tested


def _tile_pairs(pids, width: int, height: int, lo=None, hi=None, p0=None, p1=None, radius: float = 0.0,
                any_only: bool = False, per_box: bool = False):
    """kernels.tile_pairs: the boxes [lo[i], hi[i]] ((n, 2) window coordinates, inclusive), or those of segments
    p0[i] -> p1[i] grown by radius, binned into TILE x TILE tiles (one tile holding every box where a handful of
    pixels and boxes test every pair)."""
    segments = p0 is not None
    none = np.zeros((1, 2))
    lo, hi = (none, none) if segments else (np.ascontiguousarray(lo, np.float64), np.ascontiguousarray(hi, np.float64))
    p0, p1 = (np.ascontiguousarray(p0, np.float64).reshape(-1, 2), np.ascontiguousarray(p1, np.float64).reshape(-1, 2)
              ) if segments else (none, none)
    from . import kernels  # numba: imported on first use, not with the package
    return kernels.tile_pairs(np.ascontiguousarray(pids, np.int64), width, height, lo, hi, p0, p1, float(radius),
                              segments, any_only, per_box, TILE, SMALL_PAIRS)


def boxes_holding(pids: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: int, height: int) -> np.ndarray:
    """The sorted indices of the boxes [lo[i], hi[i]] ((n, 2) window coordinates, inclusive) that hold the centre of
    one of the pixels pids: the boxes are binned into TILE x TILE tiles once, each pixel tests its tile's, and a
    box is tested until a pixel is found in it, so the cost grows with the pixels asked and the boxes near them,
    never with the image."""
    if len(pids) == 0 or len(lo) == 0:
        return np.zeros(0, np.int64)
    return np.flatnonzero(_tile_pairs(pids, width, height, lo, hi, per_box=True)[3])


def near_points(pids: np.ndarray, p0: np.ndarray, p1: np.ndarray, radius: float, width: int, height: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(query row, segment, distance) for every segment p0[i] -> p1[i] whose centre line passes within `radius`
    (inclusive) of the centre of pixel pids[row]: the pairs segment_neighbourhood gives at those pixels."""
    if len(pids) == 0 or len(p0) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    row, seg, dist, _ = _tile_pairs(pids, width, height, p0=p0, p1=p1, radius=radius)
    return row, seg, dist


def near_any(pids: np.ndarray, p0: np.ndarray, p1: np.ndarray, radius: float, width: int, height: int
             ) -> np.ndarray:
    """(len(pids),) bool: the pixel centre lies within radius of a segment (near_mask at those pixels)."""
    if len(pids) == 0 or len(p0) == 0:
        return np.zeros(len(pids), bool)
    return _tile_pairs(pids, width, height, p0=p0, p1=p1, radius=radius, any_only=True)[3]
