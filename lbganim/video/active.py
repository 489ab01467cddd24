"""The active set of an animation frame: where the picture changed, the dots work.

On a coarse grid (about half a dot spacing per cell) a frame marks as changed

* where the flow moves the content by at least ``flow_threshold`` pixels;
* where the grey differs from a *reference*: the grey of the last frame in which
  that place was worked on. Comparing with the reference
  rather than the previous frame catches slow fades and sub-threshold drifts too,
  which change little from one frame to the next but add up;
* where the previous frame's iterations left something unsettled: a dot born or
  removed, or moved by more than ``move_threshold`` dot spacings beyond the flow (a
  Lloyd step of a converged still moves its dots by up to 0.06 spacings: that must
  not spread from neighbour to neighbour over the whole picture).

The marks grow by ``active_grow`` dot spacings (the neighbouring cells, whose cells
the changes reshape); the dots under them are the frame's active set. The flow below
``flow_threshold`` is set to zero, so its noise in still areas does not shake dots.

Where the picture does not change, the tone wake (:class:`lbganim.video.animate.Animator`)
reads the darkness of a running mean of the grey over the last frames
(:meth:`ActiveGrid.steady`): a camera's sensor noise moves a light place's darkness by
more than the tone wake's share of itself from one frame to the next, and every such
wake woke the dots around it, whose cells the tone rule then split or removed (on a
noisy static-camera clip the still floor had 4 births and 4 deaths a frame over 3.8k
dots, each moving the dozen dots around it by about a pixel: tone flicker twice the
input's there). The grey test's threshold is well above the noise of a cell's grey.
"""
from __future__ import annotations

import math

import numpy as np

from .motion import MOVING_PICTURE

#: the running means of :meth:`ActiveGrid.steady` are kept in 1/STEADY_SCALE of a grey unit
STEADY_SCALE = 65535.0


