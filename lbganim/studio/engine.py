"""The studio's still engine: the stippler of ``lbganim image``, run on a thread, its points
sent after each iteration.

A picture is read and turned into darkness exactly as :mod:`lbganim.cli.image` does (the
one reader, :func:`lbganim.density.darkness`; with colour inks the separation of
:func:`lbganim.colour.stipple_colour`), and stippled by the same
:class:`~lbganim.stipple.Stippler` with the same parameters. Two kinds of run:

* a *cold* run starts from the stippler's own starting set, as the command does: its
  result is the command's, point for point (what the exports write);
* a *warm* run, after a change of a value, starts from the current points, so the change
  shows at once; a cold run follows it, whose result replaces the warm one when done.

Colour inks are stippled one after another (as the command does); every update carries
all inks' dots so far, each dot tagged with its ink.
"""
from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from .. import density as D
from .. import params as P
from ..errors import LbganimError

#: kinds of the binary update messages
LIVE, EXACT, PREVIEW = 1, 2, 3
#: magic "LBGS", kind, generation, iteration, dots, tone error, width, height, frame, inks
#: (0: one black layer; K: a uint8 ink index per dot follows the diameters)
HEADER = struct.Struct("<4sIIIIfIIII")
#: most updates a second a run sends (the page draws the latest at its own frame rate)
UPDATE_RATE = 30.0


def encode(kind: int, generation: int, iteration: int, xy, diameter, error: float,
           width: int, height: int, frame: int = 0, ink=None, inks: int = 0) -> bytes:
    """One update: the header, then float32 x, y pairs, float32 diameters and (with
    ``inks``) one uint8 ink index per dot, padded to 4 bytes."""
    xy = np.ascontiguousarray(xy, dtype="<f4")
    d = np.ascontiguousarray(diameter, dtype="<f4")
    n = len(d)
    if xy.shape != (n, 2):
        raise ValueError("one diameter per point")
    head = HEADER.pack(b"LBGS", kind, generation, iteration, n, float(error), width, height, frame,
                       inks if ink is not None else 0)
    parts = [head, xy.tobytes(), d.tobytes()]
    if ink is not None:
        ink = np.ascontiguousarray(ink, dtype=np.uint8)
        if ink.shape != (n,):
            raise ValueError("one ink per point")
        parts += [ink.tobytes(), bytes(-n % 4)]
    return b"".join(parts)


def decode(msg: bytes) -> dict:
    """The inverse of :func:`encode` (for tests and tools)."""
    magic, kind, gen, it, n, err, w, h, frame, inks = HEADER.unpack_from(msg)
    if magic != b"LBGS":
        raise ValueError("not a studio update")
    off = HEADER.size
    xy = np.frombuffer(msg, "<f4", 2 * n, off).reshape(n, 2)
    d = np.frombuffer(msg, "<f4", n, off + 8 * n)
    ink = np.frombuffer(msg, np.uint8, n, off + 12 * n) if inks else np.zeros(n, np.uint8)
    return dict(kind=kind, generation=gen, iteration=it, n=n, error=err, width=w, height=h,
                frame=frame, xy=xy, diameter=d, inks=inks, ink=ink)


class Cancelled(Exception):
    """A run superseded by a newer one (a changed value, another picture)."""


@dataclass
class Picture:
    """An opened picture: its darkness under the density parameters it was made with;
    with colour inks also its RGB, each ink's darkness, names and colours."""

    path: str
    grey: np.ndarray
    rho: np.ndarray
    dp: P.DensityParams
    rgb: np.ndarray | None = None
    cp: object = None
    layers: list = field(default_factory=list)
    names: list = field(default_factory=list)
    colours: list = field(default_factory=list)

    @property
    def colour(self) -> bool:
        return self.rgb is not None


def _work(sp: P.StippleParams) -> float:
    from ..limits import STIPPLE_BYTES_PER_PIXEL, STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES

    return STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES if sp.size_model in ("variance", "map") \
        else STIPPLE_BYTES_PER_PIXEL


def read_picture(path, dp: P.DensityParams, sp: P.StippleParams, cp=None) -> Picture:
    """The command's read: the one reader with the stippler's memory estimate, grey,
    darkness, and the dot-count check (with colour inks ``cp``: every ink's)."""
    from ..limits import check_dots

    if cp is not None and cp.is_colour:
        from ..io.image import to_rgb

        img = D.read_image(path, work_per_pixel=len(cp.inks()) * _work(sp))
        return colour_picture(str(path), to_rgb(img), dp, sp, cp)
    grey = D.to_grey(D.read_image(path, work_per_pixel=_work(sp)))
    rho = D.darkness(grey, dp)
    check_dots(sp, rho.shape[1], rho.shape[0], float(rho.sum(dtype=np.float64)), what=str(path))
    return Picture(str(path), grey, rho, dp)


def colour_picture(path: str, rgb, dp, sp, cp) -> Picture:
    """Each ink's darkness as :func:`lbganim.colour.stipple_colour` makes it, checked as it
    checks them (every ink's dot count before any is stippled)."""
    from ..colour.still import ink_layers

    _, rho, counts, names, colours = ink_layers(rgb, cp, sp, dp)
    grey = D.to_grey(rgb)
    return Picture(path, grey, np.ascontiguousarray(sum(rho), dtype=np.float32), dp, rgb=rgb, cp=cp,
                   layers=list(zip(rho, counts)), names=names, colours=colours)


def size_map_of(pic: Picture, sp: P.StippleParams):
    return D.load_map(sp.size_map, pic.rho.shape) if sp.size_model == "map" else None


