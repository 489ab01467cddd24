"""Atomic writes: write to a temporary file beside the target, then rename over it.

Inside an open :class:`lbganim.io.transaction.Transaction` the rename of its targets waits
for the transaction's commit (all outputs of a run together).
"""
from __future__ import annotations

import contextlib
import glob
import hashlib
import os
import tempfile
import threading
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path, suffix=None):
    """Yield a temporary path in the target's folder; on success rename it to ``path``.

    The temporary name keeps the target's extension (or ``suffix``) so writers that
    choose a format by extension still work. On any exception the temporary file is
    removed and ``path`` is left as it was; an ``OSError`` (a full disk) names ``path``,
    not the temporary file. Inside a :class:`~lbganim.io.transaction.Transaction` that
    holds ``path`` the finished temporary file is handed to it instead of renamed.
    """
    from .transaction import staging_for

    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from None
    prefix, ext = _temp_parts(path, suffix)
    try:
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=f".part{ext}", dir=path.parent)
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from None
    try:  # from here on a stop (Ctrl-C between two of these lines) removes the file too
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        yield Path(tmp)
        txn = staging_for(path)
        if txn is not None:
            txn.stage(path, tmp)
        else:
            os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(e, OSError) and type(e).__name__ in _PLAIN_OS_ERRORS:
            raise OSError(e.errno, e.strerror, str(path)) from None
        raise


#: errors of the file system (a full disk, a lost mount) whose file name, the temporary
#: one, is replaced by the user's path; others (a broken ffmpeg pipe) pass unchanged
_PLAIN_OS_ERRORS = {"OSError", "PermissionError", "FileNotFoundError", "IsADirectoryError",
                    "NotADirectoryError", "FileExistsError"}
#: the part of a long target's name kept in its temporary file's name
_KEEP = 40


def _temp_parts(path: Path, suffix=None) -> tuple[str, str]:
    """(prefix, extension) of the temporary files of ``path``: ``.NAME.`` and the extension,
    or for a name too long to take the extra characters within 255 bytes (a temporary
    name is ``.NAME.XXXXXXXX.part.EXT``) ``.`` + the name's first characters + a hash of it."""
    ext = suffix if suffix is not None else "".join(path.suffixes[-1:])
    if len(os.fsencode(ext)) > 16:
        ext = ""
    prefix = f".{path.stem}."
    if len(os.fsencode(prefix)) + len(os.fsencode(ext)) + 14 > 255:
        digest = hashlib.sha1(os.fsencode(path.name)).hexdigest()[:12]
        prefix = f".{path.stem[:_KEEP]}~{digest}."
    return prefix, ext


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
        prefix, ext = _temp_parts(p)
        for tmp in p.parent.glob(f"{glob.escape(prefix)}*.part{glob.escape(ext)}"):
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
