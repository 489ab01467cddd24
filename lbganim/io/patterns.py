"""The one parser of frame-numbered output names (PNG / SVG sequences).

A pattern holds exactly one frame field in its file name: printf style (``%d``, ``%06d``;
``%%`` is a literal ``%``) or ``{frame}`` / ``{frame:06d}``. A path ending in ``/`` is a
directory of ``frame_000000.png``, ... The folder part may hold no field.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from lbganim.errors import LbganimError

_FIELD = re.compile(r"%%|%(0?\d*)d|\{frame(?::([^}]*))?\}")
DIRECTORY_NAME = "frame_{0:06d}"


def sidecar(path) -> Path:
    """NAME.config.toml beside an output: where the parameters it was made with are saved."""
    p = Path(path)
    return p.with_name(p.stem + ".config.toml")


def _fields(text: str):
    return [m for m in _FIELD.finditer(text) if m.group(0) != "%%"]


def has_field(text: str) -> bool:
    """Whether the file name of ``text`` holds a frame field."""
    return bool(_fields(os.path.basename(text)))


def any_field(text: str) -> bool:
    """Whether ``text`` holds a frame field anywhere (name or folder)."""
    return bool(_fields(os.fspath(text)))


@dataclass(frozen=True)
class FramePattern:
    """``folder / name_format.format(i)`` is frame ``i``'s file."""

    folder: Path
    name_format: str  # str.format with one positional field, e.g. "f_{0:06d}.png"

    @classmethod
    def parse(cls, text, default_ext: str = ".png") -> "FramePattern":
        text = os.fspath(text)
        if text.endswith(("/", os.sep)):
            return cls(Path(text), DIRECTORY_NAME + default_ext)
        head, name = os.path.split(text)
        if _fields(head):
            raise LbganimError(f"{text}: the frame number pattern must be in the file name, not the folder")
        found = _fields(name)
        if len(found) != 1:
            raise LbganimError(f"{text}: the file name must hold exactly one frame number field "
                               f"(%06d or {{frame:06d}}), found {len(found)}")
        out, pos = [], 0
        for m in _FIELD.finditer(name):
            out.append(name[pos:m.start()].replace("{", "{{").replace("}", "}}"))
            if m.group(0) == "%%":
                out.append("%")
            elif m.group(0).startswith("%"):
                out.append("{0:" + m.group(1) + "d}")
            else:
                spec = m.group(2) or ""
                try:
                    format(0, spec)
                except ValueError:
                    raise LbganimError(f"{text}: bad frame number format {{frame:{spec}}}") from None
                out.append("{0:" + spec + "}")
            pos = m.end()
        out.append(name[pos:].replace("{", "{{").replace("}", "}}"))
        return cls(Path(head or "."), "".join(out))

    def matches(self, name: str) -> bool:
        """Whether ``name`` is a file name of this sequence (its frame number any number)."""
        import string

        parts = list(string.Formatter().parse(self.name_format))
        rx = ""
        for literal, field, spec, _ in parts:
            rx += re.escape(literal)
            if field is not None:  # the one frame field: digits, padded by the usual specs
                rx += r"[ +-]?\d+" if re.fullmatch(r"[0 +-]?\d*d?", spec or "") else r".+?"
        return re.fullmatch(rx, name) is not None

    def name(self, index: int) -> str:
        return self.name_format.format(index)

    def path(self, index: int) -> Path:
        return self.folder / self.name(index)
