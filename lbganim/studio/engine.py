"""The studio's still engine: the stippler of ``lbganim image``, run on a thread, its points
sent after each iteration.

A picture is read and turned into darkness exactly as :mod:`lbganim.cli.image` does (the
one reader, :func:`lbganim.density.darkness`), and stippled by the same
:class:`~lbganim.stipple.Stippler` with the same parameters. Two kinds of run:

* a *cold* run starts from the stippler's own random point, as the command does: its
  result is the command's, point for point (what the exports write);
* a *warm* run, after a change of a value, starts from the current points, so the change
  shows at once; a cold run follows it, whose result replaces the warm one when done.
"""
from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass

import numpy as np

from .. import density as D
from .. import params as P
from ..errors import LbganimError

#: kinds of the binary update messages
LIVE, EXACT, PREVIEW = 1, 2, 3
#: magic "LBGS", kind, generation, iteration, dots, tone error, width, height, frame
HEADER = struct.Struct("<4sIIIIfIII")
#: most updates a second a run sends (the page draws every one)
UPDATE_RATE = 20.0


def encode(kind: int, generation: int, iteration: int, xy, diameter, error: float,
           width: int, height: int, frame: int = 0) -> bytes:
    """One update: the header, then float32 x, y pairs and float32 diameters."""
    xy = np.ascontiguousarray(xy, dtype="<f4")
    d = np.ascontiguousarray(diameter, dtype="<f4")
    n = len(d)
    if xy.shape != (n, 2):
        raise ValueError("one diameter per point")
    head = HEADER.pack(b"LBGS", kind, generation, iteration, n, float(error), width, height, frame)
    return head + xy.tobytes() + d.tobytes()


def decode(msg: bytes) -> dict:
    """The inverse of :func:`encode` (for tests and tools)."""
    magic, kind, gen, it, n, err, w, h, frame = HEADER.unpack_from(msg)
    if magic != b"LBGS":
        raise ValueError("not a studio update")
    off = HEADER.size
    xy = np.frombuffer(msg, "<f4", 2 * n, off).reshape(n, 2)
    d = np.frombuffer(msg, "<f4", n, off + 8 * n)
    return dict(kind=kind, generation=gen, iteration=it, n=n, error=err, width=w, height=h,
                frame=frame, xy=xy, diameter=d)


class Cancelled(Exception):
    """A run superseded by a newer one (a changed value, another picture)."""


@dataclass
class Picture:
    """An opened picture: its darkness under the density parameters it was made with."""

    path: str
    grey: np.ndarray
    rho: np.ndarray
    dp: P.DensityParams


def read_picture(path, dp: P.DensityParams, sp: P.StippleParams) -> Picture:
    """The command's read: the one reader with the stippler's memory estimate, grey,
    darkness, and the dot-count check."""
    from ..limits import STIPPLE_BYTES_PER_PIXEL, STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES, check_dots

    work = STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES if sp.size_model in ("variance", "map") \
        else STIPPLE_BYTES_PER_PIXEL
    grey = D.to_grey(D.read_image(path, work_per_pixel=work))
    rho = D.darkness(grey, dp)
    check_dots(sp, rho.shape[1], rho.shape[0], float(rho.sum(dtype=np.float64)), what=str(path))
    return Picture(str(path), grey, rho, dp)


def exact_result(pic: Picture, sp: P.StippleParams, callback=None):
    """The points ``lbganim image`` gives for this picture and these parameters."""
    from ..stipple import Stippler

    smap = D.load_map(sp.size_map, pic.rho.shape) if sp.size_model == "map" else None
    return Stippler(pic.rho, sp, size_map=smap).run(callback=callback)


class StillEngine:
    """Runs of one picture on a worker thread; ``send(bytes)`` gets every update.

    :meth:`start` supersedes any run in progress (its thread stops at its next
    iteration). ``status(dict)`` is told of results and errors.
    """

    def __init__(self, send, status):
        self.send = send
        self.status = status
        self.generation = 0
        self.lock = threading.Lock()
        self.thread = None
        self.pic: Picture | None = None
        self.sp: P.StippleParams | None = None
        self.current = None  # (xy, ids, next_id) of the last update, for warm starts
        self.exact = None  # (StippleParams, DensityParams, Result) of the last cold run

    def start(self, pic: Picture, sp: P.StippleParams, *, warm: bool):
        with self.lock:
            self.generation += 1
            gen = self.generation
            self.pic, self.sp = pic, sp
            start = self.current if warm else None
            self.thread = threading.Thread(target=self._run, args=(gen, pic, sp, start),
                                           name=f"studio-still-{gen}", daemon=True)
            self.thread.start()

    def stop(self):
        with self.lock:
            self.generation += 1

    def join(self, timeout=None):
        t = self.thread
        if t is not None:
            t.join(timeout)

    def _cancel(self, gen):
        def callback(st):
            if gen != self.generation:
                raise Cancelled()
        return callback

    def _live(self, gen, pic):
        last = [0.0]

        def callback(st):
            if gen != self.generation:
                raise Cancelled()
            now = time.perf_counter()
            if now - last[0] < 1.0 / UPDATE_RATE:
                return
            last[0] = now
            d = st.last_diameter if st.last_diameter is not None else np.zeros(len(st.xy))
            self.current = (st.xy.copy(), st.ids.copy(), st.next_id)
            err = st.history.error[-1] if len(st.history) else 0.0
            self.send(encode(LIVE, gen, len(st.history), st.xy, d, err, st.width, st.height))
        return callback

    def _run(self, gen, pic, sp, start):
        from ..stipple import Stippler
        from ..warmup import warmup

        try:
            warmup()
            if start is not None:
                smap = D.load_map(sp.size_map, pic.rho.shape) if sp.size_model == "map" else None
                st = Stippler(pic.rho, sp, size_map=smap)
                xy, ids, next_id = start
                st.set_points(xy, ids, next_id)
                st.run(callback=self._live(gen, pic))
            res = exact_result(pic, sp, callback=self._cancel(gen) if start is not None
                               else self._live(gen, pic))
            if gen != self.generation:
                return
            self.exact = (sp, pic.dp, pic.path, res)
            self.current = (res.xy.copy(), res.id.copy(), res.next_id)
            err = res.history.error[-1] if len(res.history) else 0.0
            self.send(encode(EXACT, gen, len(res.history), res.xy, res.diameter, err,
                             res.width, res.height))
            self.status({"type": "done", "generation": gen, "dots": len(res),
                         "iterations": len(res.history)})
        except Cancelled:
            return
        except LbganimError as e:
            if gen == self.generation:
                self.status({"type": "error", "message": str(e)})
        except MemoryError:
            self.status({"type": "error", "message": "out of memory (try a smaller input or fewer dots)"})
        except Exception as e:  # the server stays up; the page says what happened
            self.status({"type": "error", "message": f"internal error: {type(e).__name__}: {e}"})
