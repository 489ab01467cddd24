"""Atomic writes: write to a temporary file beside the target, then rename over it."""
from __future__ import annotations

import contextlib
import glob
import os
import tempfile
import threading
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path, suffix=None):
    """Yield a temporary path in the target's folder; on success rename it to ``path``.

    The temporary name keeps the target's extension (or ``suffix``) so writers that
    choose a format by extension still work. On any exception the temporary file is
    removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ext = suffix if suffix is not None else "".join(path.suffixes[-1:])
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".part{ext}", dir=path.parent)
    try:  # from here on a stop (Ctrl-C between two of these lines) removes the file too
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def remove_leftovers(paths) -> int:
    """Delete the temporary files :func:`atomic_path` would use for exactly ``paths`` (its
    ``.NAME.XXXX.part.EXT`` names) that a killed process left; returns how many.

    Only these targets' own temporaries: files that other writers are making in the same
    folder at the same time (another shot of a parallel render) are left alone.
    """
    n = 0
    for p in {Path(x) for x in paths}:
        if not p.parent.is_dir():
            continue
        ext = "".join(p.suffixes[-1:])
        for tmp in p.parent.glob(f".{glob.escape(p.stem)}.*.part{ext}"):
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
                n += 1
    return n


#: reading the umask sets it: two threads reading at once (the frame loop's files and a
#: sink's thread) could leave the process with umask 0
_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    with _UMASK_LOCK:
        mask = os.umask(0)
        os.umask(mask)
    return mask


def write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))
