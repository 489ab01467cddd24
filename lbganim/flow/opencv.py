"""Flows estimated from two grey frames with OpenCV: DIS, Farneback and TV-L1 (contrib)."""
from __future__ import annotations

import abc
import math

import cv2
import numpy as np

from ..errors import LbganimError
from . import FlowProvider, _check_frames, _check_scale, auto_flow_scale


class OpenCVFlow(FlowProvider):
    """Base for providers that estimate flow from two grey frames with OpenCV.

    Parameters
    ----------
    scale : float in [0, 1]
        ``flow_scale``: the flow is computed on frames resized by this factor
        and resized back to full resolution, vectors multiplied by 1/scale
        (0: the factor :func:`~lbganim.flow.auto_flow_scale` picks for the width).
    """

    #: smallest frame side (after ``scale``) the method accepts
    min_side = 1

    def __init__(self, scale=1.0):
        self.scale = _check_scale(scale)

    @abc.abstractmethod
    def _compute(self, prev, next):
        """Flow on already validated, possibly downscaled, uint8 frames."""

    def check_size(self, w: int, h: int) -> tuple[int, int]:
        """The (W, H) the flow is computed at for w x h frames; an error if too small
        (callers check before any work)."""
        sw, sh = w, h
        scale = self.scale_for(w, h)
        if scale < 1.0:
            sw = max(1, int(round(w * scale)))
            sh = max(1, int(round(h * scale)))
        if min(sw, sh) < self.min_side:
            raise LbganimError(
                f"{self.name}: frames must be at least {self.min_side} px on each side after "
                f"flow_scale {scale:g}, got {sw}x{sh}"
            )
        return sw, sh

    def scale_for(self, width: int, height: int | None = None) -> float:
        """The factor frames ``width`` x ``height`` px are resized by."""
        return self.scale if self.scale > 0 else auto_flow_scale(width, height, self.min_side)

    def _small(self, prev, next):
        """(the flow on the grid it is computed on, in that grid's pixels; (w, h) of the
        frames; (sw, sh) of that grid)."""
        prev, next = _check_frames(prev, next, self.name)
        h, w = prev.shape
        sw, sh = self.check_size(w, h)
        if (sw, sh) != (w, h):
            # INTER_AREA: proper low-pass for downscaling, so the small frames
            # do not alias (aliasing makes flow estimation fail on fine texture).
            prev = cv2.resize(prev, (sw, sh), interpolation=cv2.INTER_AREA)
            next = cv2.resize(next, (sw, sh), interpolation=cv2.INTER_AREA)
        try:
            flow = self._compute(prev, next)
        except cv2.error as exc:
            msg = str(exc).strip().splitlines()
            raise LbganimError(f"{self.name}: OpenCV failed on {sw}x{sh} frames: {msg[-1] if msg else exc}") from None
        return flow, (w, h), (sw, sh)

    def __call__(self, prev, next, frame_index=0):
        flow, (w, h), (sw, sh) = self._small(prev, next)
        if (sw, sh) != (w, h):
            flow = upsample_flow(flow, w, h)
        return np.ascontiguousarray(flow, dtype=np.float32)

    def field(self, prev, next, frame_index=0):
        # not resized back: a 1280x720 flow computed at half size cost 5 ms to upsample, and
        # its readers (the dots, the motion test, the grid) need no more than it holds
        flow, (w, h), (sw, sh) = self._small(prev, next)
        flow = np.ascontiguousarray(flow, dtype=np.float32)
        if (sw, sh) != (w, h):
            flow = cv2.multiply(flow, (w / sw, h / sh, 0.0, 0.0))  # per channel, in one pass
        return flow

    def __repr__(self):
        return f"<{type(self).__name__} {self.name} scale={self.scale:g}>"


def upsample_flow(flow, width, height):
    """Resize a flow field computed on a smaller grid to (height, width).

    Parameters
    ----------
    flow : ndarray, float32 (h, w, 2)
        Flow on the small grid, vectors in small-grid pixels.
    width, height : int
        Target size.

    Returns
    -------
    ndarray, float32 (height, width, 2)
        Vectors in target pixels.

    Notes
    -----
    ``cv2.resize`` maps destination centre (c + 0.5) to source position
    (c + 0.5) * w / width, i.e. it aligns pixel *corners* of the two grids, which
    is exactly our continuous-coordinate convention scaled by w / width. So a
    bilinear resize samples the small flow at the right place (edge replicated
    at the borders) and only the vector lengths need rescaling, per axis since
    rounding can make the two axis factors differ slightly.
    """
    h, w = flow.shape[:2]
    up = cv2.resize(flow, (width, height), interpolation=cv2.INTER_LINEAR)
    up[:, :, 0] *= np.float32(width / w)
    up[:, :, 1] *= np.float32(height / h)
    return up


