"""Readers of the OFF and STL mesh files, whose headers are checked against what the file
holds: a count that the file does not hold, a face line read as a vertex or a truncated
binary file is refused with a one-line message that says so, never read as a mesh.

Each reader returns (V float64 (NV, 3), F int64 (NF, 3)); OFF polygons are split into fans
of triangles. Non-finite coordinates and faces referring to missing vertices are left to
:func:`lbganim.surface.mesh.clean`, which names them.
"""
from __future__ import annotations

import numpy as np

from ..errors import LbganimError

#: memory of reading a file, per byte of it (an ASCII OFF's lines and their numbers as
#: Python objects: a peak of 25 times a 0.7 MB icosphere file, by tracemalloc; a binary
#: STL needs far less)
BYTES_PER_FILE_BYTE = 40


def _plural(n: int, word: str) -> str:
    return f"{n:,} {word}" + ("" if n == 1 else "s")


def _text(data: bytes, kind: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise LbganimError(f"not a text {kind} file (byte {e.start} is not text)") from None


def read_off(data: bytes):
    """(V, F) of an ASCII OFF file (``OFF``, ``COFF``, ``NOFF``, ``STOFF``... keywords,
    ``#`` comments; columns after x, y, z are ignored)."""
    text = _text(data, "OFF")
    rows = []  # (line number, tokens) of every line that holds data
    for k, line in enumerate(text.splitlines(), 1):
        tok = line.split("#", 1)[0].split()
        if tok:
            rows.append((k, tok))
    if not rows or not rows[0][1][0].upper().endswith("OFF"):
        raise LbganimError("not an OFF file (it does not start with OFF)")
    key = rows[0][1][0].upper()
    if "4" in key or key.startswith("N") and key[1:2].isdigit():
        raise LbganimError(f"{key} files (not 3D) are not supported")
    if len(rows[0][1]) > 1 and rows[0][1][1].upper() == "BINARY":
        raise LbganimError("binary OFF files are not supported (write it as ASCII OFF or PLY)")
    head = rows[0][1][1:]
    body = rows[1:]
    if not head:  # the counts on their own line
        if not body:
            raise LbganimError("the OFF file ends after its keyword (no vertex and face counts)")
        (line_no, head), body = body[0], body[1:]
    else:
        line_no = rows[0][0]
    try:
        counts = [int(t) for t in head[:3]]
    except ValueError:
        raise LbganimError(f"line {line_no}: the OFF counts must be whole numbers "
                           f"(got {' '.join(head[:3])})") from None
    if len(counts) < 2 or min(counts) < 0:
        raise LbganimError(f"line {line_no}: the OFF header needs the vertex and face counts "
                           f"(got {' '.join(head) or 'nothing'})")
    nv, nf = counts[0], counts[1]
    if len(body) != nv + nf:
        raise LbganimError(f"the header says {nv:,} {'vertex' if nv == 1 else 'vertices'} "
                           f"and {_plural(nf, 'face')} ({nv + nf:,} lines of data) but the file holds "
                           f"{_plural(len(body), 'line')} of data after the header")
    width = len(body[0][1]) if nv else 3
    for k, (line_no, tok) in enumerate(body[:nv]):
        if len(tok) != width or width < 3:
            raise LbganimError(f"line {line_no}: vertex {k} has {len(tok)} numbers where "
                               f"{'the first vertex has ' + str(width) if k else 'x y z are needed'}: "
                               f"the header's counts ({nv:,} vertices, {nf:,} faces) do not match the file")
    try:
        V = np.array([[float(t) for t in tok[:3]] for _, tok in body[:nv]], np.float64).reshape(nv, 3)
    except ValueError as e:
        bad = next(n for n, tok in body[:nv] if not _all_float(tok[:3]))
        raise LbganimError(f"line {bad}: a vertex coordinate is not a number ({e})") from None
    tris = []
    for j, (line_no, tok) in enumerate(body[nv:]):
        try:
            k = int(tok[0])
            poly = [int(t) for t in tok[1:k + 1]]
        except ValueError:
            k, poly = 0, []
        # k, then k indices, then at most a colour (1, 3 or 4 numbers)
        if k < 3 or len(poly) != k or len(tok) - 1 - k not in (0, 1, 3, 4):
            raise LbganimError(f"line {line_no}: face {j} is not 'k i1 ... ik' with k >= 3 "
                               f"(got '{' '.join(tok[:8])}{' ...' if len(tok) > 8 else ''}')")
        tris += [(poly[0], poly[i], poly[i + 1]) for i in range(1, k - 1)]
    return V, np.array(tris, np.int64).reshape(-1, 3)


def _all_float(tok) -> bool:
    try:
        [float(t) for t in tok]
    except ValueError:
        return False
    return True


#: a binary STL triangle: normal, three corners (float32 each), attribute count (uint16)
_STL_TRIANGLE = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")])


def read_stl(data: bytes):
    """(V, F) of a binary or ASCII STL file: every triangle's three corners as their own
    vertices (the repair merges the shared ones)."""
    if len(data) >= 84:
        n = int(np.frombuffer(data, "<u4", count=1, offset=80)[0])
        if len(data) == 84 + 50 * n:
            t = np.frombuffer(data, _STL_TRIANGLE, count=n, offset=84)
            V = t["corners"].reshape(-1, 3).astype(np.float64)
            return V, np.arange(3 * n, dtype=np.int64).reshape(-1, 3)
    if not data.lstrip()[:5].lower() == b"solid":
        if len(data) < 84:
            raise LbganimError(f"not an STL file: {len(data)} bytes, shorter than a binary STL's "
                               "84-byte header, and not ASCII STL text")
        raise LbganimError(f"not an STL file: its header says {_plural(n, 'triangle')}, which take "
                           f"{84 + 50 * n:,} bytes, but the file holds {len(data):,} (truncated?), "
                           "and it is not ASCII STL text")
    return _read_ascii_stl(_text(data, "STL"))


def _read_ascii_stl(text: str):
    tok = text.split()
    low = [t.lower() for t in tok]
    facets = low.count("facet")
    ends = low.count("endfacet")
    at = [i for i, t in enumerate(low) if t == "vertex"]
    try:
        V = np.array([[float(x) for x in tok[i + 1:i + 4]] for i in at], np.float64).reshape(-1, 3)
    except ValueError:
        raise LbganimError("an ASCII STL vertex line holds something other than three numbers") from None
    if "endsolid" not in low:
        raise LbganimError("the ASCII STL file ends without 'endsolid' (truncated?)")
    if facets != ends or len(at) != 3 * facets:
        raise LbganimError(f"the ASCII STL file has {_plural(facets, 'facet')}, "
                           f"{_plural(ends, 'endfacet')} and {_plural(len(at), 'vertex line')} "
                           "(3 a facet): it is truncated or not STL")
    return V, np.arange(len(V), dtype=np.int64).reshape(-1, 3)
