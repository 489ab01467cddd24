"""Shared CLI plumbing: flags generated from the parameter table, config layering, progress."""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import fields
from pathlib import Path

from .. import params as P
from ..errors import LbganimError
from ..io.patterns import sidecar


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: the message and a pointer to --help, not the usage block."""

    def error(self, message):
        print(f"{self.prog}: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)

    def parse_args(self, args=None, namespace=None):
        """As argparse's, but an unknown option after a subcommand is that subcommand's
        error (``lbganim image --bogus``: see 'lbganim image --help')."""
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            sub = None
            for action in self._actions:
                if isinstance(action, argparse._SubParsersAction):
                    sub = action.choices.get(getattr(ns, action.dest, None))
            (sub if isinstance(sub, argparse.ArgumentParser) else self).error(
                f"unrecognized arguments: {' '.join(extra)}")
        return ns


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows a flag's default only when it has one (parameter flags say theirs in the help,
    their argparse default is None so config files can fill them)."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def _flag(f) -> str:
    return "--" + (f.metadata.get("flag") or f.name).replace("_", "-")


def add_group(parser: argparse.ArgumentParser, group: type[P.ParamGroup], *, skip=(), title=None):
    """One flag per field of ``group``; defaults stay None so config files can fill them."""
    g = parser.add_argument_group(title or f"{group.section} options ([{group.section}] in a config file)")
    for f in fields(group):
        if f.name in skip:
            continue
        kind = P._kind(f)
        default = f.default
        help_ = f.metadata.get("help", "")
        if default is not None and kind != "bool":
            help_ += f" (default {default})"
        dest = f"{group.section}__{f.name}"
        if kind == "bool":
            g.add_argument(_flag(f), dest=dest, action=argparse.BooleanOptionalAction, default=None,
                           help=help_ + f" (default {'on' if default else 'off'})")
        elif kind == "tuple":
            g.add_argument(_flag(f), dest=dest, type=float, nargs=f.metadata.get("nargs") or "+",
                           default=None, metavar=("X", "Y")[: f.metadata.get("nargs") or 1], help=help_)
        else:
            typ = {"int": int, "float": float, "str": str}[kind]
            g.add_argument(_flag(f), dest=dest, type=typ, default=None, help=help_,
                           metavar=f.name.upper() if kind != "str" or not f.metadata.get("choices") else None,
                           **({"choices": f.metadata["choices"]} if f.metadata.get("choices") else {}))


def add_config(parser):
    parser.add_argument("--config", metavar="FILE.toml",
                        help="read parameters from a TOML file, or a shipped preset by name "
                             f"({', '.join(P.presets())}); flags override it")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display")


def resolve(args, *groups: type[P.ParamGroup]) -> list[P.ParamGroup]:
    """Build each group from defaults < config file < CLI flags."""
    cfg = P.read_toml(args.config) if getattr(args, "config", None) else {}
    out = []
    for g in groups:
        cli = {f.name: getattr(args, f"{g.section}__{f.name}", None) for f in fields(g)}
        out.append(P.build(g, cfg.get(g.section), cli))
    return out


def check_outputs(paths, allowed: dict[str, str]):
    """Fail early, before any work, on an output extension lbganim cannot write."""
    for p in paths:
        ext = Path(p).suffix.lower()
        if ext not in allowed:
            raise LbganimError(f"cannot write {p}: unknown output type {ext or '(none)'} "
                               f"(supported: {', '.join(allowed)})")
        check_writable(p)


def check_writable(path):
    """The output's folder must be (or become) a folder and the output not be one."""
    p = Path(path)
    if p.is_dir():
        raise LbganimError(f"cannot write {p}: it is a directory")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise LbganimError(f"cannot write {p}: {parent} is not a directory")
            break


def show_progress(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def warn(msg: str):
    print(f"lbganim: warning: {msg}", file=sys.stderr)


def _real(p) -> str:
    return os.path.realpath(os.fspath(p))


def refuse_overwrite(outputs, inputs):
    """Refuse, before any work, an output (sidecars included) that resolves to an input of
    the same run: the same resolved path, or the same file under another name (a hard
    link), as ``os.path.samefile`` tells."""
    by_path, by_inode = {}, {}
    for i in inputs:
        if not i:
            continue
        by_path.setdefault(_real(i), i)
        try:
            st = os.stat(i)
        except OSError:
            continue
        by_inode.setdefault((st.st_dev, st.st_ino), i)
    for o in outputs:
        if not o:
            continue
        hit = by_path.get(_real(o))
        if hit is None and by_inode:
            try:
                st = os.stat(o)
            except OSError:
                st = None
            if st is not None:
                hit = by_inode.get((st.st_dev, st.st_ino))
        if hit is not None:
            raise LbganimError(f"output {o} would overwrite the input {hit}: choose another output name")


def check_animation_run(outputs, points_dir, n_frames, inputs, sp, rp, size, what, layers=1):
    """Before any work on an animation: every file it would write (videos and their
    sidecars, each frame of a sequence, the points files and their config) must not be an
    input; the memory of a frame and the dot count must fit.

    ``n_frames`` is how many frames will be written (None: unknown, checked up to 100000);
    ``layers`` how many inks are stippled (each its own stippler and animation state).
    """
    from ..limits import ANIMATE_BYTES_PER_PIXEL, STIPPLE_BYTES_PER_PIXEL, check_dots, check_memory
    from ..video.pipeline import POINTS_NAME

    n = 100_000 if n_frames is None else int(n_frames) + 16  # a video's count is an estimate
    inputs = [i for i in inputs if i]
    folders = {os.path.dirname(_real(i)) for i in inputs}
    targets = []
    for o in outputs:
        if o.kind == "video":
            check_writable(o.path)
            check_writable(sidecar(o.path))
            targets += [o.path, sidecar(o.path)]
        elif os.path.dirname(_real(o.frame_path(0))) in folders:  # only there can a frame hit
            targets += [o.frame_path(k) for k in range(n)]
    if points_dir:
        pdir = Path(points_dir)
        targets.append(pdir / "config.toml")
        if _real(pdir) in folders:
            targets += [pdir / POINTS_NAME.format(k) for k in range(n)]
    refuse_overwrite(targets, inputs)
    w, h = size
    # the frame and up to 4 queued copies; colour: the inks' coverages and reflectance too
    raster = (5 * 5 if layers == 1 else 120) * rp.scale ** 2 if outputs else 0
    check_memory(w * h * (layers * (STIPPLE_BYTES_PER_PIXEL + ANIMATE_BYTES_PER_PIXEL) + raster),
                 f"a {w}x{h} frame of {what}")
    check_dots(sp, w, h, None, what=f"a frame of {what}")
