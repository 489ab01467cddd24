"""The sample inputs shipped in the package (lbganim/samples: hopper.jpg, a photograph;
bump.png, a height map; blob.ply, a closed mesh), found by name from any folder: an
input path that does not exist and names a sample (``hopper.jpg`` or
``samples/hopper.jpg``) is read from the package."""
from __future__ import annotations

from pathlib import Path

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def names() -> list[str]:
    return sorted(p.name for p in SAMPLES.iterdir() if p.is_file()) if SAMPLES.is_dir() else []


def resolve(path):
    """``path`` itself where it exists or names no sample, else the shipped sample's path."""
    p = Path(path)
    if p.exists() or p.parent.as_posix() not in (".", "samples"):
        return path
    q = SAMPLES / p.name
    return q if q.is_file() else path
