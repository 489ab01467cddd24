"""One tab's session over its WebSocket: the opened input, the panel's values, the still
engine's updates, exports, the video's frames, preview and render.

The page sends JSON ``{"op": ...}``; the server answers JSON messages and binary point
updates (:func:`lbganim.studio.engine.encode`). Work runs on threads; a bad file or value
is an ``error`` message, never the end of the server.
"""
from __future__ import annotations

import asyncio
import collections
import json
from pathlib import Path

import numpy as np

from .. import params as P
from ..errors import LbganimError
from . import engine as E
from . import table


class Session:
    def __init__(self, studio, websocket):
        self.studio = studio
        self.ws = websocket
        self.loop = asyncio.get_running_loop()
        self.pending = collections.deque()
        self.wake = asyncio.Event()
        self.values: dict[str, dict] = {}
        self.input: dict | None = None
        self.frame = 0
        self.pic: E.Picture | None = None
        self.engine = E.StillEngine(self._send_threadsafe, self._status_threadsafe)
        self.closed = False

    # -- sending ------------------------------------------------------------------
    def _put(self, item):
        # an unsent live update is replaced by a newer one: the page draws the latest
        if (isinstance(item, bytes) and item[4] == E.LIVE and self.pending
                and isinstance(self.pending[-1], bytes) and self.pending[-1][4] == E.LIVE):
            self.pending[-1] = item
        else:
            self.pending.append(item)
        self.wake.set()

    def _send_threadsafe(self, data: bytes):
        if not self.closed:
            self.loop.call_soon_threadsafe(self._put, data)

    def _status_threadsafe(self, msg: dict):
        if not self.closed:
            self.loop.call_soon_threadsafe(self._put, json.dumps(msg))

    def send(self, msg: dict):
        self._put(json.dumps(msg))

    async def _pump(self):
        while True:
            await self.wake.wait()
            self.wake.clear()
            while self.pending:
                item = self.pending.popleft()
                if isinstance(item, bytes):
                    await self.ws.send_bytes(item)
                else:
                    await self.ws.send_text(item)

    # -- the loop -----------------------------------------------------------------
    async def serve(self):
        from starlette.websockets import WebSocketDisconnect

        pump = asyncio.create_task(self._pump())
        try:
            while True:
                text = await self.ws.receive_text()
                try:
                    msg = json.loads(text)
                    await self.handle(msg)
                except LbganimError as e:
                    self.send({"type": "error", "message": str(e),
                               "key": msg.get("key") if isinstance(msg, dict) else None})
                except (ValueError, TypeError, KeyError) as e:
                    self.send({"type": "error", "message": f"bad request: {e}"})
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            self.closed = True
            self.engine.stop()  # a still run stops; a render goes on (the server owns it)
            pump.cancel()

    async def _reporting(self, coro):
        try:
            await coro
        except LbganimError as e:
            self.send({"type": "error", "message": str(e)})

    async def handle(self, msg: dict):
        op = msg.get("op")
        if op == "open":
            await self.open(msg)
        elif op == "set":
            await self.set_value(msg["key"], msg.get("value"))
        elif op == "size_map":
            await self.use_size_map(str(msg.get("file")))
        elif op == "export":
            await self.export(msg["what"])
        elif op == "frame":
            await self.show_frame(int(msg["index"]))
        elif op == "preview":
            # its own task: the tab's other requests go on while the preview renders
            asyncio.create_task(self._reporting(self.preview(float(msg.get("seconds", 2.0)))))
        elif op == "render":
            await self.render()
        elif op == "plotter":
            await self.plotter_preview()
        elif op == "hello":
            self.send({"type": "hello"})
        else:
            raise LbganimError(f"unknown request {op!r}")

    # -- parameters ---------------------------------------------------------------
    def built(self, values=None) -> dict[str, P.ParamGroup]:
        return table.build(self.values if values is None else values)

    async def set_value(self, key: str, value, *more, notice: dict | None = None):
        """Set ``key`` (and the ``(key, value)`` pairs of ``more``) to a value from the
        page, checked as the command checks it; a change restarts the run warm (after
        ``notice``, a message for the page, once the values are checked)."""
        values = {s: dict(d) for s, d in self.values.items()}
        for k, val in ((key, value),) + more:
            section, _, name = str(k).partition(".")
            v = table.parse(section, name, val)
            values.setdefault(section, {})[name] = v
            if v is None:
                values[section].pop(name)
        try:
            built = self.built(values)
        except LbganimError as e:
            raise LbganimError(str(e)) from None
        if built["stipple"].size_model == "map":
            from .server import image_reader

            image_reader().check_file(built["stipple"].size_map)
        old = self.built()
        self.values = values
        self.send({"type": "ok", "key": key})
        if notice is not None:
            self.send(notice)
        if self.input is None:
            return
        if built["density"] != old["density"] or built["stipple"] != old["stipple"] \
                or built["colour"] != old["colour"]:
            await self.restart(warm=True)

    async def use_size_map(self, file_id: str):
        """An uploaded picture as the size map (the 'map' size model)."""
        info = self.studio.inputs.get(file_id)
        if info is None or info.get("use") != "map":
            raise LbganimError("unknown size map: choose it again")
        await self.set_value("stipple.size_map", info["path"], ("stipple.size_model", "map"),
                             notice={"type": "size_map", "name": info["name"], "width": info["width"],
                                     "height": info["height"]})

    # -- inputs -------------------------------------------------------------------
    async def open(self, msg):
        if msg.get("sample"):
            info = await asyncio.to_thread(self.studio.sample)
        else:
            info = self.studio.inputs.get(str(msg.get("file")))
            if info is None or info.get("use") == "map":
                raise LbganimError("unknown file: open it again")
        self.input = info
        self.frame = 0
        self.engine.current = None
        self.send({"type": "opened", **{k: v for k, v in info.items() if k != "path"}})
        await self.restart(warm=False)

    async def _picture(self) -> E.Picture:
        b = self.built()
        cp = b["colour"] if b["colour"].is_colour else None
        if self.input["kind"] == "image":
            return await asyncio.to_thread(E.read_picture, self.input["path"], b["density"], b["stipple"], cp)
        return await asyncio.to_thread(frame_picture, self.input["path"], self.frame, b["density"],
                                       b["stipple"], cp)

    def _fresh(self, pic, b) -> bool:
        """Whether ``pic`` is the current input's darkness under the values ``b``."""
        cp = b["colour"] if b["colour"].is_colour else None
        return pic is not None and pic.dp == b["density"] and pic.path == self._pic_key() and pic.cp == cp

    async def restart(self, *, warm: bool):
        b = self.built()
        pic = self.pic
        if not warm or not self._fresh(pic, b):
            pic = await self._picture()
            pic.path = self._pic_key()
            self.send({"type": "inks", "names": pic.names or ["black"],
                       "colours": pic.colours or ["#000000"]})
        self.pic = pic
        self.engine.start(pic, b["stipple"], warm=warm and self.engine.current is not None)

    def _pic_key(self) -> str:
        return f"{self.input['path']}#{self.frame}" if self.input["kind"] == "video" else self.input["path"]

    # -- exports ------------------------------------------------------------------
    async def export(self, what: str):
        if self.input is None:
            raise LbganimError("open a picture first")
        exts = {"png": ".png", "svg": ".svg", "plotter": ".svg", "npz": ".npz", "toml": ".toml"}
        if what not in exts:
            raise LbganimError(f"unknown export {what!r}")
        b = self.built()
        stem = Path(self.input["name"]).stem + (f"-frame{self.frame}" if self.input["kind"] == "video" else "")
        name = stem + ("-plotter" if what == "plotter" else "") + exts[what]
        out = self.studio.new_path("exports", name)
        if what == "toml":
            from ..io.atomic import write_text

            sections = table.IMAGE_SECTIONS if self.input["kind"] == "image" else \
                table.VIDEO_SECTIONS + (("colour",) if b["colour"].is_colour else ())
            write_text(out, table.to_toml(b, sections, header=f"lbganim studio {self.input['name']}"))
        else:
            res = await asyncio.to_thread(self._exact, b)
            c = self.studio.commands
            write_outputs = c.write_colour_outputs if hasattr(res, "layers") else c.write_outputs
            pp = b["plotter"].replace(plotter=(what == "plotter"))
            await asyncio.to_thread(write_outputs, res, [str(out)], b["render"], self.input["name"],
                                    plotter=pp)
        self.send({"type": "file", "what": what, "name": out.name,
                   "url": f"/files/exports/{out.name}"})

    async def plotter_preview(self):
        """The plotter SVG's layout and pen order: the page, the margin, the dots in
        order (their pen-up travel) and the time estimate."""
        from ..plotter import PenLayer, plot

        if self.input is None:
            raise LbganimError("open a picture first")
        b = self.built()
        res = await asyncio.to_thread(self._exact, b)
        pp = b["plotter"].replace(plotter=True)
        ds = b["render"].dot_scale
        layers = E.result_layers(res)
        colours = list(getattr(res, "colours", ["#000000"]))
        names = list(getattr(res, "names", ["black"]))
        pens = [PenLayer(r.xy, r.diameter, c, n) for r, c, n in zip(layers, colours, names)] \
            if hasattr(res, "layers") else [PenLayer(res.xy, res.diameter)]
        pl = await asyncio.to_thread(plot, pens, layers[0].width, layers[0].height, pp, dot_scale=ds)
        pens_out = []
        for r, order, c in zip(layers, pl.orders, colours):
            xy = pl.layout.to_mm(np.asarray(r.xy, np.float64))[order]
            d = np.asarray(r.diameter)[order] * pl.layout.scale * ds
            pens_out.append({"colour": c, "xy": np.round(xy, 2).ravel().tolist(),
                             "d": np.round(d, 3).tolist()})
        self.send({"type": "plotter", "page": [pl.layout.page_w, pl.layout.page_h],
                   "margin": pp.margin, "pen": pp.pen_width, "summary": pl.summary(), "pens": pens_out})

    def _exact(self, b):
        """The command's points for the current values (the last cold run if it is theirs)."""
        ex = self.engine.exact
        cp = b["colour"] if b["colour"].is_colour else None
        if ex is not None and ex[0] == b["stipple"] and ex[1] == b["density"] and ex[2] == self._pic_key() \
                and ex[4] == cp:
            return ex[3]
        pic = self.pic
        if not self._fresh(pic, b):
            raise LbganimError("the picture is still opening: try again")
        return E.exact_result(pic, b["stipple"])

    # -- video --------------------------------------------------------------------
    async def show_frame(self, index: int):
        if self.input is None or self.input["kind"] != "video":
            raise LbganimError("open a clip first")
        n = self.input.get("frames")
        if index < 0 or (n is not None and index >= n):
            raise LbganimError(f"frame {index} is outside the clip (0..{(n or 1) - 1})")
        self.frame = index
        await self.restart(warm=False)

    def _job_folder(self) -> tuple[Path, Path]:
        """A new folder for a render or a preview, with the studio's config in it."""
        from ..io.atomic import write_text

        b = self.built()
        sections = table.VIDEO_SECTIONS + (("colour",) if b["colour"].is_colour else ())
        folder = self.studio.new_path("renders", Path(self.input["name"]).stem)
        folder.mkdir()
        cfg = folder / "studio.toml"
        write_text(cfg, table.to_toml(b, sections, header=f"lbganim studio {self.input['name']}"))
        return folder, cfg

    async def render(self):
        from . import jobs
        from ..io.patterns import sidecar

        if self.input is None or self.input["kind"] != "video":
            raise LbganimError("open a clip first")
        stem = Path(self.input["name"]).stem
        folder, cfg = self._job_folder()
        pdir, video = folder / "points", folder / f"{safe_stem(stem)}.mp4"
        argv = jobs.video_argv(self.input["path"], cfg, outputs=[video], points_dir=pdir)
        await asyncio.to_thread(self.studio.commands.check_video, argv)
        self.studio.jobs.start("render", argv, pdir, self.input.get("frames"),
                               [video, Path(sidecar(video)), cfg], owner=self)
        self.send({"type": "render", "state": "running", "name": stem,
                   "config": f"{folder.name}/{cfg.name}"})

    async def preview(self, seconds: float):
        from . import jobs
        from ..io.points import load_points
        from ..video.pipeline import POINTS_NAME

        if self.input is None or self.input["kind"] != "video":
            raise LbganimError("open a clip first")
        if not 0 < seconds <= 60:
            raise LbganimError("the preview span must be 0 to 60 seconds")
        fps = self.input.get("fps") or 24.0
        n = max(1, int(round(seconds * fps)))
        total = self.input.get("frames")
        if total is not None:
            n = min(n, max(total - self.frame, 1))
        folder, cfg = self._job_folder()
        pdir = folder / "preview"
        argv = jobs.video_argv(self.input["path"], cfg, points_dir=pdir, start=self.frame, frames=n)
        await asyncio.to_thread(self.studio.commands.check_video, argv)
        job = self.studio.jobs.start("preview", argv, pdir, n, [], owner=self)
        self.send({"type": "preview", "state": "running", "frames": n, "fps": fps})
        state = await asyncio.to_thread(job.wait)
        if state != "done":
            raise LbganimError(f"preview {state}: {job.message}")
        for k in range(n):
            p = pdir / POINTS_NAME.format(k)
            if not p.exists():
                break
            d = load_points(p)
            ink = d.get("ink")
            self._put(E.encode(E.PREVIEW, self.engine.generation, 0, d["xy"], d["diameter"], 0.0,
                               int(d["width"]), int(d["height"]), frame=k, ink=ink,
                               inks=len(d["inks"]) if ink is not None else 0))
        self.send({"type": "preview", "state": "done", "frames": n, "fps": fps})


def safe_stem(stem: str) -> str:
    from .server import safe_name

    return safe_name(stem)


def frame_picture(path, index: int, dp: P.DensityParams, sp: P.StippleParams, cp=None) -> E.Picture:
    """Frame ``index`` of a clip as the video command reads it (its frame source and
    frame density), ready for the still engine: the first frame of a render started
    there."""
    from .. import density as D
    from ..io.frames import open_source
    from ..limits import check_dots

    src = open_source(str(path), start=index, frames=1)
    try:
        got = next(iter(src), None)
    finally:
        src.close()
    if got is None:
        raise LbganimError(f"frame {index} cannot be read from the clip")
    if cp is not None:
        from ..io.image import to_rgb

        return E.colour_picture(str(path), to_rgb(got[1]), dp, sp, cp)
    rho, grey = D.frame_density(got[1], dp)
    check_dots(sp, rho.shape[1], rho.shape[0], float(np.sum(rho, dtype=np.float64)), what=f"frame {index}")
    return E.Picture(str(path), grey, rho, dp)
