"""Work done ahead of the stippler (lbganim.video.animate.prepare_frames, on the prefetch thread of
lbganim.video.pipeline.render_animation) gives the same frames as the same work done in turn."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lbganim.video.active import ActiveGrid
from lbganim.video.animate import AnimateParams, Animator, Motion, prepare_frames
from lbganim.flow import make_flow
from lbganim.io.points import load_points
from lbganim.video.pipeline import POINTS_NAME, render_animation

from helpers import CLIP_H as H, CLIP_SP as SP, CLIP_W as W, DP, make_clip, translate


class InTurn(Animator):
    """An animator that prepares nothing ahead: every frame's motion is computed when it
    is stippled."""

    def ahead(self, *args):
        return None


def clip(n=9, cut_at=5):
    return make_clip(translate(1.5, 0.7), n, cut_at=cut_at)


def render(tmp_path, name, animator, frames, prefetch):
    pdir = tmp_path / name
    render_animation(enumerate(frames), animator, [], fps=24.0, size=(W, H), points_dir=pdir,
                     prefetch=prefetch)
    return [load_points(pdir / POINTS_NAME.format(k)) for k in range(len(frames))]


def assert_same(runs):
    first = runs[0]
    for other in runs[1:]:
        assert len(other) == len(first)
        for a, b in zip(first, other):
            assert sorted(a) == sorted(b)
            for key in a:
                assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


def test_prefetch_thread_and_in_turn_give_identical_points_files(tmp_path):
    """A clip with a scene cut: frames prepared on the prefetch thread (whose motion may
    be computed on the previous shot's grid, or none yet), in turn on the main thread
    (prefetch 0) and with no work ahead at all give the same points files."""
    frames = clip()
    flow = make_flow("dis-fast")
    runs = [render(tmp_path, "thread", Animator(SP, DP, AnimateParams(), flow), frames, 2),
            render(tmp_path, "turn", Animator(SP, DP, AnimateParams(), flow), frames, 0),
            render(tmp_path, "none", InTurn(SP, DP, AnimateParams(), flow), frames, 2)]
    assert_same(runs)
    # the cut happened (a new shot's grid) and the dots moved with the content
    ids = [set(p["id"].tolist()) for p in runs[0]]
    assert not ids[5] & ids[4] and len(ids[3] & ids[4]) > 0.9 * len(ids[4])


def test_colour_prefetch_thread_and_in_turn_give_identical_points_files(tmp_path):
    from lbganim.colour import ColourAnimator, ColourParams

    frames = [np.repeat(f[..., None], 3, axis=2) for f in clip(n=5, cut_at=None)]
    flow = make_flow("dis-fast")

    def anim():
        return ColourAnimator(ColourParams(colors="cmyk"), SP.replace(size=5.0), DP, AnimateParams(), flow)

    assert_same([render(tmp_path, "thread", anim(), frames, 2), render(tmp_path, "turn", anim(), frames, 0)])


def test_motion_is_used_only_on_its_own_grid():
    """A frame's Motion prepared ahead is used when it was made on the frame's grid from
    the previous frame (then the frame is as if computed in turn), and is computed again
    when it was made on another grid (a shot before a cut, a wrong spacing)."""
    frames = clip(n=4, cut_at=None)
    flow = make_flow("dis-fast")
    prepared = [p for _, p in prepare_frames(enumerate(frames), InTurn(SP, DP, AnimateParams(), flow))]
    assert all(p.motion is None for p in prepared)

    def follow(motion_of):
        anim = Animator(SP, DP, AnimateParams(), flow)
        out = [anim.frame(k, prepared=prepared[k]).result for k in range(3)]
        p = prepared[3]
        return out + [anim.frame(3, prepared=dataclasses.replace(p, motion=motion_of(anim, p))).result]

    def own(anim, p):
        return anim.ahead(prepared[2].grey_u8, p.grey_u8, p.flow, 3)

    def other_grid(anim, p):
        grid = ActiveGrid(W, H, 1.7 * anim.grid.spacing)
        return anim.motion(prepared[2].grey_u8, p.grey_u8, p.flow, 3, grid)

    def tampered(anim, p):  # the right grid, but no flow: it is used, so the dots stay
        m = own(anim, p)
        return dataclasses.replace(m, flow=np.zeros_like(m.flow), coarse_flow=np.zeros_like(m.coarse_flow))

    seen = []

    def recording(make):
        def motion_of(anim, p):
            m = make(anim, p)
            seen.append((m.grid == (W, H, anim.grid.spacing),
                         m.coarse_grey.shape == anim.grid.reference.shape))
            return m
        return motion_of

    in_turn = follow(lambda anim, p: None)
    for make in (own, other_grid):
        got = follow(recording(make))
        for a, b in zip(in_turn, got):
            assert np.array_equal(a.xy, b.xy) and np.array_equal(a.id, b.id)
            assert np.array_equal(a.diameter, b.diameter)
    assert seen == [(True, True), (False, False)]  # the right grid, then another one
    changed = follow(tampered)[3]
    assert not (np.array_equal(changed.xy, in_turn[3].xy) and np.array_equal(changed.id, in_turn[3].id))


@pytest.mark.parametrize("noise", [0.0, 0.024])
def test_prepared_motion_matches_the_one_computed_when_stippled(noise):
    """prepare_frames run in turn (so the grid is known) attaches every later frame's
    Motion; it is the one the frame would compute."""
    frames = clip(n=4, cut_at=None)
    flow = make_flow("dis-fast")
    anim = Animator(SP, DP, AnimateParams(motion_noise=noise), flow)
    prev = None
    for k, p in prepare_frames(enumerate(frames), anim):
        if k == 0:
            assert p.motion is None  # no grid before the first frame converged
        else:
            m = p.motion
            assert isinstance(m, Motion) and m.prev_grey is prev and m.grid[2] == anim.grid.spacing
            again = anim.motion(prev, p.grey_u8, p.flow, k, anim.grid)
            for f in ("flow", "coarse_flow", "coarse_grey", "coarse_darkness"):
                assert np.array_equal(getattr(m, f), getattr(again, f)), f
        anim.frame(k, prepared=p)
        prev = p.grey_u8


@pytest.mark.parametrize("model", ["constant", "variance"])
def test_density_tables_made_ahead_are_the_stipplers_own(rng, model):
    """The prefix tables an animation makes on its prefetch thread (serial kernel) are
    those the stippler would make (parallel kernel), and a stippler given them runs the
    same."""
    from lbganim.stipple import Stippler, density_tables

    rho = (0.1 + 0.8 * rng.random((H, W))).astype(np.float32)
    sp = SP.replace(size_model=model, max_iterations=6)
    ahead = density_tables(rho, sp, parallel=False)
    own = Stippler(rho, sp)
    assert np.array_equal(ahead, own.tables) and np.array_equal(ahead, density_tables(rho, sp))
    a, b = own.run(), Stippler(rho, sp, tables=ahead).run()
    for key in ("xy", "id", "diameter"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert Animator(sp, DP, AnimateParams(), make_flow("dis-fast")).tables_of(rho).shape == own.tables.shape
    assert Animator(SP.replace(size_model="map", size_map="x.png"), DP, AnimateParams(),
                    make_flow("dis-fast")).tables_of(rho) is None  # its map is read by the stippling


def test_table_pool_reuses_an_array_only_once_nothing_else_holds_it(rng):
    """The prefix tables of consecutive frames go into the memory of earlier frames' tables
    once those are dropped (fresh pages cost more than the sums), never into tables still
    held (a frame being stippled, one queued ahead, or a view of them); the tables are
    those of density_tables, bit for bit, whatever array they were written into."""
    from lbganim.stipple import density_tables
    from lbganim.stipple.cells import TablePool

    pool = TablePool(size=3)
    rhos = [(0.1 + 0.8 * rng.random((H, W))).astype(np.float32) for _ in range(6)]
    held = [pool.tables(rhos[0], SP), pool.tables(rhos[1], SP)]
    view = held[1][2:5]
    assert held[0] is not held[1]
    third = pool.tables(rhos[2], SP)
    assert not any(third is a for a in held)
    for k, t in enumerate([*held, third]):
        assert np.array_equal(t, density_tables(rhos[k], SP))
    address = held[0].__array_interface__["data"][0]
    del held[0]
    again = pool.tables(rhos[3], SP)  # the first frame's array, free now
    assert again.__array_interface__["data"][0] == address
    assert np.array_equal(again, density_tables(rhos[3], SP))
    del held, third
    # the second frame's array is still held through a view of it: not handed out
    fourth = pool.tables(rhos[4], SP)
    assert not np.shares_memory(fourth, view) and not np.shares_memory(fourth, again)
    assert np.array_equal(view, density_tables(rhos[1], SP)[2:5])
    # a new frame size (a new shot) gets arrays of its own; the pool keeps at most `size`
    small = pool.tables(rhos[5][: H // 2], SP)
    assert small.shape[0] == H // 2 and len(pool._arrays) <= 3


class Stop(Exception):
    pass


def test_points_files_stop_where_the_render_stops(tmp_path):
    """A render stopped at a frame (``before_write`` raises there, as a shot task whose
    render has ended does) keeps the files of the frames before it, equal to a whole
    render's, and writes none after it."""
    frames = clip(n=7, cut_at=None)
    flow = make_flow("dis-fast")
    whole = render(tmp_path, "whole", Animator(SP, DP, AnimateParams(), flow), frames, 2)

    def stop_at_4(n):
        if n == 4:
            raise Stop

    pdir = tmp_path / "stopped"
    with pytest.raises(Stop):
        render_animation(enumerate(frames), Animator(SP, DP, AnimateParams(), flow), [], fps=24.0,
                         size=(W, H), points_dir=pdir, before_write=stop_at_4)
    assert sorted(p.name for p in pdir.glob("frame_*.npz")) == [POINTS_NAME.format(k) for k in range(4)]
    assert_same([[load_points(pdir / POINTS_NAME.format(k)) for k in range(4)], whole[:4]])
    assert not list(pdir.glob(".*.part*"))  # no temporary file left behind