_DIS_PRESETS = {
    "ultrafast": cv2.DISOpticalFlow_PRESET_ULTRAFAST,
    "fast": cv2.DISOpticalFlow_PRESET_FAST,
    "medium": cv2.DISOpticalFlow_PRESET_MEDIUM,
}


def _dis_coarsest_scale(w, h, patch):
    """OpenCV's own choice of DIS coarsest pyramid level for a w x h frame.

    Same expression as ``dis_flow.cpp`` (C ``(int)`` truncates toward zero,
    as Python's ``int`` does).
    """
    a = int(math.log(max(w, h) / (4.0 * patch)) / math.log(2.0) + 0.5)
    b = int(math.log(min(w, h) / patch) / math.log(2.0))
    return min(a, b)


class DISFlow(OpenCVFlow):
    """OpenCV's Dense Inverse Search flow (Kroeger et al. 2016).

    Parameters
    ----------
    preset : {"ultrafast", "fast", "medium"}
    scale : float in (0, 1]
        ``flow_scale``, see :class:`OpenCVFlow`.
    """

    def __init__(self, preset="fast", scale=1.0):
        super().__init__(scale)
        if preset not in _DIS_PRESETS:
            raise LbganimError(f"unknown DIS preset {preset!r}; valid: {', '.join(_DIS_PRESETS)}")
        self.preset = preset
        self.name = f"dis-{preset}"
        self._dis = cv2.DISOpticalFlow_create(_DIS_PRESETS[preset])
        self._patch = self._dis.getPatchSize()
        self._finest = self._dis.getFinestScale()
        # OpenCV raises for frames whose sides are both < 12 and needs a patch to fit.
        self.min_side = max(12, self._patch)

    def _compute(self, prev, next):
        h, w = prev.shape
        coarsest = _dis_coarsest_scale(w, h, self._patch)
        if coarsest < 0:
            raise LbganimError(f"{self.name}: frames of {w}x{h} are too small for DIS")
        # When the frame is so small that OpenCV's coarsest level is finer than
        # the preset's finest, OpenCV 5.1 re-picks the levels from the width
        # alone, which reads out of bounds (segfault) on wide, short frames and
        # silently changes this object's settings. Lowering the finest level
        # for such frames keeps OpenCV on its safe path.
        finest = min(self._finest, coarsest)
        if self._dis.getFinestScale() != finest:
            self._dis.setFinestScale(finest)
        return self._dis.calc(prev, next, None)


class FarnebackFlow(OpenCVFlow):
    """OpenCV's Farneback polynomial-expansion flow.

    Five pyramid levels at ratio 0.5 (large motions), a 15 px averaging
    window, 3 iterations per level, polyN 5 with polySigma 1.1 (OpenCV's
    recommended pair). Known weakness: near-zero flow in flat regions.
    """

    name = "farneback"

    def __init__(self, scale=1.0):
        super().__init__(scale)
        self._fb = cv2.FarnebackOpticalFlow_create(
            numLevels=5, pyrScale=0.5, fastPyramids=False, winSize=15,
            numIters=3, polyN=5, polySigma=1.1, flags=0,
        )

    def _compute(self, prev, next):
        return self._fb.calc(prev, next, None)


class TVL1Flow(OpenCVFlow):
    """Dual TV-L1 flow from opencv-contrib (``cv2.optflow``); accurate, slow."""

    name = "tvl1"

    def __init__(self, scale=1.0):
        super().__init__(scale)
        optflow = getattr(cv2, "optflow", None)
        create = getattr(optflow, "DualTVL1OpticalFlow_create", None)
        if create is None:
            raise LbganimError(
                "tvl1 flow needs cv2.optflow.DualTVL1OpticalFlow_create from "
                "opencv-contrib-python(-headless); it is not available in this OpenCV"
            )
        self._tvl1 = create()

    def _compute(self, prev, next):
        return self._tvl1.calc(prev, next, None)
