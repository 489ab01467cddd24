"""Shots (lbganim.video.shots): the cut detector, and that a shot renders the same on its own.

The detector must be causal, so the sequential frame loop (online) and a pre-pass over the
input (lbganim.video.distributed) find the same cuts; and a shot's ids and randomness must come from
the seed and its first frame, so a shot rendered without the frames before it gives exactly
the frames the sequential loop gives.
"""
from __future__ import annotations

import numpy as np
import pytest

from lbganim.video.animate import AnimateParams, Animator
from lbganim.errors import LbganimError
from lbganim.flow import make_flow
from lbganim.params import DensityParams, StippleParams
from lbganim.video.shots import (SHOT_STRIDE, THUMB_WIDTH, CutDetector, cut_score, detect_cuts, shots_from_cuts,
                           thumbnail)

from naive import cut_score_reference
from helpers import make_clip, rotate, translate, zoom

SP, DP, AP = StippleParams(size=3.0), DensityParams(), AnimateParams()


def cut_clip(lengths=(4, 3, 5), motion=translate(1.5, 0.7)):
    """Grey frames of unrelated textures, one per shot, each moving; the cut frame numbers."""
    frames, cuts = [], []
    for s, n in enumerate(lengths):
        if frames:
            cuts.append(len(frames))
        frames += make_clip(motion, n, seed=s + 1)
    return frames, cuts


def test_cut_score_matches_reference(rng):
    a = rng.random((9, 13)).astype(np.float32)
    b = np.clip(a + rng.normal(0, 0.3, a.shape), 0, 1).astype(np.float32)
    assert cut_score(a, b) == pytest.approx(cut_score_reference(a, b), abs=1e-6)
    assert cut_score(a, a) == 0.0
    # known answers: flat pictures 0.3 apart differ in tone only; a flat picture after a
    # checkerboard of 0.2 / 0.6 lies 0.2 outside each 3x3 range of the other, on every pixel
    assert cut_score(np.full((4, 5), 0.2, np.float32), np.full((4, 5), 0.5, np.float32)) == 0.0
    board = np.where(np.indices((4, 6)).sum(0) % 2 == 0, 0.2, 0.6).astype(np.float32)
    assert cut_score(board, np.full((4, 6), 0.4, np.float32)) == pytest.approx(0.1)


def test_thumbnail_size_and_range():
    g = np.zeros((120, 160), np.uint8)
    g[:, 80:] = 255
    t = thumbnail(g)
    assert t.shape == (48, THUMB_WIDTH) and t.dtype == np.float32
    assert t[:, :31].max() == 0.0 and t[:, 33:].min() == 1.0
    assert thumbnail(np.zeros((10, 20), np.uint8)).shape == (10, 20)  # never enlarged


@pytest.mark.parametrize("motion", [translate(1.5, 0.7), translate(-3.0, 2.0), zoom(1.03), zoom(0.97),
                                    rotate(2.0)])
def test_motion_is_no_cut(motion):
    frames = make_clip(motion, 6)
    cuts, n = detect_cuts(enumerate(frames), AP)
    assert cuts == [] and n == 6
    det = CutDetector.from_params(AP)
    scores = [det.update(f)[1] for f in frames][1:]
    assert max(scores) < AP.scene_cut / 3  # far from the threshold


@pytest.mark.parametrize("motion", [translate(6.0, 2.0), translate(-15.0, 5.0), translate(0.0, 12.0)])
def test_a_pan_faster_than_a_thumbnail_pixel_a_frame_is_no_cut(motion):
    """A pan of 2.4-6 thumbnail pixels a frame (6-15 px on these 160 px frames; 50-120 px
    at 1280 wide) left each frame's 3x3 ranges, and with no history for the ratio test
    every frame of it was a cut. Aligned by the global shift it scores as a slow pan; a
    cut inside it is still found, in dim footage too."""
    frames = make_clip(motion, 6)
    det = CutDetector.from_params(AP)
    scores = [det.update(f)[1] for f in frames][1:]
    assert max(scores) < AP.scene_cut / 3, scores
    for lo, hi in ((0.0, 1.0), (0.15, 0.3)):
        frames, cuts = cut_clip((3, 4), motion=motion)
        assert detect_cuts(enumerate(dim(frames, lo, hi)), AP)[0] == cuts == [3]


def test_hard_cuts_found_and_ratio_rule(monkeypatch):
    frames, cuts = cut_clip((4, 3, 5, 2))
    assert detect_cuts(enumerate(frames), AP)[0] == cuts
    # the ratio rule on given scores: scores of 0.02 build the shot's median; 0.05 passes the
    # threshold (0.04) but not 4x the median; 0.3 does, and the history restarts after it
    scores = iter([0.02, 0.02, 0.02, 0.02, 0.05, 0.3, 0.05])
    monkeypatch.setattr("lbganim.video.shots.cut_score", lambda a, b: next(scores))
    det = CutDetector.from_params(AP)
    flat = np.full((48, 64), 128, np.uint8)
    out = [det.update(flat) for _ in range(8)]
    assert [c for c, _ in out] == [False, False, False, False, False, False, True, True]


def dim(frames, lo, hi):
    """The frames' grey mapped into [lo, hi]: a dim, low-contrast shot."""
    return [np.uint8(np.clip(lo + (hi - lo) * f.astype(np.float32) / 255.0, 0, 1) * 255 + 0.5) for f in frames]


