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
#: Per pixel of an animation frame on top of that: RGB frame, 8-bit grey, flow (2 float32)
#: for two frames, and a rendered frame in the encoder's queue.
ANIMATE_BYTES_PER_PIXEL = 2 * (3 + 1 + 8) + 4 * 3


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
                           f"is available: use a smaller input (or --resize for videos)")