class ActiveGrid:
    """The coarse grid and the reference grey of an animation (its state across frames).

    Parameters
    ----------
    width, height : the frame size in pixels; spacing : the dot spacing in pixels.
    """

    def __init__(self, width: int, height: int, spacing: float):
        self.width, self.height = int(width), int(height)
        self.spacing = float(spacing)
        block = max(1.0, spacing / 2.0)
        self.gw = max(1, int(math.ceil(width / block)))
        self.gh = max(1, int(math.ceil(height / block)))
        self.sx, self.sy = width / self.gw, height / self.gh
        self.reference = None  # float32 (gh, gw) grey in [0, 1]
        #: uint16 (gh, gw) running means of the grey, in 1/STEADY_SCALE, and uint8 (gh, gw)
        #: their frame counts (:meth:`steady`)
        self.steady_grey = self.steady_count = None

    def coarse(self, grey_u8) -> np.ndarray:
        import cv2

        g = cv2.resize(grey_u8, (self.gw, self.gh), interpolation=cv2.INTER_AREA)
        return g.astype(np.float32) * (1.0 / 255.0)

    def centres(self) -> np.ndarray:
        """float64 (gh * gw, 2) cell centres in pixels, row-major."""
        gx, gy = np.meshgrid((np.arange(self.gw) + 0.5) * self.sx, (np.arange(self.gh) + 0.5) * self.sy)
        return np.stack([gx.ravel(), gy.ravel()], axis=1)

    def coarse_flow(self, flow=None, provider=None, frame_index=0) -> np.ndarray:
        """float32 (gh, gw, 2) flow in pixels: a dense (H, W, 2) flow averaged over each
        cell, or an analytic provider's flow at the cell centres."""
        import cv2

        if flow is not None:
            return cv2.resize(flow, (self.gw, self.gh), interpolation=cv2.INTER_AREA)
        f = provider.flow_at(self.centres(), frame_index)
        return f.astype(np.float32).reshape(self.gh, self.gw, 2)

    def cell_of(self, xy) -> np.ndarray:
        """int64 (N,) flat index of the grid cell holding each point."""
        j = np.clip((xy[:, 0] / self.sx).astype(np.int64), 0, self.gw - 1)
        i = np.clip((xy[:, 1] / self.sy).astype(np.int64), 0, self.gh - 1)
        return i * self.gw + j

    def reset(self, grey_u8):
        """A frame converged from scratch: everything is settled on this grey."""
        self.reference = self.coarse(grey_u8)
        self.restart(self.reference)

    def restart(self, grey):
        """The running means of :meth:`steady` start again at ``grey`` (one frame each)."""
        self.steady_grey = np.rint(grey * np.float32(STEADY_SCALE)).astype(np.uint16)
        self.steady_count = np.ones(grey.shape, np.uint8)

    def steady(self, grey, cflow, *, frames, flow_threshold, change_threshold):
        """(grey, still): a frame's coarse grey (float32 (gh, gw)) with the noise of a still
        picture averaged out, and the bool (gh, gw) cells that were averaged (None: none).

        Where a cell's grey is within ``change_threshold`` of its running mean and the flow
        there (``cflow``) is below ``flow_threshold``, the picture did not change: the
        mean takes in the frame's grey (the plain mean of the frames since the cell last
        changed, then an exponential one over ``frames`` frames). Elsewhere it is the
        frame's grey, exactly. So a mean is never further than ``change_threshold`` from
        the frame's grey: a change above that or a motion is seen at once, a slow drift
        within a few frames, and a light place's sensor noise (which moves its darkness by
        more than the tone wake's share of itself) not at all. Where the flow moves more
        than :data:`lbganim.video.motion.MOVING_PICTURE` of the cells (a moving camera)
        the picture changes everywhere and the means start again; ``frames`` 1: no means.
        The means (in 1/65535 of a grey unit) and their frame counts are the grid's state
        (:attr:`steady_grey`, :attr:`steady_count`); O(cells), a few array passes."""
        still = (cflow[..., 0] * cflow[..., 0] + cflow[..., 1] * cflow[..., 1]) < flow_threshold * flow_threshold
        sg, n = self.steady_grey, self.steady_count
        if frames <= 1 or sg is None or sg.shape != grey.shape or still.mean() < 1.0 - MOVING_PICTURE:
            self.restart(grey)
            return grey, None
        mean = sg.astype(np.float32) * np.float32(1.0 / STEADY_SCALE)
        still &= np.abs(grey - mean) <= change_threshold
        # frames in the mean: 1 where the picture changed, else one more, up to `frames`
        n = np.where(still, np.minimum(n, np.uint8(frames - 1)) + np.uint8(1), np.uint8(1))
        grey = np.where(still, mean + (grey - mean) / n.astype(np.float32), grey)
        self.steady_grey = np.rint(grey * np.float32(STEADY_SCALE)).astype(np.uint16)
        self.steady_count = n
        return grey, still

    def mark(self, grey_u8, cflow, unsettled_xy, *, flow_threshold, change_threshold, grow,
             coarse=None):
        """Bool (gh, gw): the frame's active cells (see the module docstring); updates the
        reference there. ``cflow`` from :meth:`coarse_flow` (frame t-1 to t); ``coarse``:
        :meth:`coarse` of ``grey_u8`` if it is known already."""
        import cv2

        g = self.coarse(grey_u8) if coarse is None else coarse
        mag = np.hypot(cflow[..., 0], cflow[..., 1])
        moving = mag >= flow_threshold
        ref = self.reference
        if ref is None or ref.shape != g.shape:
            seeds = np.ones(g.shape, bool)
        else:
            # where the content moves the cells are active and the reference is renewed,
            # elsewhere the reference stays where it was: no need to carry it along
            seeds = moving | (np.abs(g - ref) > change_threshold)
        if len(unsettled_xy):
            flat = seeds.ravel()
            flat[self.cell_of(np.asarray(unsettled_xy, np.float64))] = True
            seeds = flat.reshape(g.shape)
        r = grow * self.spacing / min(self.sx, self.sy)
        if r >= 0.5 and seeds.any():
            k = int(math.ceil(r))
            yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
            kernel = ((xx * xx + yy * yy) <= r * r + 1e-9).astype(np.uint8)
            seeds = cv2.dilate(seeds.astype(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT,
                               borderValue=0).astype(bool)
        self.reference = np.where(seeds, g, ref if ref is not None and ref.shape == g.shape else g)
        return seeds

    def active_points(self, cells, xy) -> np.ndarray:
        """Bool (N,): points in active cells."""
        return cells.ravel()[self.cell_of(np.asarray(xy, np.float64))]
