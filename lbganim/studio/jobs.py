"""Renders started from the studio: the ``lbganim video`` command itself, in a child
process, so a render from the page and the same render from a shell run the same code
and write the same files. One at a time; a closed tab does not stop it (the server owns
it), a cancel stops it the way a stop signal stops the command (no partial output)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..errors import LbganimError


def video_argv(input, config, *, outputs=(), points_dir=None, start: int = 0,
               frames: int | None = None) -> list[str]:
    """The ``lbganim video`` argument list of a studio render: the one place the studio
    speaks to the video pipeline (checked by the command's own parser before it runs:
    ``Studio.commands.check_video``)."""
    argv = ["video", str(input), "--config", str(config), "-q"]
    for o in outputs:
        argv += ["-o", str(o)]
    if points_dir is not None:
        argv += ["--points-dir", str(points_dir)]
    if start:
        argv += ["--start", str(int(start))]
    if frames is not None:
        argv += ["--frames", str(int(frames))]
    return argv


class Job:
    """One ``lbganim video`` run in a child process; progress from its points files."""

    def __init__(self, kind: str, argv: list[str], points_dir: Path, total: int | None,
                 outputs: list[Path]):
        self.kind = kind
        self.argv = argv
        self.points_dir = Path(points_dir)
        self.total = total
        self.outputs = outputs
        self.state = "running"
        self.message = ""
        self.started = time.time()
        self.cancelled = False
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self.proc = subprocess.Popen([sys.executable, "-m", "lbganim", *argv], env=env,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        self.waiter = threading.Thread(target=self._wait, name=f"studio-{kind}", daemon=True)
        self.waiter.start()

    def _wait(self):
        with self.proc.stderr:
            err = self.proc.stderr.read()
        rc = self.proc.wait()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        if self.cancelled:
            self.state, self.message = "cancelled", "cancelled; no partial output was left"
        elif rc == 0:
            self.state = "done"
        else:
            self.state = "failed"
            self.message = lines[-1] if lines else f"lbganim video exited with status {rc}"

    def frames_done(self) -> int:
        try:
            return sum(1 for p in self.points_dir.iterdir() if p.name.startswith("frame_")
                       and p.name.endswith(".npz"))
        except OSError:
            return 0

    def cancel(self):
        if self.proc.poll() is None:
            self.cancelled = True
            self.proc.send_signal(signal.SIGTERM)

    def wait(self, timeout=None) -> str:
        self.waiter.join(timeout)
        return self.state

    def status(self) -> dict:
        done = self.frames_done()
        frac = (done / self.total) if self.total else None
        if self.state == "done":
            frac = 1.0
        return dict(kind=self.kind, state=self.state, message=self.message, frames=done,
                    total=self.total, progress=frac,
                    outputs=[p.name for p in self.outputs if self.state == "done" and p.exists()])


class Jobs:
    """The one job slot (a render or a preview) of a studio."""

    def __init__(self):
        self.lock = threading.Lock()
        self.job: Job | None = None
        self.owner = None

    def start(self, kind, argv, points_dir, total, outputs, owner=None) -> Job:
        with self.lock:
            if self.job is not None and self.job.state == "running":
                raise LbganimError(f"the studio is busy with a {self.job.kind} "
                                   f"({self.job.frames_done()} of {self.job.total or '?'} frames): "
                                   f"wait for it or cancel it")
            self.job = Job(kind, argv, points_dir, total, outputs)
            self.owner = owner
            return self.job

    def cancel(self):
        with self.lock:
            if self.job is not None:
                self.job.cancel()

    def close(self):
        """Stop a running job and wait for it (the server is stopping)."""
        job = self.job
        if job is not None and job.state == "running":
            job.cancel()
            job.wait(30)
