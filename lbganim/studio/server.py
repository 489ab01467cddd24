"""The studio's web server (Starlette): the page, the parameter table, uploads, downloads,
and one WebSocket per tab that carries its session (:mod:`lbganim.studio.session`).

Safe by default: every request and the WebSocket need the start's random token (query
``token=`` or the cookie the page gets), the Host header must name this server and an
Origin header, when sent, this server's page (a foreign page or a DNS-rebound name gets
403); uploads are size-limited and decoded by the one reader with its memory limits;
files are written in the studio's own folder only.
"""
from __future__ import annotations

import hmac
import itertools
import re
import secrets
import threading
from http.cookies import SimpleCookie
from pathlib import Path
from urllib.parse import parse_qs

from ..errors import LbganimError

STATIC = Path(__file__).with_name("static")
#: largest upload accepted (bytes)
MAX_UPLOAD = 256 * 2**20
#: largest picture the studio stipples (pixels): beyond it a header is refused before decoding
MAX_PIXELS = 40_000_000


class Guard:
    """ASGI middleware: token, Host and Origin checks on every request and WebSocket."""

    def __init__(self, app, token: str, hosts, cookie: str, *, any_ip_port: int | None = None):
        self.app = app
        self.token = token
        self.hosts = set(hosts)
        self.cookie = cookie
        self.any_ip_port = any_ip_port

    def known_host(self, host: str) -> bool:
        """One of the server's names, or (listening on every address) any IP address with
        the server's port: an address literal cannot be re-pointed by DNS."""
        if host in self.hosts:
            return True
        if self.any_ip_port is None:
            return False
        import ipaddress

        name, _, port = host.rpartition(":")
        try:
            ipaddress.ip_address(name.strip("[]"))
        except ValueError:
            return False
        return port == str(self.any_ip_port)

    def allowed(self, scope) -> str | None:
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        if not self.known_host(host):
            return "unknown Host"
        origin = headers.get("origin")
        if origin is not None and origin != f"http://{host}":
            return "foreign Origin"
        qs = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        given = (qs.get("token") or [""])[0]
        if not given and "cookie" in headers:
            c = SimpleCookie()
            try:
                c.load(headers["cookie"])
            except Exception:
                c = {}
            if self.cookie in c:
                given = c[self.cookie].value
        if not given or not hmac.compare_digest(given.encode(), self.token.encode()):
            return "missing or wrong token"
        return None

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        why = self.allowed(scope)
        if why is None:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008})
            return
        body = f"forbidden: {why}\n".encode()
        await send({"type": "http.response.start", "status": 403,
                    "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


def safe_name(name: str) -> str:
    """A file name of letters, digits, dot, dash and underscore, no leading dot."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(str(name)).name).lstrip(".")
    return stem[-80:] or "upload"


class Studio:
    """The server's state: its folder, uploads, the job slot.

    ``commands``: what the studio takes from the command line's own code (the library
    does not import it): ``check_video(argv)`` reads and checks an ``lbganim video``
    argument list as the command does, ``write_outputs`` writes ``lbganim image``'s files
    (see :func:`lbganim.cli.studio.front_end`).
    """

    def __init__(self, out_dir, *, commands, token=None, max_upload=MAX_UPLOAD,
                 max_pixels=MAX_PIXELS, warm: bool = True):
        from .jobs import Jobs

        self.out = Path(out_dir)
        self.commands = commands
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "inputs").mkdir(exist_ok=True)
        self.token = token or secrets.token_urlsafe(24)
        self.max_upload = max_upload
        self.max_pixels = max_pixels
        self.inputs: dict[str, dict] = {}
        self.jobs = Jobs()
        self.count = itertools.count(1)
        self.lock = threading.Lock()
        if warm:
            # the stippler's compiled kernels load now, not when the first picture opens
            from ..warmup import warmup

            threading.Thread(target=warmup, name="studio-warmup", daemon=True).start()

    def new_path(self, folder: str, name: str) -> Path:
        """A fresh path in the studio's folder (never an existing file)."""
        d = self.out / folder
        d.mkdir(parents=True, exist_ok=True)
        with self.lock:
            while True:
                p = d / f"{next(self.count):03d}-{safe_name(name)}"
                if not p.exists():
                    return p

    def add_input(self, path: Path, name: str, use: str = "input") -> dict:
        """Check an input (a picture or a clip; ``use="map"``: a size map, a picture) with
        the readers the commands use."""
        from ..io.frames import GIF_EXTENSIONS, VIDEO_EXTENSIONS

        ext = Path(name).suffix.lower()
        if use == "map":
            if ext in VIDEO_EXTENSIONS or ext in GIF_EXTENSIONS:
                raise LbganimError(f"{name}: a size map is a picture, not a clip")
            info = probe_picture(path, self.max_pixels)
            info.update(kind="map")
        elif ext in VIDEO_EXTENSIONS or ext in GIF_EXTENSIONS:
            info = probe_video(path)
        else:
            info = probe_picture(path, self.max_pixels)
        info.update(id=secrets.token_hex(8), name=name, path=str(path), use=use)
        self.inputs[info["id"]] = info
        return {k: v for k, v in info.items() if k != "path"}

    def sample(self) -> dict:
        sample = image_reader().sample

        for info in self.inputs.values():
            if info.get("sample"):
                return info
        p = sample()
        info = probe_picture(p, self.max_pixels)
        info.update(id="sample", name=p.name, path=str(p), sample=True)
        self.inputs["sample"] = info
        return info


def image_reader():
    """The package's one image reader module (:mod:`lbganim.io.image`)."""
    from ..io import image

    return image


def probe_picture(path, max_pixels) -> dict:
    from ..limits import STIPPLE_BYTES_PER_PIXEL

    reader = image_reader()
    check_file, read_header, read_image = reader.check_file, reader.read_header, reader.read_image

    check_file(path)
    head = read_header(path)
    if head is not None and head.width * head.height > max_pixels:
        raise LbganimError(f"the picture is {head.width}x{head.height} "
                           f"({head.width * head.height / 1e6:.0f} megapixels): the studio takes "
                           f"at most {max_pixels / 1e6:.0f}; shrink it first")
    img = read_image(path, work_per_pixel=STIPPLE_BYTES_PER_PIXEL)
    if img.shape[0] * img.shape[1] > max_pixels:
        raise LbganimError(f"the picture has more than {max_pixels / 1e6:.0f} megapixels")
    return dict(kind="image", width=int(img.shape[1]), height=int(img.shape[0]), frames=1, fps=None)


def probe_video(path) -> dict:
    from ..io.frames import open_source

    src = open_source(str(path))
    try:
        w, h = src.size
        n = src.n_frames
        fps = float(src.fps)
        it = iter(src)
        try:
            next(it)
        except StopIteration:
            raise LbganimError(f"{Path(path).name}: the clip has no frames") from None
    finally:
        src.close()
    return dict(kind="video", width=int(w), height=int(h), frames=n, fps=fps)


def create_app(studio: Studio, *, hosts, port: int = 0, any_ip: bool = False):
    """The ASGI app of ``studio``, answering only for ``hosts`` (``name:port`` strings),
    and with ``any_ip`` for every IP address at ``port`` too (listening on 0.0.0.0)."""
    import asyncio

    from starlette.applications import Starlette
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles

    from . import table
    from .session import Session

    cookie = f"lbganim_studio_{port}"

    async def index(request):
        html = (STATIC / "index.html").read_text(encoding="utf-8")
        r = Response(html, media_type="text/html; charset=utf-8",
                     headers={"cache-control": "no-store"})
        r.set_cookie(cookie, studio.token, httponly=True, samesite="strict")
        return r

    async def params(request):
        return JSONResponse({"groups": table.describe()})

    async def upload(request):
        name = request.query_params.get("name") or "upload"
        use = request.query_params.get("use") or "input"
        if use not in ("input", "map"):
            return JSONResponse({"error": f"unknown upload use {use!r}"}, 400)
        size = request.headers.get("content-length")
        if size is not None and size.isdigit() and int(size) > studio.max_upload:
            return JSONResponse({"error": f"{name} is {int(size) / 2**20:.1f} MiB: the studio takes "
                                          f"files up to {studio.max_upload / 2**20:.0f} MiB"}, 413)
        path = studio.new_path("inputs", name)
        total = 0
        try:
            with open(path, "xb") as f:
                async for chunk in request.stream():
                    total += len(chunk)
                    if total > studio.max_upload:
                        raise LbganimError(f"{name} is over the studio's upload limit of "
                                           f"{studio.max_upload / 2**20:.0f} MiB")
                    f.write(chunk)
            if total == 0:
                raise LbganimError(f"{name} is empty")
            info = await asyncio.to_thread(studio.add_input, path, name, use)
        except LbganimError as e:
            path.unlink(missing_ok=True)
            return JSONResponse({"error": str(e)}, 413 if "limit" in str(e) else 400)
        except MemoryError:
            path.unlink(missing_ok=True)
            return JSONResponse({"error": f"{name}: out of memory while decoding"}, 400)
        except Exception as e:  # a decoder's own failure: a message, the server stays up
            path.unlink(missing_ok=True)
            return JSONResponse({"error": f"{name} cannot be read: {type(e).__name__}: {e}"}, 400)
        return JSONResponse(info)

    async def render_status(request):
        job = studio.jobs.job
        return JSONResponse(job.status() if job is not None else {"state": "idle"})

    async def render_cancel(request):
        studio.jobs.cancel()
        return JSONResponse({"ok": True})

    async def files(request):
        name = request.path_params["name"]
        folder = request.path_params["folder"]
        if folder != "exports" or safe_name(name) != name:
            return Response("not found\n", 404)
        p = studio.out / folder / name
        if not p.is_file():
            # a render's folder: its files are listed by the job status
            return Response("not found\n", 404)
        return FileResponse(p, filename=name)

    async def render_file(request):
        job = studio.jobs.job
        name = request.path_params["name"]
        if job is None or job.state != "done":
            return Response("not found\n", 404)
        for p in job.outputs:
            if p.name == name and p.is_file():
                return FileResponse(p, filename=name)
        return Response("not found\n", 404)

    async def ws(websocket):
        await websocket.accept()
        session = Session(studio, websocket)
        await session.serve()

    routes = [
        Route("/", index),
        Route("/api/params", params),
        Route("/api/upload", upload, methods=["POST"]),
        Route("/api/render", render_status),
        Route("/api/render/cancel", render_cancel, methods=["POST"]),
        Route("/api/render/files/{name}", render_file),
        Route("/files/{folder}/{name}", files),
        WebSocketRoute("/ws", ws),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    app = Starlette(routes=routes)
    return Guard(app, studio.token, hosts, cookie, any_ip_port=port if any_ip else None)


def hosts_for(host: str, port: int) -> list[str]:
    """The Host header values that name a server on ``host:port``."""
    names = {host}
    if host in ("127.0.0.1", "localhost", "0.0.0.0", "::1"):
        names |= {"127.0.0.1", "localhost"}
    return [f"{n}:{port}" for n in names] + ([f"{n}" for n in names] if port == 80 else [])

