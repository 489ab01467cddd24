"""Checks of a run's outputs before any work: none is an input of the run (nor the same
file under another name), none collides with another output, each can be written."""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import LbganimError
from .patterns import sidecar
from .transaction import check_writable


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


def check_animation_outputs(outputs, points_dir, n: int, density_out=None):
    """Every output of an animation writable, and no two naming one file (a sequence's
    frames among the first ``n`` numbers, the points files, videos and their sidecars)."""
    from .patterns import FramePattern
    from .transaction import refuse_collisions
    from ..video.pipeline import POINTS_NAME, density_output

    seqs = [(o.path, o) for o in outputs if o.kind not in ("video", "still")]
    if density_out is not None:
        seqs.append((f"--density-out {density_out}", density_output(density_out)))
    named = [(o.path, [o.path]) for o in outputs if o.kind in ("video", "still")]
    # videos of one render share their config beside them when their names differ only
    # in the extension (v.mp4, v.gif: v.config.toml, the same text)
    configs = sorted({_real(sidecar(o.path)) for o in outputs if o.kind in ("video", "still")})
    for o in outputs:
        if o.kind in ("video", "still"):
            check_writable(o.path)
            check_writable(sidecar(o.path))
    named += [(f"the config {c}", [c]) for c in configs]
    by_folder: dict[str, list] = {}
    for what, o in seqs:
        pat = FramePattern.parse(o.path)
        check_writable(pat.path(n - 1))  # the longest name
        by_folder.setdefault(_real(pat.folder), []).append((what, pat))
    if points_dir:
        check_writable(Path(points_dir) / POINTS_NAME.format(n - 1))
        by_folder.setdefault(_real(points_dir), []).append(
            (f"--points-dir {points_dir}", FramePattern(Path(points_dir), POINTS_NAME.replace("{:", "{0:"))))
    for folder, pats in by_folder.items():
        videos = [(w, f) for w, fs in named for f in fs if _real(os.path.dirname(_real(f))) == folder]
        for what, pat in pats:
            hit = next((v for v, f in videos if pat.matches(os.path.basename(f))), None)
            if hit is not None:
                raise LbganimError(f"outputs {hit} and {what} would both write files named like "
                                   f"{os.path.basename(hit)}: give them different names")
        if len(pats) > 1:  # the same frame's name from two patterns (one folder: names suffice)
            seen: dict[str, int] = {}
            for i, (what, pat) in enumerate(pats):
                for k in range(n):
                    name = pat.name(k)
                    j = seen.setdefault(name, i)
                    if j != i:
                        raise LbganimError(f"outputs {pats[j][0]} and {what} would both write "
                                           f"{pat.path(k)}: give them different names")
    refuse_collisions(named)


def check_animation_run(outputs, points_dir, n_frames, inputs, sp, rp, size, what, layers=1,
                        density_out=None):
    """Before any work on an animation: every file it would write (videos and their
    sidecars, each frame of a sequence, the points files and their config) must not be an
    input, nor a file another of its outputs writes, and must be writable; the memory of a
    frame and the dot count must fit.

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
        if o.kind in ("video", "still"):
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
    check_animation_outputs(outputs, points_dir, n, density_out)
    w, h = size
    # the frame and up to 4 queued copies; colour: the inks' coverages and reflectance too
    raster = (5 * 5 if layers == 1 else 120) * rp.scale ** 2 if outputs else 0
    check_memory(w * h * (layers * (STIPPLE_BYTES_PER_PIXEL + ANIMATE_BYTES_PER_PIXEL) + raster),
                 f"a {w}x{h} frame of {what}")
    check_dots(sp, w, h, None, what=f"a frame of {what}")
