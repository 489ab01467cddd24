"""Memory estimates made before work, so a too-large input is refused with one line
instead of dying mid-way with a MemoryError (or the kernel's OOM killer).

The limit is the smallest of: the memory the system says is available
(``MemAvailable``), the process's address-space and data limits (``ulimit -v``/``-d``)
less what it already uses, and a cgroup v2 ``memory.max`` less its ``memory.current``.
"""
from __future__ import annotations

import math
import os
import resource

from .errors import LbganimError

#: Bytes per input pixel of a still stippling run besides the decoded picture: the
#: float32 grey and darkness, the float64 prefix tables (3 of them, 5 for the variance
#: and map size models), and the conversion temporaries.
STIPPLE_BYTES_PER_PIXEL = 4 + 4 + 8 * 3 + 16
STIPPLE_BYTES_PER_PIXEL_EXTRA_TABLES = STIPPLE_BYTES_PER_PIXEL + 8 * 2
#: Prefix tables an animation keeps (lbganim.stipple.cells.TablePool): the frame being
#: stippled, the last one, those prepared ahead, and one spare.
FRAME_TABLES = 6
#: Per pixel of an animation frame on top of that: RGB frame, 8-bit grey, flow (2 float32)
#: for two frames, a rendered frame in the encoder's queue, and the other frames' tables.
ANIMATE_BYTES_PER_PIXEL = 2 * (3 + 1 + 8) + 4 * 3 + 8 * 3 * (FRAME_TABLES - 1)


def _meminfo_available() -> float:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return math.inf


def _vm_size() -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return 0.0


def _rlimit_left() -> float:
    left = math.inf
    for name in ("RLIMIT_AS", "RLIMIT_DATA"):
        lim = getattr(resource, name, None)
        if lim is None:
            continue
        soft, _ = resource.getrlimit(lim)
        if soft != resource.RLIM_INFINITY:
            left = min(left, soft - _vm_size())
    return left


def _cgroup_left() -> float:
    try:
        with open("/proc/self/cgroup") as f:
            line = next((ln for ln in f if ln.startswith("0::")), None)
        if line is None:
            return math.inf
        base = "/sys/fs/cgroup" + line.strip()[3:]
        with open(os.path.join(base, "memory.max")) as f:
            text = f.read().strip()
        if text == "max":
            return math.inf
        with open(os.path.join(base, "memory.current")) as f:
            used = float(f.read().strip())
        return float(text) - used
    except (OSError, ValueError, StopIteration):
        return math.inf


def available_bytes() -> float:
    """The memory this process can still allocate, as far as the system tells (inf if unknown)."""
    return max(0.0, min(_meminfo_available(), _rlimit_left(), _cgroup_left()))


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB"


def check_memory(need_bytes: float, what: str) -> None:
    """Refuse, with one line, work that needs more memory than is available."""
    have = available_bytes()
    if need_bytes > have:
        raise LbganimError(f"{what} needs about {_gib(need_bytes)} of memory but only {_gib(have)} "
                           f"is available: use a smaller input")


#: More dots than this in one picture is refused (the stippler is linear in the dots, but a
#: run of millions of dots takes hours and its outputs are unusable).
MAX_DOTS = 2_000_000
#: ... and more than this many dots per pixel: dots far below a pixel draw nothing.
MAX_DOTS_PER_PIXEL = 2.0


def dot_limit(width: int, height: int) -> int:
    """The most dots a ``width`` x ``height`` picture may get."""
    return int(min(MAX_DOTS, MAX_DOTS_PER_PIXEL * width * height))


def smallest_dot(sp) -> float:
    """The smallest dot diameter the size model of ``sp`` (StippleParams) can choose."""
    return sp.size if sp.size_model == "constant" else sp.size_min


def check_dots(sp, width: int, height: int, mass: float | None = None, what: str = "the picture"):
    """Refuse parameters that would make more dots than :func:`dot_limit`, before any work.

    ``mass`` is the density's total ink (input pixel² units); None takes the worst case of
    an animation, every pixel black (mass = width * height). Counts: ``points``,
    ``initial_points`` and mass / (the ink of the smallest dot).
    """
    import math

    limit = dot_limit(width, height)
    where = f"{what} ({width}x{height})"
    for name, n in (("--points", sp.points), ("--initial-points", sp.initial_points)):
        if n > limit:
            raise LbganimError(f"{name} {n} is more dots than {where} can hold (at most {limit})")
    if sp.points:
        return  # the dot size is then found for the count
    m = float(width * height) if mass is None else float(mass)
    d = smallest_dot(sp)
    if m > limit * (math.pi / 4.0) * d * d:  # (m / ink > limit, without dividing by a tiny ink)
        expected = m / (math.pi / 4.0) / d / d
        flag = "--size" if sp.size_model == "constant" else "--size-min"
        need = math.sqrt(4.0 * m / (math.pi * limit))
        raise LbganimError(f"{flag} {d:g} would give about {expected:,.0f} dots on {where}, more than "
                           f"{limit:,}: use a larger size ({flag} >= {need:.3g})")


#: Stroke points of a plotter SVG (about 12 bytes each): beyond this the pen width is far
#: below the dots' (a spiral of thousands of turns a dot) and the file runs to gigabytes.
MAX_PLOT_VERTICES = 50_000_000

#: Pens of a palette: each is its own stippler and coverage map, and the separation's
#: Gauss-Newton solve grows with their square; no plotter holds more.
MAX_INKS = 32

#: Local worker processes a core: beyond this they only wait for the CPU, each holding its
#: own imports (numpy, numba, OpenCV, Dask: about 250 MB) and a shot's frames.
WORKERS_PER_CORE = 4
WORKER_BYTES = 300 * 2**20


def cores() -> int:
    """The CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def check_workers(n: int) -> None:
    """Refuse, before any process starts, ``--workers n`` far beyond the cores or the memory."""
    c = cores()
    most = WORKERS_PER_CORE * c
    if n > most:
        raise LbganimError(f"--workers {n} is far beyond the {c} CPU cores here (at most {most}, "
                           f"{WORKERS_PER_CORE} a core): more workers only wait for the CPU")
    check_memory(n * WORKER_BYTES, f"--workers {n} (a process each)")
