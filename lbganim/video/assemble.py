"""Assembly of a parallel render's videos: the shots' segments joined without re-encoding
(ffmpeg's concat demuxer), or the frames encoded again from the points files."""
from __future__ import annotations

import shutil
import subprocess
import uuid
from pathlib import Path
from typing import TYPE_CHECKING

from .pipeline import POINTS_NAME, Output

if TYPE_CHECKING:
    from .distributed import Job
    from .shots import Shot


def assemble(job: Job, shots: list[Shot], segments: dict) -> list[bool]:
    """Write each video output of ``job`` from its segments (``segments``: (output, shot's
    first frame) -> file), or from its points files; then remove the work folder. Returns,
    per video output, whether it was joined without re-encoding."""
    joined = []
    n = shots[-1].end if shots else 0
    for k, o in enumerate(job.videos):
        ok = job.segmented(k) and concat_segments([segments[k, s.first] for s in shots], o.path, n)
        if not ok:
            encode_from_points(job, o, n)
        joined.append(ok)
    shutil.rmtree(job.work, ignore_errors=True)
    return joined


def concat_segments(segments, path, n_frames: int) -> bool:
    """Join video segments into ``path`` without re-encoding (ffmpeg's concat demuxer).

    False (and ``path`` untouched) if ffmpeg fails or the result has not ``n_frames`` frames.
    """
    import imageio_ffmpeg

    from ..io.atomic import atomic_path

    path = Path(path)
    listing = Path(segments[0]).parent / f"concat-{uuid.uuid4().hex[:8]}.txt"
    # the demuxer's quoting: a ' inside a quoted name is written '\''
    listing.write_text("".join("file '" + str(Path(s).resolve()).replace("'", "'\\''") + "'\n"
                               for s in segments))
    fmt = {".mp4": "mp4", ".m4v": "mp4", ".mov": "mov", ".mkv": "matroska"}[path.suffix.lower()]
    try:
        with atomic_path(path) as tmp:
            cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostats", "-loglevel", "error",
                   "-y", "-f", "concat", "-safe", "0", "-i", str(listing), "-map", "0:v", "-c", "copy"]
            if fmt in ("mp4", "mov"):
                cmd += ["-movflags", "+faststart"]
            # the frames written, from ffmpeg's own progress report: a second ffmpeg run to
            # count them cost 0.3 s at the end of every parallel render (measured)
            cmd += ["-progress", "pipe:1", "-f", fmt, "file:" + str(tmp)]
            p = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True)
            if p.returncode != 0 or _progress_frames(p.stdout, tmp) != n_frames:
                raise _NotJoined
    except _NotJoined:
        return False
    finally:
        listing.unlink(missing_ok=True)
    return True


class _NotJoined(Exception):
    pass


def _progress_frames(report: bytes, path) -> int:
    """Frames written, the last ``frame=`` of an ffmpeg ``-progress`` report (counted in
    ``path`` when the report has none)."""
    lines = [ln for ln in report.decode("ascii", "replace").splitlines() if ln.startswith("frame=")]
    try:
        return int(lines[-1].split("=", 1)[1])
    except (IndexError, ValueError):
        return count_frames(path)


def count_frames(path) -> int:
    """Video frames in a file, counted by ffmpeg without decoding."""
    import imageio_ffmpeg

    try:
        return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])
    except (RuntimeError, OSError, ValueError):
        return -1


def encode_from_points(job: Job, output: Output, n_frames: int):
    """Render frames 0..n-1 from the points files and encode them (the sequential way:
    the same frame writer, drawing and encoder settings)."""
    from ..io.points import load_points
    from .pipeline import FrameWriter, make_animator

    writer = FrameWriter([output], make_animator(job.params, None), fps=job.fps, size=job.size,
                         render=job.params.render)
    try:
        for n in range(n_frames):
            writer.write(n, load_points(Path(job.points_dir) / POINTS_NAME.format(n)))
        writer.close()
    except BaseException:
        writer.abort()
        raise
