"""A run's outputs as one transaction: every output is either as it was before the run or
entirely from this run, and the config beside it describes what is there.

Three kinds of output, three rules:

* **single files** (a still's PNG/SVG/NPZ, a video, a mesh, the ``NAME.config.toml`` beside
  them): inside ``with Transaction([...], config=...)`` every :func:`lbganim.io.atomic.atomic_path`
  write to one of those targets is *staged*: its temporary file stays beside the target and
  is renamed only when the block ends without an error, all of them together, the config
  last, with stop signals held off so the commit is never cut half-way. An error or a stop
  anywhere before removes the staged files and leaves the targets as they were.
* **folders of frames** (a PNG/SVG sequence, ``--points-dir``, ``--density-out``): frames are
  written as they are finished, so what a long render has done survives a stop. Such a
  folder gets a run marker (:data:`MARKER`, ``finished = false`` until the run ends), and a
  folder that already holds frames of the same names is refused before any work
  (:func:`claim_folders`) unless the run resumes it or is asked to replace it (then the old
  frames are removed first: the two runs never mix).
* two outputs of one run that name the same file are refused before any work
  (:func:`refuse_collisions`).
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from pathlib import Path

from ..errors import LbganimError

#: the run marker of a folder of frames: which run's frames it holds and whether it finished
MARKER = ".lbganim-run.toml"
#: the longest file name (bytes) of the usual file systems (ext4, xfs, btrfs, tmpfs, APFS)
NAME_MAX = 255
_STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))

_LOCK = threading.Lock()
_STAGING: dict[str, "Transaction"] = {}  # real path of a target -> its open transaction


def _key(path) -> str:
    return os.path.realpath(os.fspath(path))


def staging_for(path) -> "Transaction | None":
    """The open transaction that stages writes to ``path`` (None: write it at once)."""
    with _LOCK:
        return _STAGING.get(_key(path)) if _STAGING else None


class Transaction:
    """Stage the writes to ``targets`` (and ``config``, committed last) until the block ends.

    Writers need not know: :func:`lbganim.io.atomic.atomic_path` hands its finished temporary
    file to the transaction instead of renaming it (from any thread: a video encoder's
    thread too). A target no writer produced is left as it was.
    """

    def __init__(self, targets, config=None):
        self.order = [Path(t) for t in targets if t is not None]
        if config is not None:
            self.order.append(Path(config))  # last: it describes the files before it
        self._staged: dict[str, Path] = {}
        self._keys = [_key(t) for t in self.order]

    def __enter__(self):
        with _LOCK:
            for k in self._keys:
                _STAGING[k] = self
        return self

    def stage(self, path, tmp) -> None:
        """Take over ``tmp``, the finished content of ``path``."""
        old = self._staged.get(_key(path))
        if old is not None and old != Path(tmp):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(old)
        self._staged[_key(path)] = Path(tmp)

    def __exit__(self, exc_type, exc, tb):
        with _LOCK:
            for k in self._keys:
                if _STAGING.get(k) is self:
                    del _STAGING[k]
        if exc_type is None:
            self.commit()
        else:
            self.abort()
        return False

    def commit(self) -> None:
        """Rename every staged file over its target, in order, with stop signals held."""
        with signals_held():
            try:
                for target, k in zip(self.order, self._keys):
                    tmp = self._staged.pop(k, None)
                    if tmp is not None:
                        try:
                            os.replace(tmp, target)
                        except OSError as e:
                            raise OSError(e.errno, e.strerror, str(target)) from None
            finally:
                self.abort()

    def abort(self) -> None:
        """Remove every staged file; the targets stay as they were."""
        for tmp in self._staged.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        self._staged.clear()


@contextlib.contextmanager
def signals_held():
    """Hold off SIGINT, SIGTERM and SIGHUP for the block; one that came is raised after it.

    The Python-level handlers are swapped (a C-level mask alone is not enough: a signal
    delivered to another thread still runs its Python handler in the main thread, between
    two renames). Outside the main thread the block just runs.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    came: list[int] = []
    old = {}
    try:
        for s in _STOP_SIGNALS:
            old[s] = signal.signal(s, lambda signum, frame: came.append(signum))
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if came:
            signal.raise_signal(came[0])  # the handler of before: KeyboardInterrupt, Stopped


# -- checks before any work ----------------------------------------------------------------

def check_name(path) -> None:
    """Refuse a path whose file name the file system cannot hold (over :data:`NAME_MAX`
    bytes); every shorter name works, its temporary name included."""
    name = os.fsencode(Path(path).name)
    if len(name) > NAME_MAX:
        raise LbganimError(f"cannot write {path}: its file name is {len(name)} bytes long "
                           f"(the most is {NAME_MAX})")


