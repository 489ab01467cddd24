"""The frame loop's bookkeeping kernels against their NumPy forms, and settled cells
leaving a frame's iterations (the raster kernel is tested against its reference in
test_render.py)."""
import numpy as np
import pytest

from lbganim.video.animate import AnimateParams
from lbganim.kernels import frame as F

from helpers import half_moving_clip, ratio_to_still, rho_of, run


def unsettled_numpy(xy0, ids0, xy1, ids1, threshold):
    order = np.argsort(ids0, kind="stable")
    sid = ids0[order]
    pos = np.clip(np.searchsorted(sid, ids1), 0, max(len(sid) - 1, 0))
    found = (sid[pos] == ids1) if len(sid) else np.zeros(len(ids1), bool)
    moved = ~found
    if found.any():
        d = xy1[found] - xy0[order][pos[found]]
        moved[found] = np.hypot(d[:, 0], d[:, 1]) > threshold
    return np.concatenate([xy1[moved], xy0[~np.isin(ids0, ids1)]])


@pytest.mark.parametrize("spread", [3, 10**12])  # dense id range, and one that needs a sort
def test_unsettled_and_unique_ids_match_numpy(rng, spread):
    for n in (0, 1, 2, 50, 400):
        ids0 = rng.choice(max(spread * n, 4), n, replace=False).astype(np.int64) + 7
        xy0 = rng.random((n, 2)) * 50
        keep = rng.random(n) < 0.8
        born = ids0.max(initial=0) + 1 + np.arange(5)
        ids1 = np.concatenate([ids0[keep], born]).astype(np.int64)
        xy1 = np.concatenate([xy0[keep] + rng.normal(0, 0.3, (int(keep.sum()), 2)), rng.random((5, 2))])
        p = rng.permutation(len(ids1))
        ids1, xy1 = ids1[p], xy1[p]
        want = unsettled_numpy(xy0, ids0, xy1, ids1, 0.25)
        assert np.array_equal(F.unsettled(xy0, ids0, xy1, ids1, 0.25), want)
        assert F.ids_unique(ids0) and F.ids_unique(ids1)
        if n > 1:
            dup = ids1.copy()
            dup[-1] = dup[0]
            assert not F.ids_unique(dup)


def test_settled_cells_leave_the_frame_iterations():
    frames, flow = half_moving_clip(n=5)
    every = run(frames, flow, AnimateParams(freeze_threshold=0.0))
    settled = run(frames, flow, AnimateParams())
    for a, b, f in zip(every[1:], settled[1:], frames[1:]):
        share = a.active / len(a.result.xy)
        # without freezing every active cell is computed in every iteration
        assert a.recomputed == pytest.approx(share, abs=0.02)
        # settled cells drop out (on this small clip of a few hundred dots: 5-10 % fewer
        # cells; 60 % of the cells' passes on a 1280x720 pan with 20k dots)
        assert b.recomputed < a.recomputed - 0.01, (b.recomputed, a.recomputed, share)
        # and the frame ends as close to its still's tone
        rb, _ = ratio_to_still(b.result, rho_of(f))
        ra, _ = ratio_to_still(a.result, rho_of(f))
        assert rb <= 1.1 * ra + 0.05, (rb, ra)


def test_frames_start_from_the_last_frames_neighbours(monkeypatch):
    """A frame's first cell pass starts from the previous frame's neighbour lists (a search
    from nothing costs about a fifth more a cell), the lists of the dots an active set left
    alone included; the frames are the same bit for bit as without the lists."""
    from lbganim.kernels import voronoi as V
    from lbganim.stipple import Stippler
    from lbganim.video.animate import Animator

    frames, flow = half_moving_clip(n=5)
    passes = []  # per frame, per pass: the share of the visited cells with a list
    compute_stats, frame = Stippler.compute_stats, Animator.frame

    def recording(self, sites=None):
        known = self._cand if self._cand is not None else self._neighbours
        visit = np.arange(len(self.xy)) if sites is None else np.flatnonzero(sites)
        passes[-1].append(0.0 if known is None else float(np.mean(known[visit, 0] != V.UNKNOWN)))
        return compute_stats(self, sites)

    def framing(self, *args, **kwargs):
        passes.append([])
        return frame(self, *args, **kwargs)

    monkeypatch.setattr(Stippler, "compute_stats", recording)
    monkeypatch.setattr(Animator, "frame", framing)
    with_lists = [res.result for res in run(frames, flow)]
    assert passes[0][0] == 0.0  # frame 0 is a still from one point
    for k, shares in enumerate(passes[1:], 1):
        assert len(shares) >= 3 and min(shares) > 0.95, (k, shares)

    monkeypatch.setattr(Stippler, "neighbour_cache", lambda self: None)
    passes.clear()
    without = [res.result for res in run(frames, flow)]
    assert all(shares[0] == 0.0 for shares in passes)  # each frame searched from nothing
    for a, b in zip(with_lists, without):
        assert np.array_equal(a.xy, b.xy) and np.array_equal(a.id, b.id)
