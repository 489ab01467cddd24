"""Shots: the hard-cut detector and the shot list, one source of cuts for every render.

A scene cut ends a shot: the next frame re-converges from one point instead of following
the dots (paper 4.3 carries dots only where the content moves). Shots are independent of
each other, which is what lets a render farm them out (:mod:`lbganim.video.distributed`), so
the detector must give the same cuts whether it runs online in the sequential frame loop
or as a pre-pass over the whole input. It is *causal* (a frame's decision depends on the
frames up to it only) and cheap: it works on a small grey thumbnail and needs no flow.

**Score.** Both frames are shrunk (area average) to :data:`THUMB_WIDTH` pixels wide. A
thumbnail pixel of the new frame that lies inside the [min, max] range of the previous
frame's 3x3 neighbourhood is explained by motion of up to one thumbnail pixel (the
downscale factor in input pixels: 15 px on a 960-wide video), and a faster pan by the
global shift that phase correlation finds between the thumbnails; what lies outside is the
score, the mean distance outside that range, averaged over both directions, in grey
units (0..1) at a thumbnail contrast of :data:`CONTRAST_REF` (a dimmer, flatter pair's
distance is scaled up to it, at most :data:`CONTRAST_GAIN_MAX` times). The new thumbnail's mean and contrast are matched to the previous one's
first, so a fade or an exposure change is no cut (a 12-frame fade to a quarter of the
ink scored 0.06 a frame before, above the threshold). Measured: translations, rotations and zooms of textures 0.0004-0.011, real
footage (a highway drive, a crowd) at most 0.002, unrelated textures or scenes 0.11-0.23.

**Decision.** A cut when the score exceeds ``scene_cut`` and ``scene_cut_ratio`` times the
median of the recent scores of the current shot (a steady fast pan scores high on every
frame and is no cut). The history restarts at every cut, so the detector's state at the
first frame of a shot depends on that frame alone: a shot can be rendered without the
frames before it, with the same decisions.

**Ids and randomness of a shot.** A shot whose first frame has input index ``f`` starts
with ``next_id = f * SHOT_STRIDE`` and step counter ``f * SHOT_STRIDE`` (the counter keys
the split jitter and the random start), not with whatever the previous shot left. Ids
stay int64-unique across the video and are never reused: a shot of ``L`` frames owns
``L * 2**32`` ids, far more than it can create (a frame holds at most
:data:`~lbganim.stipple.MAX_POINTS` dots), and frame indices up to 2**31 fit.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import LbganimError

#: width of the thumbnails the detector compares (height keeps the aspect ratio)
THUMB_WIDTH = 64
#: thumbnails flatter than this (grey standard deviation) are matched by their mean only
TONE_STD_MIN = 1e-3
#: the thumbnail contrast (grey standard deviation) the score is measured at: a pair of
#: lower contrast has its score scaled up to it (a full-range texture's thumbnail: 0.22)
CONTRAST_REF = 0.2
#: ... by at most this factor (flat pictures: their noise is no cut)
CONTRAST_GAIN_MAX = 6.0
#: the phase correlation peak above which two thumbnails are one picture shifted (the cut
#: score aligns them): pans, zooms and rotations of textures 0.96-1.06, unrelated textures
#: -0.12-0.08, unrelated footage 0.34
SHIFT_PEAK = 0.5
#: thumbnails smaller than this on a side are not aligned (phase correlation's shifts of
#: a 9x13 picture were off by up to 1.4 px)
ALIGN_MIN = 16
#: ... nor pairs that score this or less as they are (a slow pan, a still camera: the
#: alignment, 0.4 ms, would change nothing that matters)
ALIGN_ABOVE = 0.005
#: scores of the current shot whose median is the reference for the ratio test
HISTORY = 10
#: ids and step counters of a shot starting at input frame f begin at f * SHOT_STRIDE
SHOT_STRIDE = 1 << 32
MAX_FRAME_INDEX = (1 << 31) - 1


def shot_origin(first: int) -> int:
    """First id (and step counter) of a shot whose first frame has input index ``first``."""
    if not 0 <= first <= MAX_FRAME_INDEX:
        raise LbganimError(f"frame index {first} is out of range for shot ids (0..{MAX_FRAME_INDEX})")
    return int(first) * SHOT_STRIDE


def thumbnail(grey_u8: np.ndarray) -> np.ndarray:
    """float32 (h, w) in [0, 1]: ``grey_u8`` area-averaged to :data:`THUMB_WIDTH` columns."""
    import cv2

    h, w = grey_u8.shape
    tw = min(THUMB_WIDTH, w)
    th = max(1, int(round(h * tw / w)))
    small = cv2.resize(np.ascontiguousarray(grey_u8), (tw, th), interpolation=cv2.INTER_AREA)
    return small.astype(np.float32) * np.float32(1.0 / 255.0)


def match_tone(ref: np.ndarray, pic: np.ndarray) -> np.ndarray:
    """``pic`` with the mean and standard deviation of ``ref`` (a global gain and offset):
    a fade or an exposure change is no change of the picture's structure."""
    mr, mp = float(ref.mean(dtype=np.float64)), float(pic.mean(dtype=np.float64))
    sr, sp = float(ref.std(dtype=np.float64)), float(pic.std(dtype=np.float64))
    gain = sr / sp if sp > TONE_STD_MIN and sr > TONE_STD_MIN else 1.0
    if gain == 1.0 and mp == mr:
        return pic
    return ((pic - np.float32(mp)) * np.float32(gain) + np.float32(mr)).astype(np.float32)


