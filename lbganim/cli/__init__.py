"""``lbganim`` command line: one module per subcommand, each with ``add_parser`` and ``run``."""
from __future__ import annotations

import argparse
import sys

from ..errors import LbganimError

COMMANDS = ("image", "video", "mandelbrot", "metrics", "analyze", "bench")
COMMANDS += ("surface", "meshq")  # triangle meshes (the 'surface' extra)
COMMANDS += ("studio",)  # the local web page (the 'studio' extra; its imports wait for run)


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

    from ._common import ArgumentParser

    p = ArgumentParser(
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


class Stopped(BaseException):
    """A stop signal (SIGTERM, SIGHUP) turned into an exception, so every ``finally`` and
    atomic write cleans up on the way out, as for Ctrl-C."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _raise_stopped(signum, frame):
    raise Stopped(signum)


def _catch_stop_signals():
    """SIGTERM and SIGHUP raise :class:`Stopped` (main thread only; returns the old handlers)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}
    old = {}
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None:
            old[sig] = signal.signal(sig, _raise_stopped)
    return old


#: what a stopped run leaves (lbganim.io.transaction): files as they were, and in folders of
#: frames the frames finished so far, marked unfinished for --resume
_LEFT = "every output is as it was (finished frames of a sequence or --points-dir are kept for --resume)"


def main(argv=None) -> int:
    import signal

    old = _catch_stop_signals()
    try:
        # building the parser imports numpy & co: a stop there is a stop too
        parser = build_parser()
        args = parser.parse_args(argv)
    except (KeyboardInterrupt, Stopped) as e:
        _restore(old)
        signum = e.signum if isinstance(e, Stopped) else signal.SIGINT
        print(f"lbganim: stopped by {signal.Signals(signum).name}", file=sys.stderr)
        return 128 + signum
    except SystemExit:
        _restore(old)
        raise
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning(args.command)
            return int(args.run(args) or 0)
    except Stopped as e:
        name = signal.Signals(e.signum).name
        print(f"lbganim {args.command}: stopped by {name}; {_LEFT}", file=sys.stderr)
        return 128 + e.signum
    except LbganimError as e:
        print(f"lbganim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # unwritable output, full disk, ...: one line, no traceback
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        print(f"lbganim {args.command}: error: cannot access{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"lbganim {args.command}: error: out of memory (try a smaller input or fewer dots)",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lbganim {args.command}: interrupted; {_LEFT}", file=sys.stderr)
        return 128 + signal.SIGINT
    finally:
        _restore(old)


def _one_line_warning(command):
    """A warning shown while a command runs (numpy's overflow on an odd input, a library's
    deprecation) as one line, not the two or more of Python's format with its source line."""
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"lbganim {command}: warning: {category.__name__}: {str(message).splitlines()[0]}",
              file=file or sys.stderr)
    return show


def command() -> int:
    """The ``lbganim`` program (console script and ``python -m lbganim``): :func:`main`,
    then a quick exit.

    At exit the interpreter clears every module and runs full garbage collections over the
    ~120k objects that numpy, numba, OpenCV and Dask leave: 0.3-0.45 s of every
    ``lbganim`` process on this machine, after its outputs are closed (measured on
    ``lbganim image``, with perf: nearly all of it in ``gc_collect_main``). Frozen objects
    are left out of those collections and the OS reclaims the memory. Everything the
    command writes is closed before :func:`main` returns, and exit handlers (temporary
    folders, Dask, multiprocessing) still run. Not done in :func:`main`, which tests call
    in one long-lived process.
    """
    rc = main()
    import gc

    gc.freeze()
    return rc


def _restore(old):
    import signal

    for sig, handler in old.items():
        signal.signal(sig, handler)
