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


def add_group(parser: argparse.ArgumentParser, group: type[P.ParamGroup], *, skip=(), title=None,
              rename=None):
    """One flag per field of ``group``; defaults stay None so config files can fill them.
    ``rename``: {field: flag name} where two groups of one command share a name."""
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
        flag = "--" + rename[f.name].replace("_", "-") if rename and f.name in rename else _flag(f)
        dec = f.metadata.get("decimal")
        if kind == "bool":
            g.add_argument(flag, dest=dest, action=argparse.BooleanOptionalAction, default=None,
                           help=help_ + f" (default {'on' if default else 'off'})")
        elif kind == "tuple":
            g.add_argument(flag, dest=dest, type=str if dec else float, nargs=f.metadata.get("nargs") or "+",
                           default=None, metavar=("X", "Y")[: f.metadata.get("nargs") or 1], help=help_)
        else:
            typ = str if dec else {"int": int, "float": float, "str": str}[kind]
            g.add_argument(flag, dest=dest, type=typ, default=None, help=help_,
                           metavar=f.name.upper() if kind != "str" or not f.metadata.get("choices") else None,
                           **({"choices": f.metadata["choices"]} if f.metadata.get("choices") else {}))


def add_config(parser):
    parser.add_argument("--config", metavar="FILE.toml",
                        help="read parameters from a TOML file, or a shipped preset by name "
                             f"({', '.join(P.presets())}); flags override it")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display")


resolve = P.from_namespace  # defaults < config file < CLI flags


def check_outputs(paths, allowed: dict[str, str]):
    """Fail early, before any work, on an output extension lbganim cannot write, a folder
    name (``x.npz/``), an output that cannot be written, or two that name one file."""
    from ..io.transaction import refuse_collisions

    for p in paths:
        if os.fspath(p).endswith(("/", os.sep)):
            raise LbganimError(f"cannot write {p}: it names a folder (ends in /); give a file name")
        ext = Path(p).suffix.lower()
        if ext not in allowed:
            raise LbganimError(f"cannot write {p}: unknown output type {ext or '(none)'} "
                               f"(supported: {', '.join(allowed)})")
        check_writable(p)
    refuse_collisions((os.fspath(p), [p]) for p in paths)


def check_writable(path):
    """Before any work: the output can be written (:func:`lbganim.io.transaction.check_writable`)."""
    from ..io.transaction import check_writable as check

    check(path)


def run_sidecar(outputs, no_config_file: bool):
    """NAME.config.toml beside the first output (None with --no-config-file), checked."""
    if no_config_file:
        return None
    config = sidecar(outputs[0])
    if len(os.fsencode(config.name)) > 255:
        raise LbganimError(f"cannot write {config}, the parameters beside {outputs[0]}: its name is too "
                           "long; shorten the output's name or give --no-config-file")
    check_writable(config)
    return config


def show_progress(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def warn(msg: str):
    print(f"lbganim: warning: {msg}", file=sys.stderr)


# the checks before any work live in the library (the render job runs them too)
from ..io.checks import check_animation_run, refuse_overwrite  # noqa: E402,F401
