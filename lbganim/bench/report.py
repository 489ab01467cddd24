"""The benchmark report: ``docs/benchmarks.md``, written by ``make bench``.

``lbganim bench --report FILE`` runs the parts as usual (their tables still go to the
terminal) and also collects what each part printed into one Markdown file headed by the
date, the machine (cores, CPU model, load average before and after the run) and the commit
of the code that was measured (``git rev-parse HEAD``, ``+dirty`` when the tree has
uncommitted changes other than the report itself). The file is written atomically, and
only when every part finished, so a stopped or failed run leaves the previous report.
"""
from __future__ import annotations

import contextlib
import io
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

#: the package's repository root, where a git checkout keeps its ``.git``
ROOT = Path(__file__).resolve().parents[2]

#: the load average (1 min) per usable core above which the report says it was made under load
BUSY_LOAD_PER_CORE = 0.5


@dataclass
class Machine:
    cpu: str
    cores: int
    usable: int
    load_before: tuple[float, float, float] | None
    load_after: tuple[float, float, float] | None = None


@dataclass
class Report:
    """What the report file says: header facts and one preformatted section per part."""
    date: str
    machine: Machine
    commit: str
    command: str
    sections: list[tuple[str, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what ``platform`` knows)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() in ("model name", "Hardware", "cpu model") and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def load_average() -> tuple[float, float, float] | None:
    try:
        return tuple(round(v, 2) for v in os.getloadavg())
    except (AttributeError, OSError):
        return None


def machine() -> Machine:
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count() or 1
    return Machine(cpu=cpu_model(), cores=os.cpu_count() or usable, usable=usable,
                   load_before=load_average())


def commit(root=ROOT, exclude=()) -> str:
    """``git rev-parse HEAD`` of ``root``, with ``+dirty`` when tracked files differ from it
    (paths in ``exclude``, such as the report itself, do not count)."""
    def git(*args):
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=30)

    try:
        head = git("rev-parse", "HEAD")
        if head.returncode != 0:
            return "unknown (not a git checkout)"
        specs = ["."] + [f":(exclude){os.path.relpath(Path(p).resolve(), root)}" for p in exclude]
        status = git("status", "--porcelain", "--untracked-files=no", "--", *specs)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown (git not available)"
    dirty = status.returncode != 0 or bool(status.stdout.strip())
    return head.stdout.strip() + ("+dirty" if dirty else "")


def _load(v) -> str:
    return " / ".join(f"{x:.2f}" for x in v) if v else "unknown"


def render(report: Report) -> str:
    """The report as Markdown: a title, the header lines, then each section's text in a
    fenced block (the parts print fixed-width tables)."""
    m = report.machine
    lines = ["# Benchmarks", ""]
    lines += [f"> {n}" for n in report.notes]
    if report.notes:
        lines.append("")
    lines += [
        "Written by `make bench` (`lbganim bench --report docs/benchmarks.md`); do not edit by "
        "hand: run it again on a quiet machine after the code changes.",
        "",
        f"- date: {report.date}",
        f"- machine: {m.cpu}, {m.cores} cores ({m.usable} usable), "
        f"{platform.system()} {platform.machine()}",
        f"- load average (1 / 5 / 15 min): {_load(m.load_before)} before, "
        f"{_load(m.load_after)} after",
        f"- commit: `{report.commit}`",
        f"- command: `{report.command}`",
        f"- python {platform.python_version()}",
        "",
    ]
    for title, text in report.sections:
        body = text.strip("\n")
        fence = "```"
        while fence in body:  # a fence longer than any run of backticks inside
            fence += "`"
        lines += [f"## {title}", "", fence + "text", body, fence, ""]
    return "\n".join(lines)


def notes_for(m: Machine, quick: bool) -> list[str]:
    notes = []
    if m.load_before and m.load_before[0] > BUSY_LOAD_PER_CORE * m.usable:
        notes.append(f"Generated under load (load average {m.load_before[0]:.2f} on {m.usable} "
                     f"usable cores when it started): these figures are not representative.")
    if quick:
        notes.append("Made with `--quick`: fewer repeats and shorter clips than `make bench`.")
    return notes


def write(path, report: Report) -> None:
    from ..io.atomic import write_text

    write_text(path, render(report))


class _Tee(io.TextIOBase):
    """Writes to the terminal and keeps a copy."""

    def __init__(self, stream):
        self.stream, self.copy = stream, io.StringIO()

    def write(self, s):
        self.stream.write(s)
        self.copy.write(s)
        return len(s)

    def flush(self):
        self.stream.flush()


class Collector:
    """Runs benchmark parts, printing as before, and keeps each part's output as a section."""

    def __init__(self, path, command: str, quick: bool = False):
        self.path, self.quick = Path(path), quick
        self.machine = machine()
        # the code measured is the code at the start
        self.report = Report(date=time.strftime("%Y-%m-%d %H:%M:%S %Z"), machine=self.machine,
                             commit=commit(exclude=[path]), command=command)

    @contextlib.contextmanager
    def section(self, title: str):
        tee = _Tee(sys.stdout)
        with contextlib.redirect_stdout(tee):
            yield
        self.report.sections.append((title, tee.copy.getvalue()))

    def write(self) -> Path:
        self.machine.load_after = load_average()
        self.report.notes = notes_for(self.machine, self.quick)
        write(self.path, self.report)
        return self.path
