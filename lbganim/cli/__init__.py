"""``lbganim`` command line: one module per subcommand, each with ``add_parser`` and ``run``."""
from __future__ import annotations

import argparse
import sys

from ..errors import LbganimError

COMMANDS = ("image", "video", "mandelbrot", "metrics", "analyze", "bench")
COMMANDS += ("surface", "meshq")  # triangle meshes (the 'surface' extra)


def _load(name):
    import importlib

    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as e:
        if e.name == f"{__name__}.{name}":
            return None
        raise


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = argparse.ArgumentParser(
        prog="lbganim",
        description="Stipple images, videos and a Mandelbrot zoom with Weighted Linde-Buzo-Gray "
                    "stippling (Deussen et al. 2017), coherent from frame to frame.",
        epilog="Run 'lbganim COMMAND --help' for the options of a command.")
    p.add_argument("--version", action="version", version=f"lbganim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        mod = _load(name)
        if mod is not None:
            mod.add_parser(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except LbganimError as e:
        print(f"lbganim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # unwritable output, full disk, ...: one line, no traceback
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        print(f"lbganim {args.command}: error: cannot access{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lbganim {args.command}: interrupted", file=sys.stderr)
        return 130