def exact_result(pic: Picture, sp: P.StippleParams, callback=None):
    """The points ``lbganim image`` gives for this picture and these parameters (a
    :class:`~lbganim.colour.ColourResult` with colour inks)."""
    from ..stipple import Stippler

    if pic.colour:
        from ..colour import stipple_colour

        return stipple_colour(pic.rgb, pic.cp, sp, pic.dp, size_map=size_map_of(pic, sp),
                              callback=callback)
    return Stippler(pic.rho, sp, size_map=size_map_of(pic, sp)).run(callback=callback)


def result_layers(res) -> list:
    """The one or more :class:`~lbganim.stipple.Result` layers of a result."""
    return list(res.layers) if hasattr(res, "layers") else [res]


class _Live:
    """The live callback of one run: after an iteration (at most :data:`UPDATE_RATE` a
    second) every layer's dots so far go out as one update."""

    def __init__(self, engine, gen, pic, start):
        self.engine, self.gen, self.pic = engine, gen, pic
        k = len(pic.layers) if pic.colour else 1
        # each layer's (xy, diameter, ids, next_id): the warm start's until its ink runs
        self.state = [(s[0], s[3] if len(s) > 3 else np.zeros(len(s[0])), s[1], s[2])
                      for s in start] if start is not None else \
            [(np.zeros((0, 2)), np.zeros(0), np.zeros(0, np.int64), 0)] * k
        self.seen: list = []  # each layer's stippler, in the order they ran
        self.errors = [0.0] * k
        self.last = 0.0

    def layer_of(self, st) -> int:
        for k, s in enumerate(self.seen):
            if s is st:
                return k
        self.seen.append(st)
        return len(self.seen) - 1

    def _take(self, k, st):
        d = st.last_diameter if st.last_diameter is not None else np.zeros(len(st.xy))
        self.state[k] = (st.xy.copy(), d, st.ids.copy(), st.next_id)
        self.errors[k] = st.history.error[-1] if len(st.history) else 0.0

    def __call__(self, st, k=None):
        if self.gen != self.engine.generation:
            raise Cancelled()
        if k is None:
            k = self.layer_of(st)
        elif k >= len(self.seen):
            self.seen.append(st)
        if k > 0 and self.seen[k - 1] is not None:
            # the ink before finished: its last points, not the last ones sent
            self._take(k - 1, self.seen[k - 1])
            self.seen[k - 1] = None
        now = time.perf_counter()
        if now - self.last < 1.0 / UPDATE_RATE:
            return
        self.last = now
        self._take(k, st)
        self.engine.current = [(x, i, n, dd) for x, dd, i, n in self.state]
        self.send(LIVE, len(st.history))

    def send(self, kind, iteration, layers=None):
        layers = self.state if layers is None else layers
        err = float(np.mean(self.errors)) if self.pic.colour else self.errors[0]
        xy = np.concatenate([s[0] for s in layers]) if len(layers) > 1 else layers[0][0]
        d = np.concatenate([s[1] for s in layers]) if len(layers) > 1 else layers[0][1]
        ink = np.repeat(np.arange(len(layers), dtype=np.uint8), [len(s[0]) for s in layers]) \
            if self.pic.colour else None
        p = self.pic
        self.engine.send(encode(kind, self.gen, iteration, xy, d, err, p.rho.shape[1], p.rho.shape[0],
                                ink=ink, inks=len(layers)))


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
        #: each layer's (xy, ids, next_id, diameter) of the last update, for warm starts
        self.current: list | None = None
        self.exact = None  # (StippleParams, DensityParams, key, result, ColourParams) of the last cold run

    def start(self, pic: Picture, sp: P.StippleParams, *, warm: bool):
        with self.lock:
            self.generation += 1
            gen = self.generation
            self.pic, self.sp = pic, sp
            k = len(pic.layers) if pic.colour else 1
            start = self.current if warm and self.current is not None and len(self.current) == k else None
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

    def _warm(self, gen, pic, sp, start):
        """From the current points: every layer's stippler run on from its own points."""
        from ..colour.still import ink_params
        from ..stipple import Stippler

        live = _Live(self, gen, pic, start)
        smap = size_map_of(pic, sp)
        layers = pic.layers if pic.colour else [(pic.rho, 0)]
        for k, (rho, n) in enumerate(layers):
            p = ink_params(sp, k).replace(points=n) if pic.colour else sp
            st = Stippler(rho, p, size_map=smap)
            xy, ids, next_id = start[k][:3]
            if len(xy):
                st.set_points(xy, ids, next_id)
            st.run(callback=lambda s, k=k: live(s, k))

    def _run(self, gen, pic, sp, start):
        from ..warmup import warmup

        try:
            warmup()
            if start is not None:
                self._warm(gen, pic, sp, start)
                live = None
            else:
                live = _Live(self, gen, pic, None)
            res = exact_result(pic, sp, callback=live if live is not None else self._cancel(gen))
            if gen != self.generation:
                return
            self.exact = (sp, pic.dp, pic.path, res, pic.cp)
            layers = result_layers(res)
            self.current = [(r.xy.copy(), r.id.copy(), r.next_id, r.diameter) for r in layers]
            out = _Live(self, gen, pic, self.current)
            out.errors = [r.history.error[-1] if len(r.history) else 0.0 for r in layers]
            out.send(EXACT, max(len(r.history) for r in layers))
            self.status({"type": "done", "generation": gen, "dots": sum(len(r) for r in layers),
                         "iterations": max(len(r.history) for r in layers)})
        except Cancelled:
            return
        except LbganimError as e:
            if gen == self.generation:
                self.status({"type": "error", "message": str(e)})
        except MemoryError:
            self.status({"type": "error", "message": "out of memory (try a smaller input or fewer dots)"})
        except Exception as e:  # the server stays up; the page says what happened
            self.status({"type": "error", "message": f"internal error: {type(e).__name__}: {e}"})
