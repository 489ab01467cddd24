"""Video files as frames: one ffmpeg subprocess (the binary of imageio-ffmpeg) per pass,
frames piped as raw RGB, never the whole clip in memory; its log read back for a one-line
reason when a file is missing, corrupt, truncated or cut short (see :mod:`.frames`)."""
from __future__ import annotations

import logging
import re
import subprocess
import threading

import numpy as np

from lbganim.errors import LbganimError
from lbganim.io.ffmpeg import ffmpeg_exe, ffmpeg_is_modern, file_arg
from lbganim.io.frames import DEFAULT_FPS, FrameSource

log = logging.getLogger(__name__)


_LEVEL_TAG = re.compile(r"\[(trace|debug|verbose|info|warning|error|fatal|panic)\]\s*")
_ERROR_TAG = re.compile(r"\[(error|fatal|panic)\]")
_COMPONENT = re.compile(r"\[[^\]]*@ ?0x[0-9a-fA-F]+\]\s*")
_OUTPUT_VIDEO = re.compile(r"^\s*Stream #\d+:\d+.*: Video: ")


def _clean(line: str) -> str:
    return _COMPONENT.sub("", _LEVEL_TAG.sub("", line)).strip()


def _ffmpeg_reason(lines) -> str:
    """Pick the most telling line of an ffmpeg log (an iterable of lines, or one string)."""
    if isinstance(lines, str):
        lines = lines.splitlines()
    lines = [_clean(ln) for ln in lines]
    lines = [ln for ln in lines if ln]
    text = "\n".join(lines)
    if "moov atom not found" in text:
        return ("no index (moov atom) found: the file is corrupt, not really an MP4/MOV, or its "
                "recording was interrupted")
    if "matches no streams" in text or "does not contain any stream" in text:
        return "the file has no video stream"
    if "partial file" in text:
        return "the file is cut short (partial file)"
    if "Invalid data found when processing input" in text:
        return "invalid data: not a video ffmpeg can read"
    if "No such file or directory" in text:
        return "no such file"
    for ln in reversed(lines):
        if re.search(r"error|invalid|corrupt|fail|missing|truncat", ln, re.IGNORECASE):
            return ln[:200]
    return (lines[-1] if lines else "ffmpeg failed")[:200]


def _split_top_level(text: str):
    """Split an ffmpeg stream description on commas that are not inside parentheses."""
    return [part.strip() for part in re.split(r",\s*(?![^()]*\))", text)]


def _snap_fps(fps: float) -> float:
    """ffmpeg prints rates with 2 decimals: map 29.97 back to 30000/1001 and 24.0 to 24."""
    if abs(fps - round(fps)) < 1e-6:
        return float(round(fps))
    n = round(fps * 1.001)
    if n > 0 and abs(fps - n / 1.001) < 0.005:
        return n / 1.001
    return fps


def _parse_header(lines):
    """Meta data from ffmpeg's log: duration, input codec / pix_fmt / fps, output size."""
    meta = {"duration": None, "fps": None, "codec": None, "pix_fmt": None, "size": None}
    in_output = False
    for raw in lines:
        ln = _clean(raw)
        if meta["duration"] is None:
            m = re.search(r"Duration:\s*(\d+):(\d+):(\d+(?:\.\d+)?)", ln)
            if m:
                meta["duration"] = 3600 * int(m.group(1)) + 60 * int(m.group(2)) + float(m.group(3))
        if ln.startswith("Output #"):
            in_output = True
        elif _OUTPUT_VIDEO.match(ln):
            desc = ln.split(": Video: ", 1)[1]
            parts = _split_top_level(desc)
            if not in_output and meta["codec"] is None:
                meta["codec"] = desc.split(None, 1)[0] if desc else None
                meta["pix_fmt"] = parts[1] if len(parts) > 1 else None
                m = re.search(r"(\d+(?:\.\d+)?)\s+fps", desc) or re.search(r"(\d+(?:\.\d+)?)\s+tbr", desc)
                if m and float(m.group(1)) > 0:
                    meta["fps"] = _snap_fps(float(m.group(1)))
            elif in_output:
                for part in parts:
                    m = re.match(r"(\d+)x(\d+)\b", part)
                    if m:
                        meta["size"] = (int(m.group(1)), int(m.group(2)))
                        break
                break
    return meta


