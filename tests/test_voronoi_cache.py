"""Cell searches started from cached neighbour lists give the cells of a search from nothing."""

import numba
import numpy as np
import pytest

from lbganim.kernels import voronoi as V
from lbganim.params import StippleParams
from lbganim.stipple import NeighbourCache, Stippler

from helpers import smooth_noise
from naive import voronoi_neighbours_bruteforce

K = V.MAX_NEIGHBOURS
NONE = np.empty((0, K), np.int32)


def kernel(st, xy, cand=NONE, record=False):
    """(stats, neighbours) of the cells of ``xy`` on the stippler's density."""
    st.set_points(xy)
    grid = st._buckets()
    order = grid[4]
    n = len(xy)
    stats = np.empty((n, V.N_STATS))
    found = np.empty((n, K), np.int32) if record else NONE
    V.cell_stats_cached(st.xy, float(st.width), float(st.height), grid, st.tables, int(st.params.supersampling), False, cand, found, order,
                        min(n, 8 * numba.get_num_threads()), stats)
    return stats, found


def assert_same_cells(a, b):
    """The same cells bit for bit: each vertex is recomputed from the two lines that meet
    there, so the order the cuts came in (which the candidate lists decide) leaves no trace."""
    assert a.shape == b.shape
    bad = np.flatnonzero((a != b).any(axis=1))
    assert len(bad) == 0, (f"{len(bad)} cells differ, e.g. cell {bad[0]}: {a[bad[0]]} against {b[bad[0]]}"
                           if len(bad) else "")


def lists(found):
    """Neighbour sets per cell from the kernel's lists (None where unknown)."""
    out = []
    for row in found:
        if row[0] == V.UNKNOWN:
            out.append(None)
            continue
        end = np.flatnonzero(row == -1)
        out.append(set(row[: end[0] if len(end) else K].tolist()))
    return out


def test_recorded_neighbours_are_the_voronoi_neighbours(rng):
    rho = smooth_noise(rng, 40, 56)
    st = Stippler(rho, StippleParams())
    xy = rng.random((40, 2)) * (56, 40)
    _, found = kernel(st, xy, record=True)
    long_edges = voronoi_neighbours_bruteforce(xy, 56, 40)
    any_edge = voronoi_neighbours_bruteforce(xy, 56, 40, min_edge=-1.0)
    assert sum(map(len, long_edges)) > 4 * len(xy)
    for got, want, most in zip(lists(found), long_edges, any_edge):
        # an edge a rounding error long may be listed or not; none longer is missed
        assert want <= got <= most


@pytest.mark.parametrize("move", [0.05, 0.5, 3.0, 30.0])
def test_cached_search_equals_search_from_nothing_after_moves(rng, move):
    """Last pass's neighbours as candidates, points moved by up to ``move`` px (up to
    several point spacings: the candidates are then mostly wrong)."""
    rho = smooth_noise(rng, 90, 120)
    st = Stippler(rho, StippleParams())
    xy = rng.random((600, 2)) * (120, 90)
    _, found = kernel(st, xy, record=True)
    moved = np.clip(xy + rng.uniform(-move, move, xy.shape), 0, (120, 90))
    ref, _ = kernel(st, moved)
    got, _ = kernel(st, moved, cand=found)
    assert_same_cells(got, ref)


def test_any_candidate_lists_give_the_exact_cells(rng):
    rho = smooth_noise(rng, 60, 60)
    st = Stippler(rho, StippleParams())
    n = 300
    xy = rng.random((n, 2)) * 60
    ref, _ = kernel(st, xy)
    random_lists = rng.integers(0, n, (n, K)).astype(np.int32)
    random_lists[np.arange(n), rng.integers(0, K, n)] = -1  # some end early
    empty = np.full((n, K), -1, np.int32)  # validation alone, from the domain rectangle
    unknown = np.full((n, K), -1, np.int32)
    unknown[::2, 0] = V.UNKNOWN  # every other cell falls back to the search from nothing
    for cand in (random_lists, empty, unknown):
        got, _ = kernel(st, xy, cand=cand)
        assert_same_cells(got, ref)


