"""The comparator's compiled kernels (compare.kernels, compare.interpolation_kernels) and array helpers against
independent computations written out here: every pixel against every segment, a lexicographic sort, every fragment
against every pixel, numpy's own sorts."""

from __future__ import annotations

import numpy as np
import pytest

from glconform.compare import kernels
from glconform.compare.proximity import neighbourhood_walk, segment_neighbourhood
from glconform.scene.arrays import read_only_view

S = 40


# the arrays the comparator passes read-only (its memoized fragment tables), passed so here too: the tests then load
# the kernels bootstrap.sh compiled instead of compiling their own (seconds each on a fresh checkout)
as_in_runs = read_only_view


def test_neighbourhood_is_every_pixel_within_reach_of_every_segment():
    rng = np.random.default_rng(3)
    p0 = rng.uniform(-5, S + 5, (30, 2))
    p1 = p0 + rng.uniform(-15, 15, (30, 2))
    p1[0] = p0[0]  # a point segment
    p1[1] = p0[1] + (7.0, 0.0)  # axis-aligned, both majors
    p1[2] = p0[2] + (0.0, -7.0)
    # through pixel centres: centres at exactly 3 pixels from the segment, beside it and past its ends
    p0[3], p1[3] = (10.5, 10.5), (20.5, 10.5)
    p0[4], p1[4] = (30.5, 25.5), (30.5, 12.5)
    where = rng.random(S * S) < 0.7
    for radius in (0.5, 1.5, 3.0):
        for mask in (None, where):
            s, x, y, d = segment_neighbourhood(p0, p1, radius, S, S, mask)
            # brute force: every pixel centre against every segment, the clamped projection
            yy, xx = np.divmod(np.arange(S * S), S)
            c = np.stack([xx + 0.5, yy + 0.5], axis=1)[:, None, :]
            dd = (p1 - p0)[None]
            t = np.clip(((c - p0[None]) * dd).sum(axis=2) / np.maximum((dd * dd).sum(axis=2), 1e-300), 0, 1)
            dist = np.hypot(*(c - p0[None] - t[..., None] * dd).transpose(2, 0, 1))
            near = dist <= radius
            if mask is not None:
                near &= mask[:, None]
            pix, seg = np.nonzero(near)
            want = set(zip(seg.tolist(), (pix % S).tolist(), (pix // S).tolist()))
            got = list(zip(s.tolist(), x.tolist(), y.tolist()))
            assert len(got) == len(set(got)) and set(got) == want
            assert np.allclose(d, dist[y * S + x, s], rtol=0, atol=1e-12)
            assert np.all(np.diff(s) >= 0)  # segments in order
            ties = (dist[:, 3:5] == radius) & (mask[:, None] if mask is not None else True)
            assert radius != 3.0 or ties.sum() >= 8  # the boundary is inclusive, and was met


@pytest.mark.parametrize("W, H", [(40, 30), (3000, 2000)])  # pixel ids of a few digits, of several (radix sort)
def test_line_candidates_are_the_neighbourhood_with_fits_and_expectations_in_lexicographic_order(W, H):
    rng = np.random.default_rng(4)
    n = 12
    p0 = rng.uniform(0, 30, (n, 2))
    p1 = p0 + rng.uniform(-12, 12, (n, 2))
    p1[0] = p0[0]  # a point segment
    where = rng.random(W * H) < 0.8
    radius = 3.0
    s, x, y, d = segment_neighbourhood(p0, p1, radius, W, H, where)  # tested above against every pixel
    pid = y * W + x
    # diamond-exit fragments: beside the pairs' pixels (within one unit or two) or one pixel outside the viewport;
    # segments 10 and 11 have none, and fit the pixels beside their endpoints
    at = rng.integers(0, len(s), 300)
    frag_seg = s[at]
    frag_x = x[at] + rng.integers(-2, 3, 300)
    frag_y = y[at] + rng.integers(-2, 3, 300)
    frag_x[:20], frag_y[:20] = -1, rng.integers(-1, 3, 20)
    keep = frag_seg < 10
    frag_seg, frag_x, frag_y = frag_seg[keep], frag_x[keep], frag_y[keep]
    by_seg = np.argsort(frag_seg, kind="stable")
    frag_seg, frag_x, frag_y = frag_seg[by_seg], frag_x[by_seg], frag_y[by_seg]
    has = np.bincount(frag_seg, minlength=n) > 0
    ends = rng.integers(0, 20, (n, 2, 2))
    ends[s[::-1], 0] = np.stack([x, y], axis=1)[::-1]  # the first end at each segment's first pair
    # counted fragments: at pairs' pixels, of the pair's segment or another, some twice with other inner flags
    at = rng.integers(0, len(s), 200)
    exp_pid = pid[at]
    exp_seg = np.where(rng.random(200) < 0.7, s[at], rng.integers(0, n, 200))
    exp_inner = rng.random(200) < 0.5
    by_seg = np.argsort(exp_seg, kind="stable")
    exp_pid, exp_seg, exp_inner = exp_pid[by_seg], exp_seg[by_seg], exp_inner[by_seg]

    walk = neighbourhood_walk(p0, p1, radius, W, H, where)
    seg, got_pid, dist, expecting, inner, fits, position = kernels.line_candidates(
        *walk, as_in_runs(frag_seg), frag_x, frag_y, has, ends, exp_pid, exp_seg, exp_inner)

    same = s[:, None] == frag_seg[None, :]
    near = (np.abs(x[:, None] - frag_x[None]) <= 1) & (np.abs(y[:, None] - frag_y[None]) <= 1)
    at_end = np.all(np.abs(np.stack([x, y], axis=1)[:, None, :] - ends[s]) <= 1, axis=2).any(axis=1)
    want_fits = (same & near).any(axis=1) | (~has[s] & at_end)
    first = {}
    for k, (p, s_) in enumerate(zip(exp_pid.tolist(), exp_seg.tolist())):
        first.setdefault((p, s_), k)
    want_exp = np.array([(p, s_) in first for p, s_ in zip(pid.tolist(), s.tolist())])
    want_inner = np.array([bool(exp_inner[first[(p, s_)]]) if (p, s_) in first else False
                           for p, s_ in zip(pid.tolist(), s.tolist())])
    order = np.lexsort((d, pid * 4 + (~want_exp) * 2 + ~want_inner))
    assert 0 < want_exp.sum() < len(s) and 0 < want_fits.sum() < len(s) and want_inner.any()
    assert (~has[s] & want_fits).any()  # a pair fitting by an endpoint
    for got, want in ((seg, s), (got_pid, pid), (dist, d), (expecting, want_exp), (inner, want_inner),
                      (fits, want_fits)):
        assert np.array_equal(got, want[order])
    sorted_p = pid[order]
    assert np.array_equal(position, [int((sorted_p[:k] == sorted_p[k]).sum()) for k in range(len(s))])


def test_stable_order_is_numpys_stable_argsort():
    rng = np.random.default_rng(6)
    wide = np.array([-2 ** 62, 2 ** 62, 0, 5, 5, -2 ** 62, 2 ** 63 - 1, -2 ** 63])  # a span past int64's range
    for keys in (rng.integers(0, 5, 1000), rng.integers(-10 ** 12, 10 ** 12, 1000), np.zeros(3, np.int64),
                 np.array([7]), np.zeros(0, np.int64), rng.integers(0, 2049, 3000), wide,
                 rng.integers(-2 ** 63, 2 ** 63 - 1, 3000)):
        assert np.array_equal(kernels.stable_order(keys.astype(np.int64)), np.argsort(keys, kind="stable"))


def test_the_per_segment_kernels_refuse_rows_out_of_segment_order():
    walk = neighbourhood_walk(np.array([[1.0, 1.0], [2.0, 2.0]]), np.array([[3.0, 1.0], [2.0, 3.0]]), 1.0, 4, 4)
    unsorted, xy = np.array([1, 0]), np.array([0, 0])
    ends = np.zeros((2, 2, 2), np.int64)
    with pytest.raises(ValueError, match="sorted by segment"):
        kernels.line_candidates(*walk, as_in_runs(unsorted), xy, xy, np.ones(2, bool), ends, xy, np.array([0, 1]),
                                xy > 0)
    with pytest.raises(ValueError, match="sorted by segment"):
        kernels.line_candidates(*walk, as_in_runs(np.array([0, 1])), xy, xy, np.ones(2, bool), ends, xy, unsorted,
                                xy > 0)


def test_unique_rows_is_numpys_unique_over_rows():
    from glconform.compare.keys import unique_rows
    rng = np.random.default_rng(7)
    for rows in (rng.integers(-3, 3, (500, 4)), rng.integers(-10 ** 12, 10 ** 12, (50, 2)), np.zeros((1, 3), np.int64),
                 np.zeros((0, 4), np.int64)):
        got, inverse = unique_rows(rows)
        want, want_inverse = np.unique(rows, axis=0, return_inverse=True)
        assert np.array_equal(got, want) and np.array_equal(inverse, want_inverse.reshape(-1))


def _sorted_by_segment(rng, n_rows, n_seg, *columns):
    seg = np.sort(rng.integers(0, n_seg, n_rows))
    return (seg,) + tuple(c(n_rows) for c in columns)


def test_column_groups_are_the_fragments_grouped_by_segment_and_major():
    rng = np.random.default_rng(8)
    n_seg = 12  # some segments without fragments
    seg, major, minor, use = _sorted_by_segment(rng, 300, 9, lambda k: rng.integers(-4, 30, k),
                                                lambda k: rng.integers(-3, 3, k), lambda k: rng.random(k) < 0.8)
    far = 1 << 30
    e_lo, e_hi, base, slot_group, g_slot, g_seg, lo, hi, used, every, frag_group = kernels.column_groups(
        as_in_runs(seg), major, minor, use, n_seg, far)
    groups = {}
    for i, key in enumerate(zip(seg.tolist(), major.tolist())):
        groups.setdefault(key, []).append(i)
    keys = sorted(groups)
    assert g_seg.tolist() == [s for s, _ in keys]
    for gi, key in enumerate(keys):
        rows = groups[key]
        assert (lo[gi], hi[gi]) == (minor[rows].min(), minor[rows].max())
        assert (used[gi], every[gi]) == (use[rows].any(), use[rows].all())
        assert all(frag_group[r] == gi for r in rows)
        s, m = key
        assert slot_group[base[s] + m - e_lo[s] + 1] == g_slot.tolist().index(g_slot[gi]) == gi
    for s in range(n_seg):
        mine = major[seg == s]
        if len(mine):
            assert (e_lo[s], e_hi[s]) == (mine.min(), mine.max())
            assert base[s + 1] - base[s] == mine.max() - mine.min() + 3  # a slot either side
            assert (slot_group[base[s]], slot_group[base[s + 1] - 1]) == (-1, -1)
        else:
            assert (e_lo[s], e_hi[s], base[s + 1] - base[s]) == (far, -far, 0)


def test_pairs_among_is_membership_of_the_kept_pairs():
    rng = np.random.default_rng(9)
    seg, pid = _sorted_by_segment(rng, 400, 20, lambda k: rng.integers(0, 50, k))
    key_seg, key_pid, kept = _sorted_by_segment(rng, 300, 20, lambda k: rng.integers(0, 50, k),
                                                lambda k: rng.random(k) < 0.7)
    got = kernels.pairs_among(seg, pid, as_in_runs(key_seg), as_in_runs(key_pid), kept, 50)
    want = {(s, p) for s, p, k in zip(key_seg.tolist(), key_pid.tolist(), kept.tolist()) if k}
    assert got.tolist() == [(s, p) in want for s, p in zip(seg.tolist(), pid.tolist())]
    assert got.any() and not got.all()


def test_column_totals_sum_the_weights_of_each_segment_and_column():
    rng = np.random.default_rng(10)
    seg, major, weight = _sorted_by_segment(rng, 500, 25, lambda k: rng.integers(-40, 40, k),
                                            lambda k: rng.integers(0, 3, k))
    got = kernels.column_totals(seg, major, weight)
    totals = {}
    for s, m, w in zip(seg.tolist(), major.tolist(), weight.tolist()):
        totals[s, m] = totals.get((s, m), 0) + w
    assert got.tolist() == [totals[s, m] for s, m in zip(seg.tolist(), major.tolist())]
    assert got.max() > 2  # columns held more than once
    with pytest.raises(ValueError, match="sorted by segment"):
        kernels.column_totals(seg[::-1].copy(), major, weight)


def test_correspondence_is_rule_1_written_out():
    """Per offset d: a fragment fails unless its shifted group holds its minor coordinate within one unit, or it lies
    just past an end (or its segment has no fragments) and within one unit of an end group (or endpoint pixel); an
    inner group fails without `need` fragments that may be its in the shifted column. Each segment takes the offset
    with the fewest failures, the first of OFFSETS on a tie."""
    rng = np.random.default_rng(10)
    n_seg, offsets = 8, np.array([0, 1, -1])
    e_seg, e_major, e_minor = _sorted_by_segment(rng, 120, 6, lambda k: rng.integers(0, 12, k),
                                                 lambda k: rng.integers(0, 4, k))
    use = rng.random(len(e_seg)) < 0.9
    e_lo, e_hi, base, slot_group, g_slot, g_seg, lo, hi, used, every, _ = kernels.column_groups(
        as_in_runs(e_seg), e_major, e_minor, use, n_seg, 1 << 30)
    inner = used & (rng.random(len(g_slot)) < 0.7)
    need = rng.integers(1, 3, len(g_slot))
    seg, m, n, x, y = _sorted_by_segment(rng, 200, n_seg, lambda k: rng.integers(-2, 15, k),
                                         lambda k: rng.integers(-1, 6, k), lambda k: rng.integers(0, 5, k),
                                         lambda k: rng.integers(0, 5, k))
    may_seg, may_m = _sorted_by_segment(rng, 250, n_seg, lambda k: rng.integers(-1, 14, k))
    has_e = np.bincount(e_seg, minlength=n_seg) > 0
    ends = rng.integers(0, 5, (n_seg, 2, 2))
    best, bad_a, bad_g = kernels.correspondence(seg, x, y, m, n, may_seg, may_m, e_lo, e_hi, base, slot_group, lo,
                                                hi, g_slot, g_seg, inner, need, has_e, ends, offsets)
    group = {(s, mj): (a, b) for s, mj, a, b in zip(g_seg.tolist(), (g_slot - base[g_seg] + e_lo[g_seg] - 1).tolist(),
                                                    lo.tolist(), hi.tolist())}
    keys = list(group)
    fills = {}
    for s, mj in zip(may_seg.tolist(), may_m.tolist()):
        fills[(s, mj)] = fills.get((s, mj), 0) + 1

    def near(s, mj, nn):
        return (s, mj) in group and group[(s, mj)][0] - 1 <= nn <= group[(s, mj)][1] + 1
    want_a, want_g, score = [], [], np.zeros((3, n_seg), int)
    for o, d in enumerate(offsets.tolist()):
        rows = []
        for s, mm, nn, xx, yy in zip(seg.tolist(), m.tolist(), n.tolist(), x.tolist(), y.tolist()):
            if has_e[s]:
                at_end = any(abs(mm - at) <= 1 and near(s, at, nn) for at in (e_hi[s], e_lo[s]))
            else:
                at_end = any(abs(xx - ends[s, k, 0]) <= 1 and abs(yy - ends[s, k, 1]) <= 1 for k in range(2))
            past = (s, mm - d) not in group and (mm - d in (e_hi[s] + 1, e_lo[s] - 1) or not has_e[s])
            rows.append(not (near(s, mm - d, nn) or (past and at_end)))
            score[o, s] += rows[-1]
        groups = [bool(inner[k]) and fills.get((s, mj + d), 0) < need[k] for k, (s, mj) in enumerate(keys)]
        for k, bad in enumerate(groups):
            score[o, keys[k][0]] += bad
        want_a.append(rows)
        want_g.append(groups)
    want_best = np.argmin(score, axis=0)
    assert best.tolist() == want_best.tolist() and len(set(want_best.tolist())) > 1
    assert bad_a.tolist() == [want_a[want_best[s]][i] for i, s in enumerate(seg.tolist())]
    assert bad_g.tolist() == [want_g[want_best[s]][k] for k, (s, _) in enumerate(keys)]
    assert 0 < sum(map(sum, want_g)) < 3 * len(keys) and any(fills.get(key) == 1 for key in keys)  # fills count


def test_widened_rgba8_is_the_interval_grown_by_its_terms_clipped_and_quantized():
    from glconform.compare.interpolation_kernels import widened_rgba8
    rng = np.random.default_rng(8)
    lo = np.ascontiguousarray(rng.uniform(-0.1, 1.1, (200, 4)))  # contiguous, as error_model passes them
    hi = lo + rng.uniform(0, 0.1, (200, 4))
    nominal, gradient = rng.uniform(0, 1, (200, 4)), rng.uniform(0, 0.05, (200, 4))
    lo[0, 0], gradient[1, 1], hi[2, 2], lo[3, 3] = np.nan, np.inf, np.inf, -np.inf
    position, size, relative, fixed = 0.25, 2048, 2.0 ** -21, 0.5 / 255
    got_lo, got_hi = widened_rgba8(lo, hi, nominal, gradient, position, size, relative, fixed)
    side = position * gradient + relative * (np.abs(nominal) + gradient * size)
    with np.errstate(invalid="ignore"):
        want_lo = np.floor(np.clip(lo - side - fixed, 0, 1) * 255).astype(np.int64)  # truncated
        want_hi = np.floor(np.clip(hi + side + fixed, 0, 1) * 255 + 0.5).astype(np.int64)  # rounded
    assert want_lo[0, 0] == np.iinfo(np.int64).min and want_hi[1, 1] == 255 and want_lo[3, 3] == 0
    assert np.array_equal(got_lo, want_lo) and np.array_equal(got_hi, want_hi)
    assert (want_lo != np.floor(np.clip(lo, 0, 1) * 255)).any()  # the terms matter here


def test_kept_by_segment_groups_the_kept_pairs_and_reads_who_else_fits_each_pixel():
    rng = np.random.default_rng(9)
    n, n_seg = 3000, 40
    pid = np.sort(rng.integers(0, 500, n))
    seg = rng.integers(0, n_seg, n)
    fits, kept = rng.random(n) < 0.6, rng.random(n) < 0.5
    act = np.isin(pid, np.flatnonzero(rng.random(500) < 0.8))  # the backend covers the pixel: one value per pixel
    hits = rng.integers(1, 4, int(kept.sum()))
    count_a = rng.integers(0, 5, 500)
    got = kernels.kept_by_segment(pid, seg, fits, act, kept, hits, count_a, n_seg)
    # written out: per kept pair the other covered pairs at its pixel that fit, then a stable sort by segment
    rows = np.flatnonzero(kept)
    others = np.array([int(np.sum(act & fits & (pid == pid[q]))) - int(fits[q]) for q in rows])
    movable = others >= 1
    keeps = np.where(movable, np.minimum(hits, np.maximum(count_a[pid[rows]] - others, 0)), hits)
    order = np.argsort(seg[rows], kind="stable")
    want = (seg[rows][order], pid[rows][order], hits[order], fits[rows][order], movable[order], keeps[order],
            np.searchsorted(seg[rows][order], np.arange(n_seg + 1)))
    for g, w in zip(got, want):
        assert np.array_equal(g, w)
    assert movable.any() and not movable.all() and (keeps < hits).any()
    with pytest.raises(ValueError):
        kernels.kept_by_segment(pid[::-1].copy(), seg, fits, act, kept, hits, count_a, n_seg)


@pytest.mark.parametrize("alpha_bits", [8, 0])
def test_pixel_facts_are_the_per_channel_differences_written_out(alpha_bits):
    from glconform.compare.pixels import pixel_facts
    from glconform.scene import Draw, Scene
    rng = np.random.default_rng(9)
    scene = Scene(id="facts", width=S, height=S, draws=(Draw("lines", ((0, 0, 0), (1, 1, 0))),),
                  clear_color=(0.2, 0.0, 1.0, 0.6))
    clear = [51, 0, 255, 153]  # round(255 * c)
    expected = rng.choice([0, 1, 51, 153, 254, 255], (S, S, 4)).astype(np.uint8)
    expected[:5] = clear  # pixels at the clear colour, and off it in alpha only
    expected[5] = clear[:3] + [7]
    actual = expected.copy()
    actual[::3, ::2] = rng.integers(0, 256, actual[::3, ::2].shape)
    actual[7, :4, 3] ^= 255  # alpha only
    f = pixel_facts(scene, expected, actual, alpha_bits=alpha_bits)
    channels = 4 if alpha_bits else 3
    for i, (e, a) in enumerate(zip(expected.reshape(-1, 4).tolist(), actual.reshape(-1, 4).tolist())):
        a_read = a[:3] + ([a[3]] if channels == 4 else [e[3]])  # no destination alpha: never compared
        assert f.expected[i].tolist() == e and f.actual[i].tolist() == a_read
        assert f.diff[i] == max(abs(x - y) for x, y in zip(e, a_read)), i
        assert f.covered_e[i] == (e != clear), i
        assert f.covered_a[i] == (a[:channels] != clear[:channels]), i
    assert f.expected.dtype == f.actual.dtype == f.diff.dtype == np.int16
    assert f.diff.max() == 255 and 0 < f.covered_e.sum() < S * S and f.alpha_compared == (channels == 4)