class _FfmpegReader:
    """One ffmpeg process decoding the first video stream to raw RGB on a pipe.

    The log (stderr) is drained by a thread: it yields the header (sizes, rate, duration) and the
    error lines, which tell a truncated or corrupt file from a clean end. ``close()`` always
    reaps the process and closes every pipe.
    """

    _KEEP = 200

    def __init__(self, path: str, start: int, limit):
        modern = ffmpeg_is_modern()
        cmd = [ffmpeg_exe(), "-hide_banner", "-nostdin", "-nostats",
               "-loglevel", "level+info" if modern else "info", "-i", file_arg(path),
               "-map", "0:v:0",
               *(("-fps_mode", "passthrough") if modern else ("-vsync", "0")), "-an", "-sn", "-dn"]
        if start > 0:
            cmd += ["-vf", f"select=gte(n\\,{start})"]
        if limit is not None:
            cmd += ["-frames:v", str(limit)]
        cmd += ["-f", "rawvideo", "-pix_fmt", "rgb24", "pipe:1"]
        self.modern = modern
        self.lines: list[str] = []
        self.errors: list[str] = []
        self.header_lines: list[str] | None = None
        self._header_event = threading.Event()
        self._head: list[str] = []
        self._in_output = False
        try:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE, bufsize=0)
        except OSError as exc:
            raise LbganimError(f"{path}: cannot start ffmpeg ({exc})") from None
        try:  # fewer wake-ups per frame on Linux (F_SETPIPE_SZ); harmless to skip elsewhere
            import fcntl

            fcntl.fcntl(self.proc.stdout.fileno(), 1031, 1 << 20)
        except (ImportError, OSError, ValueError):
            pass
        self._thread = threading.Thread(target=self._pump, name="ffmpeg-log", daemon=True)
        self._thread.start()
        if not self._header_event.wait(timeout=120):
            self.close()
            raise LbganimError(f"{path}: ffmpeg gave no stream information within 120 s")
        self.meta = _parse_header(self.header_lines) if self.header_lines is not None else None

    def _add(self, line: str):
        self.lines.append(line)
        if len(self.lines) > 2 * self._KEEP:
            del self.lines[: self._KEEP]
        is_error = _ERROR_TAG.search(line) if self.modern else re.search(r"error|invalid", line, re.I)
        if is_error and len(self.errors) < 50:
            self.errors.append(line)
        if self.header_lines is None:
            self._head.append(line)
            clean = _clean(line)
            if clean.startswith("Output #"):
                self._in_output = True
            elif self._in_output and _OUTPUT_VIDEO.match(clean):
                self.header_lines = self._head
                self._header_event.set()

    def _pump(self):
        stream = self.proc.stderr
        rest = b""
        try:
            while True:
                chunk = stream.read(65536)
                if not chunk:
                    break
                parts = re.split(rb"[\r\n]+", rest + chunk)
                rest = parts.pop()
                for p in parts:
                    if p.strip():
                        self._add(p.decode("utf-8", "replace"))
            if rest.strip():
                self._add(rest.decode("utf-8", "replace"))
        except (OSError, ValueError):
            pass
        finally:
            self._header_event.set()

    def read_into(self, out: np.ndarray) -> int:
        """Fill ``out`` (C-contiguous uint8) from the pipe; return the bytes read (< size at EOF)."""
        view = memoryview(out).cast("B")
        got, n = 0, view.nbytes
        stdout = self.proc.stdout
        while got < n:
            k = stdout.readinto(view[got:])
            if not k:
                break
            got += k
        return got

    def finish(self) -> int:
        """After EOF on the pipe: wait for ffmpeg and the log thread; return the exit status."""
        try:
            rc = self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self._thread.join(timeout=5)
        return rc

    def close(self):
        proc = getattr(self, "proc", None)
        if proc is None:
            return
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                try:
                    stream.close()
                except OSError:
                    pass
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.proc = None


