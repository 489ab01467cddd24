"""The points file (docs/formats.md): NPZ with xy, diameter, id, width, height [, frame]."""
from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from ..errors import LbganimError
from .atomic import write_bytes

FIELDS = ("xy", "diameter", "id", "width", "height")
#: deflate level of the arrays in a points file. Every frame of a render with --points-dir
#: (and every frame of a parallel render) writes one, on the frame loop's thread. Measured
#: on 29.6k dots with the animation's state: level 6 (np.savez_compressed) 86 ms and
#: 936 KB; level 1 34 ms and 971 KB; stored 1.8 ms and 1.73 MB.
DEFLATE_LEVEL = 1


def save_points(path, xy, diameter, ids, width, height, frame=None, **extra) -> None:
    """Write a points file atomically; ``extra`` arrays are stored too (e.g. ``next_id``)."""
    data = dict(xy=np.asarray(xy, np.float64).reshape(-1, 2),
                diameter=np.asarray(diameter, np.float64).reshape(-1),
                id=np.asarray(ids, np.int64).reshape(-1),
                width=np.int64(width), height=np.int64(height))
    if frame is not None:
        data["frame"] = np.int64(frame)
    data.update({k: np.asarray(v) for k, v in extra.items()})
    buf = io.BytesIO()
    # np.savez_compressed's layout (one NAME.npy member per array) at a faster level
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=DEFLATE_LEVEL) as z:
        for name, value in data.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, value, allow_pickle=False)
    write_bytes(path, buf.getvalue())


def load_points(path) -> dict:
    """Read a points file; checks the contract's fields and shapes."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise LbganimError(f"points file not found: {path}") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise LbganimError(f"cannot read points file {path}: {e}") from None
    missing = [k for k in FIELDS if k not in d]
    if missing:
        raise LbganimError(f"points file {path} lacks {', '.join(missing)}")
    n = len(d["id"])
    if d["xy"].shape != (n, 2) or d["diameter"].shape != (n,):
        raise LbganimError(f"points file {path} has inconsistent array shapes")
    d["width"] = int(d["width"])
    d["height"] = int(d["height"])
    if "frame" in d:
        d["frame"] = int(d["frame"])
    return d
