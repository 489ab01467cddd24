"""``lbganim studio``: the local web page to watch, tune and export (the 'studio' extra)."""
from __future__ import annotations

import sys

from ..errors import LbganimError
from . import _common as C


def add_parser(sub):
    p = sub.add_parser(
        "studio", help="tune the stippling live in a local web page",
        description="Start a local web server with a page that draws the stipple as it converges, "
                    "a panel of every parameter, exports (PNG, SVG, plotter SVG, points, TOML "
                    "config) and video renders through lbganim video. Prints its address (with "
                    "the access token) as the first line; runs until Ctrl-C.",
        formatter_class=C.HelpFormatter)
    p.add_argument("input", nargs="?", help="a picture or a clip to open (optional: the page opens files)")
    p.add_argument("--port", type=int, default=0, help="port to listen on (0: a free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (other than 127.0.0.1: reachable from other machines)")
    p.add_argument("--no-browser", action="store_true", help="do not open the page in a browser")
    p.add_argument("--out", metavar="DIR",
                   help="folder for uploads, exports and renders (default: a temporary folder, "
                        "removed on exit; download what you want to keep)")
    p.set_defaults(run=run)


def run(args) -> int:
    import shutil
    import socket
    import tempfile
    from pathlib import Path

    try:
        import uvicorn

        from ..studio.server import Studio, create_app, hosts_for
    except ModuleNotFoundError as e:
        raise LbganimError(f"the studio needs the 'studio' extra ({e.name} is missing): "
                           f"pip install 'lbganim[studio]'") from None
    if not 0 <= args.port <= 65535:
        raise LbganimError(f"--port must be in 0..65535 (got {args.port})")
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="lbganim-studio-"))
    if args.out:
        C.check_writable(out / "x")
    try:
        sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((args.host, args.port))
        sock.listen(128)  # connections wait in the backlog until the server accepts them
    except OSError as e:
        raise LbganimError(f"cannot listen on {args.host}:{args.port}: {e.strerror or e}") from None
    try:
        port = sock.getsockname()[1]
        studio = Studio(out, commands=front_end())
        first = ""
        if args.input:
            info = studio.add_input(Path(args.input), Path(args.input).name)
            first = f"&open={info['id']}"
        app = create_app(studio, hosts=hosts_for(args.host, port), port=port,
                         any_ip=args.host in ("0.0.0.0", "::"))
        shown = "127.0.0.1" if args.host == "0.0.0.0" else args.host
        url = f"http://{shown}:{port}/?token={studio.token}{first}"
        print(f"studio: {url}", flush=True)
        if args.host not in ("127.0.0.1", "localhost", "::1"):
            C.warn(f"the studio listens on {args.host}: anyone who can reach this machine and "
                   f"learns the token can use it")
        if not args.no_browser:
            import webbrowser

            webbrowser.open(url)
        config = uvicorn.Config(app, log_level="warning", lifespan="off", timeout_graceful_shutdown=2,
                                ws_max_size=2**20)
        server = uvicorn.Server(config)
        try:
            server.run(sockets=[sock])
        except KeyboardInterrupt:
            pass
        studio.jobs.close()
    finally:
        sock.close()
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)
    print("lbganim studio: stopped", file=sys.stderr)
    return 130


def front_end():
    """What the studio takes from the commands (the library does not import the CLI):
    the video command's reading of an argument list and the image command's writers."""
    from types import SimpleNamespace

    from .image import write_outputs

    return SimpleNamespace(check_video=check_video, write_outputs=write_outputs,
                           write_colour_outputs=write_colour_outputs)


def write_colour_outputs(res, outputs, rp, source="", *, plotter=None, quiet=True):
    """``lbganim image --colors``'s writers for a colour result (every ink's layer)."""
    from types import SimpleNamespace

    from ..plotter import PlotterParams
    from .image import _write_colour

    args = SimpleNamespace(output=list(outputs), input=source, quiet=quiet)
    _write_colour(args, res, rp, plotter if plotter is not None else PlotterParams())


def check_video(argv: list[str]):
    """The checked render jobs ``lbganim ARGV`` (``argv[0] == "video"``) would run, read by
    the command's own parser and :func:`lbganim.video.job.jobs_from_namespace` (a bad value
    raises the message the command would print); nothing is rendered."""
    from .video import job_from_args

    if not argv or argv[0] != "video":
        raise LbganimError(f"not a video command: {' '.join(map(str, argv))}")
    try:
        return job_from_args(argv[1:])
    except SystemExit:
        raise LbganimError(f"the video command refused: {' '.join(map(str, argv))}") from None