class VideoSource(FrameSource):
    """Frames of a video file, streamed from an ffmpeg subprocess (the binary of imageio-ffmpeg).

    Opening starts ffmpeg and decodes the first selected frame, so a missing, corrupt, empty or
    too-short file fails at :func:`open_source` rather than mid-way. That decoder is kept for the
    first pass; later passes start a new one.

    A pass that ends early because the file is truncated or partly corrupt does not raise: it yields
    what could be decoded, then sets ``truncated`` and ``warning``. A pass counts as cut short when
    ffmpeg exits with an error or stops inside a frame, or when it logged errors and ended more than
    one frame before the count implied by the container's duration × rate. Errors logged while every
    expected frame still came out (concealed damage) set ``warning`` only.

    Attributes
    ----------
    codec, pix_fmt : str or None
        The stream's codec and pixel format as ffmpeg reports them (e.g. "h264",
        "yuv420p(tv, bt709, progressive)").

    Notes
    -----
    Rotation metadata is applied by ffmpeg (``size`` is the displayed size). An alpha channel in the
    video stream is dropped by ffmpeg, not composited over white.
    """

    kind = "video"

    def __init__(self, path: str, *, start=0, frames=None, resize=None, fps=None):
        self._primed = None
        reader = self._open_reader(path, start, frames)
        meta = reader.meta
        own_fps, duration = meta["fps"], meta["duration"]
        estimate = int(round(duration * own_fps)) if own_fps and duration else None
        self._estimate = estimate
        self._own_fps = own_fps
        self.codec = meta["codec"]
        self.pix_fmt = meta["pix_fmt"]
        w, h = meta["size"]
        first = np.empty((h, w, 3), np.uint8)
        got = reader.read_into(first)
        if got < first.nbytes:
            rc = reader.finish()
            errors, lines = reader.errors, reader.lines
            reader.close()
            if got or rc != 0 or errors:
                raise LbganimError(f"{path}: cannot decode the first frame: "
                                   f"{_ffmpeg_reason(errors or lines)}")
            if start == 0:
                raise LbganimError(f"{path}: the video has no frames")
            about = f" (it has about {estimate} frames)" if estimate else ""
            raise LbganimError(f"{path}: start={start} is beyond the end of the video{about}")
        super().__init__(path, fps=fps if fps is not None else (own_fps or DEFAULT_FPS),
                         source_size=(w, h), start=start, frames=frames, resize=resize, total=estimate)
        self._primed = (reader, first)

    @staticmethod
    def _open_reader(path, start, limit) -> _FfmpegReader:
        reader = _FfmpegReader(str(path), start, limit)
        if reader.meta is None or reader.meta["size"] is None:
            reader.finish()
            reason = _ffmpeg_reason(reader.errors or reader.lines)
            reader.close()
            raise LbganimError(f"{path}: cannot read video: {reason}")
        return reader

    def __iter__(self):
        if self._primed is not None:
            reader, frame = self._primed
            self._primed = None
        else:
            reader, frame = self._open_reader(self.path, self.start, self._limit), None
        w, h = self.source_size
        count = 0
        try:
            while True:
                if frame is None:
                    frame = np.empty((h, w, 3), np.uint8)
                    got = reader.read_into(frame)
                    if got < frame.nbytes:
                        self._end_of_stream(reader, count, partial=got > 0)
                        return
                yield self.start + count, self._finish_frame(frame)
                frame = None
                count += 1
                if self._limit is not None and count >= self._limit:
                    return
        finally:
            reader.close()

    def _end_of_stream(self, reader: _FfmpegReader, count: int, partial: bool):
        rc = reader.finish()
        end = self.start + count
        problem = rc != 0 or partial
        short = self._estimate is not None and end < self._estimate - 1
        if problem or (reader.errors and short):
            reason = _ffmpeg_reason(reader.errors or reader.lines) if (reader.errors or rc) else \
                "ffmpeg stopped inside a frame"
            about = f" of about {self._estimate}" if self._estimate else ""
            self._flag_truncated(f"{self.path}: video is truncated or corrupt, it ends after frame "
                                 f"{end - 1}{about} ({reason}); yielded {count} frames")
        elif reader.errors:
            self.warning = (f"{self.path}: ffmpeg reported decoding errors "
                            f"({_ffmpeg_reason(reader.errors)}); all {count} frames were yielded")
            log.info("%s", self.warning)
        if self._limit is None or count < self._limit:
            self._set_total(end)

    def close(self):
        if self._primed is not None:
            reader, _ = self._primed
            self._primed = None
            reader.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - never raise from a finaliser
            pass