def cut_score(prev: np.ndarray, next_: np.ndarray) -> float:
    """Mean grey distance (0..1) of each thumbnail outside the other's 3x3 [min, max] range,
    after matching the new thumbnail's mean and contrast to the previous one's.

    Zero for any motion of up to one thumbnail pixel and for a global fade; large when
    the pictures are unrelated. The distance is in units of the previous thumbnail's
    contrast, scaled to :data:`CONTRAST_REF` (at most :data:`CONTRAST_GAIN_MAX` times):
    the same cut between two dim, low-contrast shots (mid-to-dark grey, a thumbnail
    standard deviation of 0.03-0.05) scored 0.02-0.03 against 0.13 at full contrast, under
    the threshold, and the animation followed the dots across it. A pair that scores
    more than :data:`ALIGN_ABOVE` is scored again where the two overlap once aligned by
    their global shift (phase correlation, a peak of :data:`SHIFT_PEAK` or more), and
    the lower score counts: a pan of several thumbnail pixels a frame is no cut.
    """
    import cv2

    contrast = float(prev.std(dtype=np.float64))
    gain = min(CONTRAST_REF / max(contrast, 1e-12), CONTRAST_GAIN_MAX) if contrast < CONTRAST_REF else 1.0
    next_ = match_tone(prev, next_)
    k = np.ones((3, 3), np.uint8)

    def outside(a, b):
        hi, lo = cv2.dilate(a, k), cv2.erode(a, k)
        return float(np.maximum(np.maximum(b - hi, lo - b), 0.0).mean(dtype=np.float64))

    def both(a, b):
        return 0.5 * (outside(a, b) + outside(b, a))

    score = both(prev, next_)
    # a pan faster than a thumbnail pixel a frame (20 px at 1280 wide; 60 px scored 0.047,
    # above the threshold, and every frame of such a pan was a cut, the history of the
    # ratio test restarting at each): scored again where the frames overlap, aligned by
    # the global shift that phase correlation finds; the lower score counts
    h, w = prev.shape
    if gain * score > ALIGN_ABOVE and min(h, w) >= ALIGN_MIN:
        window = cv2.createHanningWindow((w, h), cv2.CV_64F)
        (sx, sy), peak = cv2.phaseCorrelate(prev.astype(np.float64), next_.astype(np.float64), window)
        dx, dy = int(round(sx)), int(round(sy))  # next_(p) ~ prev(p - (dx, dy))
        if peak >= SHIFT_PEAK and (dx or dy) and (w - abs(dx)) * (h - abs(dy)) >= h * w // 2:
            a = prev[max(-dy, 0):h - max(dy, 0), max(-dx, 0):w - max(dx, 0)]
            b = next_[max(dy, 0):h - max(-dy, 0), max(dx, 0):w - max(-dx, 0)]
            score = min(score, both(a, b))
    return gain * score