def test_cached_search_with_coincident_and_clustered_sites(rng):
    rho = np.ones((32, 32), np.float32)
    st = Stippler(rho, StippleParams())
    xy = np.concatenate([rng.random((60, 2)) * 5 + 1, rng.random((8, 2)) * 32, [[20.0, 20.0]] * 2])
    _, found = kernel(st, xy, record=True)
    ref, _ = kernel(st, xy)
    got, _ = kernel(st, xy, cand=found)
    assert_same_cells(got, ref)
    assert got[-1, V.AREA] == 0 and got[-2, V.AREA] > 0  # the lower index owns the cell


def test_iterations_with_splits_and_removals_use_exact_cells(rng):
    """Through LBG iterations (ids and indices change by splits and removals) every pass
    of the caching stippler equals a search from nothing on the same points, and the
    whole run equals one that never caches."""
    rho = smooth_noise(rng, 80, 100)
    p = StippleParams(size=2.5, max_iterations=12)
    cached, plain = Stippler(rho, p), Stippler(rho, p)
    plain.cache_neighbours = False
    for st in (cached, plain):
        st.init_random(50)
    changes = 0
    for k in range(10):
        lower, upper = p.hysteresis(k)
        had_lists = cached._cand is not None
        got = cached.compute_stats()
        ref, _ = kernel(Stippler(rho, p), cached.xy)
        assert_same_cells(got, ref)
        assert had_lists == (k > 0)
        s, r, _ = cached.step(lower, upper)
        plain.step(lower, upper)
        changes += s + r
        assert np.array_equal(cached.ids, plain.ids)
        np.testing.assert_allclose(cached.xy, plain.xy, rtol=0, atol=1e-9)
    assert changes > 100  # the run did split and remove


def test_lists_carried_to_another_frame_by_id(rng):
    rho = smooth_noise(rng, 70, 90)
    p = StippleParams(size=3.0, max_iterations=8, refine_iterations=0, settle_iterations=0,
                      relax_iterations=1)
    st = Stippler(rho, p)
    st.run()
    cache = st.neighbour_cache()
    assert isinstance(cache, NeighbourCache) and len(cache.ids) == len(st.xy)
    # the next frame: points moved, some gone, the rest in another order, one new id
    keep = rng.permutation(len(st.xy))[: len(st.xy) * 3 // 4]
    xy = np.clip(st.xy[keep] + rng.normal(0, 0.7, (len(keep), 2)), 0, (90, 70))
    ids = st.ids[keep].copy()
    xy, ids = np.vstack([xy, [[45.0, 35.0]]]), np.append(ids, st.next_id)
    nxt = Stippler(rho, p)
    nxt.set_points(xy, ids, neighbours=cache)
    assert nxt._cand[-1, 0] == V.UNKNOWN  # a new id has no list
    assert np.count_nonzero(nxt._cand[:, 0] >= 0) > len(keep) // 2
    got = nxt.compute_stats()
    ref, _ = kernel(Stippler(rho, p), xy)
    assert_same_cells(got, ref)


def test_cached_results_do_not_depend_on_the_thread_count(rng):
    rho = smooth_noise(rng, 64, 80)
    st = Stippler(rho, StippleParams())
    xy = rng.random((500, 2)) * (80, 64)
    _, found = kernel(st, xy, record=True)
    moved = np.clip(xy + rng.normal(0, 0.5, xy.shape), 0, (80, 64))
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a, fa = kernel(st, moved, cand=found, record=True)
    finally:
        numba.set_num_threads(n0)
    b, fb = kernel(st, moved, cand=found, record=True)
    assert np.array_equal(a, b) and lists(fa) == lists(fb)


def test_prefetch_compiles_for_the_kernels_arrays_and_changes_nothing():
    """The prefetch hint on 2-d and 3-d arrays of the kernels' types: it compiles, and
    leaves the arrays and the values read after it as they were."""
    from numba import njit

    from lbganim.kernels._prefetch import prefetch

    @njit
    def read_after_prefetch(a, i, j):
        prefetch(a, i, j)
        return a[i, j] if a.ndim == 2 else a[i, j, 0]

    for a in (np.arange(12.0).reshape(3, 4), np.arange(24, dtype=np.int32).reshape(2, 3, 4),
              np.arange(6, dtype=np.int64).reshape(3, 2)):
        before = a.copy()
        assert read_after_prefetch(a, 1, 1) == (a[1, 1] if a.ndim == 2 else a[1, 1, 0])
        assert np.array_equal(a, before)