def check_writable(path) -> None:
    """Before any work: ``path`` can be created or replaced: it is no folder, its name fits,
    and the nearest existing folder above it takes a new file (tried, not guessed from the
    mode bits: root writes through them, a read-only mount or /proc does not take files)."""
    import tempfile

    p = Path(path)
    check_name(p)
    if os.fspath(path).endswith(("/", os.sep)) or p.is_dir():
        raise LbganimError(f"cannot write {path}: it is a directory")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise LbganimError(f"cannot write {p}: {parent} is not a directory")
            try:
                fd, probe = tempfile.mkstemp(prefix=".lbg-", suffix=".probe", dir=parent)
            except OSError as e:
                raise LbganimError(f"cannot write {p}: {parent}: {e.strerror or e}") from None
            os.close(fd)
            os.unlink(probe)
            return


def refuse_collisions(named) -> None:
    """Refuse two outputs of one run that name the same file.

    ``named``: (what, files) pairs, ``files`` an iterable of paths (a sequence's frames);
    ``what`` is how the refusal names that output.
    """
    seen: dict[str, tuple[int, str]] = {}
    for i, (what, files) in enumerate(named):
        for f in files:
            k = _key(f)
            other = seen.get(k)
            if other is not None and other[0] != i:
                raise LbganimError(f"outputs {other[1]} and {what} would both write {f}: give them "
                                   "different names")
            seen[k] = (i, what)


# -- folders of frames ------------------------------------------------------------------------

def read_marker(folder) -> dict | None:
    """The run marker of ``folder`` (None: there is none or it is unreadable)."""
    import tomllib

    try:
        return tomllib.loads((Path(folder) / MARKER).read_text())
    except (OSError, ValueError):
        return None


def write_marker(folder, *, finished: bool, config_text: str | None = None) -> None:
    """Mark ``folder`` as holding this run's frames (``finished`` once the run ended well)."""
    from .atomic import write_text

    digest = _digest(config_text)
    write_text(Path(folder) / MARKER,
               "# lbganim: this folder's frames come from one render; --resume continues it\n"
               f"finished = {'true' if finished else 'false'}\nconfig = \"{digest}\"\n")


def _digest(config_text) -> str:
    import hashlib

    return hashlib.sha256((config_text or "").encode()).hexdigest()[:16]


def claim_folders(folders, *, resume: bool, replace: bool, config_text=None) -> None:
    """Before any work: make each folder of frames this run's.

    ``folders``: (folder, match, what) triples: ``match(name)`` tells the file names the run
    would write there. A folder holding such files is refused with a one-line reason, unless
    ``resume`` (they are kept: the render continues them) or ``replace`` (they are removed,
    after every folder was checked). Then each folder gets its marker, ``finished = false``.
    """
    folders = list(folders)
    found = []
    for folder, match, what in folders:
        folder = Path(folder)
        old = sorted(f for f in _names(folder) if match(f)) if folder.is_dir() else []
        found.append(old)
        if not old or replace:
            continue
        marker = read_marker(folder)
        example = folder / old[0]
        if resume:  # the frames kept must be of these parameters
            if marker is not None and config_text is not None and marker.get("config") != _digest(config_text):
                raise LbganimError(f"cannot resume {what}: {folder} holds frames of other parameters "
                                   "(give --replace to start again)")
            continue
        if marker is None:
            raise LbganimError(f"{what}: {folder} already holds {len(old)} file(s) that no render "
                               f"of lbganim marked as its own (such as {example}): choose another "
                               "folder, or give --replace to delete them first")
        if not marker.get("finished", False):
            raise LbganimError(f"{what}: {folder} holds the frames of an unfinished render "
                               f"({len(old)} files): --resume continues it (with its --points-dir), "
                               "--replace starts again")
        raise LbganimError(f"{what}: {folder} holds another render's frames ({len(old)} files, such "
                           f"as {example}): give --replace to replace them, or another folder")
    for (folder, _, _), old in zip(folders, found):
        folder = Path(folder)
        if replace and not resume:
            for name in old:
                with contextlib.suppress(FileNotFoundError):
                    (folder / name).unlink()
        folder.mkdir(parents=True, exist_ok=True)
        write_marker(folder, finished=False, config_text=config_text)


def finish_folders(folders, config_text=None) -> None:
    """The run that claimed ``folders`` ended well: their markers say ``finished = true``."""
    for folder in {_key(f): Path(f) for f in folders}.values():
        write_marker(folder, finished=True, config_text=config_text)


def _names(folder: Path):
    with os.scandir(folder) as it:
        for e in it:
            if not e.name.startswith(".") and e.is_file(follow_symlinks=False):
                yield e.name