class CutDetector:
    """Causal hard-cut detector (module docstring); feed it every frame in order.

    Parameters
    ----------
    threshold : the score above which a frame may be a cut (``animate.scene_cut``).
    ratio : ... and how many times the current shot's recent median it must exceed
        (``animate.scene_cut_ratio``).
    """

    def __init__(self, threshold: float, ratio: float):
        self.threshold, self.ratio = float(threshold), float(ratio)
        self.prev: np.ndarray | None = None
        self.scores: deque = deque(maxlen=HISTORY)

    @classmethod
    def from_params(cls, ap) -> "CutDetector":
        return cls(ap.scene_cut, ap.scene_cut_ratio)

    def update(self, grey_u8: np.ndarray, cut: bool | None = None, *,
               thumb: np.ndarray | None = None) -> tuple[bool, float]:
        """Take the next frame (uint8 (H, W) grey); returns (is a cut, score).

        The first frame is no cut (it starts the first shot). ``cut`` overrides the
        decision (a cut list given from outside); the state follows the decision made.
        ``thumb``: the frame's :func:`thumbnail`, if it was made already (ahead of time).
        """
        t = thumbnail(grey_u8) if thumb is None else thumb
        prev, self.prev = self.prev, t
        if prev is None or prev.shape != t.shape:
            self.scores.clear()
            return bool(cut), 0.0
        score = cut_score(prev, t)
        recent = float(np.median(self.scores)) if self.scores else 0.0
        if cut is None:
            cut = score > self.threshold and score > self.ratio * recent
        if cut:
            self.scores.clear()
        else:
            self.scores.append(score)
        return bool(cut), score

    # -- resuming ----------------------------------------------------------------------
    def state(self) -> np.ndarray:
        """The recent scores (float64), saved in points files as ``differences``."""
        return np.asarray(self.scores, np.float64)

    def restore(self, scores, grey_u8: np.ndarray):
        """Continue after a frame: its saved scores and its grey picture."""
        self.scores = deque(np.asarray(scores, np.float64).tolist(), maxlen=HISTORY)
        self.prev = thumbnail(grey_u8)


@dataclass(frozen=True)
class Shot:
    """Frames ``first .. first + count - 1`` (numbers within the render, from 0)."""

    first: int
    count: int

    @property
    def end(self) -> int:
        return self.first + self.count


def shots_from_cuts(cuts, n_frames: int) -> list[Shot]:
    """The shots of ``n_frames`` frames whose cut frames are ``cuts`` (frame 0 implied)."""
    starts = sorted({0, *(int(c) for c in cuts)})
    if n_frames <= 0 or starts[-1] >= n_frames or starts[0] < 0:
        raise LbganimError(f"cut list {list(cuts)} does not fit {n_frames} frames")
    ends = starts[1:] + [n_frames]
    return [Shot(a, b - a) for a, b in zip(starts, ends)]


def detect_cuts(greys, ap) -> tuple[list[int], int]:
    """Run the detector over (number, grey uint8) pairs: (cut frame numbers, frame count)."""
    det = CutDetector.from_params(ap)
    cuts, n = [], 0
    for k, grey in greys:
        if det.update(grey)[0]:
            cuts.append(k)
        n += 1
    return cuts, n