@pytest.mark.parametrize("lo, hi", [(0.1, 0.35), (0.15, 0.3), (0.6, 0.85)])
def test_low_contrast_cut_is_found_and_its_motion_is_no_cut(lo, hi, rng):
    """The same cut between unrelated textures at a quarter of the contrast (mid-to-dark
    grey footage) scored 0.02-0.03 in grey units, under the threshold; in units of the
    picture's contrast it scores as at full contrast, and the motion stays far below."""
    frames, cuts = cut_clip((5, 5), motion=translate(3.0, 1.0))
    frames = dim(frames, lo, hi)
    assert detect_cuts(enumerate(frames), AP)[0] == cuts
    det = CutDetector.from_params(AP)
    scores = [det.update(f)[1] for f in frames][1:]
    assert max(s for k, s in enumerate(scores, 1) if k not in cuts) < AP.scene_cut / 3
    # the reference agrees with the contrast scaling, and flat pictures' noise is no cut
    a = thumbnail(frames[0])
    b = thumbnail(frames[-1])
    assert cut_score(a, b) == pytest.approx(cut_score_reference(a, b), abs=1e-6)
    flat = [np.uint8(np.clip(60 + rng.normal(0, 2.0, (120, 160)), 0, 255)) for _ in range(6)]
    assert detect_cuts(enumerate(flat), AP)[0] == []


def test_fade_is_no_cut_but_a_cut_to_black_is():
    """A fade to a quarter of the ink in 12 frames (0.06 grey a frame) and an exposure change
    keep the shot; a hard cut from a picture to black does not."""
    pic = make_clip(translate(0.0, 0.0), 1, seed=3)[0].astype(np.float32) / 255.0
    fade = [np.uint8(np.clip(1.0 - (1.0 - pic) * (1.0 - 0.75 * t / 11), 0, 1) * 255 + 0.5)
            for t in range(12)]
    assert detect_cuts(enumerate(fade), AP)[0] == []
    brighter = np.uint8(np.clip(pic * 0.8 + 0.15, 0, 1) * 255 + 0.5)
    assert detect_cuts(enumerate([fade[0], brighter]), AP)[0] == []
    black = np.zeros_like(fade[0])
    assert detect_cuts(enumerate([fade[0], fade[1], black]), AP)[0] == [2]


@pytest.fixture(scope="module")
def sequential():
    """A clip of three shots and its sequential render: (frames, cuts, FrameResults, state keys)."""
    frames, cuts = cut_clip((4, 3, 5))
    anim = Animator(SP, DP, AP, make_flow("dis-fast"))
    return frames, cuts, [anim.frame(t, f) for t, f in enumerate(frames)], anim.state().keys()


def test_online_detector_equals_prepass_and_restore(sequential):
    """The Animator's online decisions are the pre-pass's; a detector restored from its state
    after any frame decides the rest the same way."""
    frames, cuts, results, _ = sequential
    assert [t for t, fr in enumerate(results) if fr.cut] == cuts == detect_cuts(enumerate(frames), AP)[0]
    ref = CutDetector.from_params(AP)
    states = []
    for f in frames:
        ref.update(f)
        states.append(ref.state())
    for k in (2, 4, 6):
        det = CutDetector.from_params(AP)
        det.restore(states[k], frames[k])
        assert [det.update(f)[0] for f in frames[k + 1:]] == [t in cuts for t in range(k + 1, len(frames))]


def test_given_cut_overrides_the_detector():
    frames = make_clip(translate(1.5, 0.7), 5)
    anim = Animator(SP, DP, AP, make_flow("dis-fast"))
    out = [anim.frame(t, f, cut=(t == 2)) for t, f in enumerate(frames)]
    assert [fr.cut for fr in out] == [False, False, True, False, False]
    assert out[2].result.id.min() >= 2 * SHOT_STRIDE
    assert out[3].advected > 0 and np.isin(out[3].result.id, out[2].result.id).mean() > 0.9


def test_shot_alone_equals_the_sequential_frames(sequential):
    """Every shot rendered by a fresh Animator from its first frame equals the sequential run,
    bit for bit; ids start at first_frame * 2**32 and never repeat across the video."""
    frames, cuts, results, keys = sequential
    seq = [fr.result for fr in results]
    shots = shots_from_cuts(cuts, len(frames))
    assert [(s.first, s.count) for s in shots] == [(0, 4), (4, 3), (7, 5)]
    for shot in shots:
        alone = Animator(SP, DP, AP, make_flow("dis-fast"))
        for t in range(shot.first, shot.end):
            r = alone.frame(t, frames[t]).result
            for k in ("xy", "diameter", "id"):
                assert np.array_equal(getattr(r, k), getattr(seq[t], k)), (t, k)
            assert alone.state().keys() == keys
        ids = np.concatenate([seq[t].id for t in range(shot.first, shot.end)])
        assert ids.min() >= shot.first * SHOT_STRIDE and ids.max() < shot.end * SHOT_STRIDE
    firsts = [set(seq[s.first].id.tolist()) for s in shots]
    assert not (firsts[0] & firsts[1]) and not (firsts[1] & firsts[2])


def test_shots_from_cuts_and_bad_lists():
    assert [(s.first, s.end) for s in shots_from_cuts([3, 5], 9)] == [(0, 3), (3, 5), (5, 9)]
    assert [(s.first, s.count) for s in shots_from_cuts([], 4)] == [(0, 4)]
    with pytest.raises(LbganimError):
        shots_from_cuts([9], 9)
