"""Triangle meshes: reading, checking and repairing, adjacency, height fields, writing.

A mesh here is a :class:`Mesh`: float64 vertices (NV, 3), int64 faces (NF, 3) with a
consistent counter-clockwise winding, and the adjacency the kernels walk. Reading and
writing go through trimesh (OFF, PLY, OBJ, STL), except the common case of a PLY file of
triangles, which numpy reads and writes directly: trimesh parses an ASCII PLY line by line
(0.9 s for the 36k-vertex Stanford bunny, its import another 0.4 s; numpy: 0.05 s).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import LbganimError

FORMATS = (".off", ".ply", ".obj", ".stl")
#: the largest coordinate magnitude a mesh may have (its square, and products of
#: squares in the quality measures, stay far from float64 overflow)
MAX_COORDINATE = 1e60


@dataclass
class Mesh:
    """A checked, manifold triangle mesh.

    ``face_adj[t, k]`` is the face across edge (F[t, k], F[t, k + 1 mod 3]) or -1 on the
    boundary; ``vf_start``/``vf_face`` list the faces around each vertex (CSR);
    ``corners`` (int64) are boundary vertices the remesh must keep (a height field's four
    corners).
    """

    V: np.ndarray
    F: np.ndarray
    face_adj: np.ndarray
    vf_start: np.ndarray
    vf_face: np.ndarray
    corners: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_boundary_edges(self) -> int:
        return int((self.face_adj < 0).sum())

    @property
    def watertight(self) -> bool:
        return self.n_boundary_edges == 0

    def face_areas(self) -> np.ndarray:
        return triangle_areas(self.V, self.F)

    def area(self) -> float:
        return float(self.face_areas().sum())

    def euler(self) -> int:
        return euler_characteristic(self.F, len(self.V))

    def diagonal(self) -> float:
        return float(np.linalg.norm(self.V.max(0) - self.V.min(0)))

    def vertex_areas(self) -> np.ndarray:
        """A third of the area of every face around each vertex (barycentric cells)."""
        a = np.zeros(len(self.V))
        np.add.at(a, self.F.ravel(), np.repeat(self.face_areas() / 3.0, 3))
        return a


def triangle_areas(V, F) -> np.ndarray:
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def euler_characteristic(F, n_vertices=None) -> int:
    F = np.asarray(F)
    nv = len(np.unique(F)) if n_vertices is None else n_vertices
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    ne = len(np.unique(e, axis=0))
    return int(nv - ne + len(F))


def edge_table(F):
    """Directed edges (F[t, k], F[t, k + 1]) and their undirected key, per (t, k)."""
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    return a, b, lo.astype(np.int64) * (int(F.max()) + 1 if len(F) else 1) + hi


def build(V, F, *, check=True) -> Mesh:
    """Adjacency of a mesh; with ``check``, refuses edges shared by more than two faces and
    fixes an inconsistent winding where the mesh allows it."""
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    nf = len(F)
    a, b, key = edge_table(F)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    counts = np.diff(np.r_[starts, len(ks)])
    if check and np.any(counts > 2):
        raise LbganimError(f"the mesh is not manifold: {int((counts > 2).sum())} edges are shared "
                           "by more than two triangles")
    adj = np.full(3 * nf, -1, np.int64)
    two = starts[counts == 2]
    e1, e2 = order[two], order[two + 1]
    adj[e1] = e2 // 3
    adj[e2] = e1 // 3
    if check and np.any(a[e1] == a[e2]):
        # neighbours traverse their shared edge the same way: orient consistently
        F = _fix_winding(V, F)
        return build(V, F, check=False)
    vf_face = np.argsort(F.ravel(), kind="stable") // 3
    vf_start = np.zeros(len(V) + 1, np.int64)
    np.cumsum(np.bincount(F.ravel(), minlength=len(V)), out=vf_start[1:])
    return Mesh(V, F, adj.reshape(nf, 3), vf_start, vf_face.astype(np.int64))


def _fix_winding(V, F):
    from .orient import orient

    return orient(F)


def clean(V, F, values=None):
    """Repair what can be repaired: repeated corners, duplicate vertices, zero-area and
    duplicate faces, unreferenced vertices; NaN or infinite vertices are refused.
    ``values`` (per input vertex) follow the vertices. Returns V, F, values, and a dict of what was repaired."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    fixed = {}
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise LbganimError("the mesh has no triangles")
    if np.any(F < 0) or np.any(F >= len(V)):
        raise LbganimError("the mesh has faces that refer to missing vertices")
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    bad = np.flatnonzero(used & ~np.isfinite(V).all(axis=1))
    if len(bad):
        # not a degenerate triangle: a number that is not one (a broken export)
        raise LbganimError(f"{len(bad)} of the mesh's vertices have NaN or infinite coordinates "
                           f"(the first: vertex {bad[0]} at ({', '.join(f'{x:g}' for x in V[bad[0]])}))")
    big = float(np.abs(V[used]).max()) if used.any() else 0.0
    if big > MAX_COORDINATE:
        # areas and normals square the coordinates: beyond this they overflow
        raise LbganimError(f"the mesh's coordinates reach {big:.3g}, too large to compute with "
                           f"(at most {MAX_COORDINATE:g}): rescale the mesh")
    ok = np.ones(len(F), bool)
    uv, inv = _unique_rows(V)
    if len(uv) < len(V):
        fixed["merged duplicate vertices"] = len(V) - len(uv)
        if values is not None:
            first = np.full(len(uv), -1)
            first[inv[::-1]] = np.arange(len(V))[::-1]
            values = np.asarray(values)[first]
        V, F = uv, inv.reshape(-1)[F]
    ok &= (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])
    scale = float(np.ptp(V[np.isfinite(V).all(1)], axis=0).max()) if len(V) else 0.0
    area = np.zeros(len(F))
    area[ok] = triangle_areas(V, F[ok])
    ok &= area > 1e-14 * scale * scale
    s = np.sort(F, axis=1)
    o = np.lexsort(s.T[::-1])
    dup = np.zeros(len(F), bool)
    dup[o[1:]] = np.all(s[o[1:]] == s[o[:-1]], axis=1)
    ok &= ~dup
    if not ok.all():
        fixed["removed degenerate or duplicate triangles"] = int((~ok).sum())
    F = F[ok]
    if len(F) == 0:
        raise LbganimError("the mesh has no non-degenerate triangles")
    used = np.unique(F)
    if len(used) < len(V):
        fixed["removed unreferenced vertices"] = len(V) - len(used)
        remap = np.full(len(V), -1, np.int64)
        remap[used] = np.arange(len(used))
        V, F = V[used], remap[F]
        if values is not None:
            values = values[used]
    return V, F, values, fixed


def _unique_rows(X):
    """Unique rows of X (sorted lexicographically) and the inverse map; faster than
    np.unique(axis=0), which sorts a structured view."""
    o = np.lexsort(X.T[::-1])
    Xs = X[o]
    new = np.r_[True, np.any(Xs[1:] != Xs[:-1], axis=1)]
    inv = np.empty(len(X), np.int64)
    inv[o] = np.cumsum(new) - 1
    return Xs[new], inv


def read_mesh(path, values=None) -> tuple[Mesh, dict, np.ndarray | None]:
    """Read and check a mesh file; returns the mesh, what was repaired, and ``values``
    (per vertex of the file, or None) in the mesh's vertex order. A shipped sample is
    found by name (:mod:`lbganim.io.samples`)."""
    from ..io.samples import resolve

    path = Path(resolve(path))
    if not path.exists():
        raise LbganimError(f"mesh file not found: {path}")
    if path.is_dir():
        raise LbganimError(f"cannot read mesh {path}: it is a directory")
    if path.suffix.lower() not in FORMATS:
        raise LbganimError(f"cannot read {path}: unknown mesh type {path.suffix or '(none)'} "
                           f"(supported: {', '.join(FORMATS)})")
    ext = path.suffix.lower()
    try:
        if ext in (".off", ".stl"):
            from ..limits import check_memory
            from . import formats

            # the text's lines and their numbers as Python objects
            check_memory(formats.BYTES_PER_FILE_BYTE * path.stat().st_size, f"reading {path}")
            data = path.read_bytes()
            VF = formats.read_off(data) if ext == ".off" else formats.read_stl(data)
        else:
            VF = read_ply_triangles(path) if ext == ".ply" else None
        if VF is None:
            import trimesh

            m = trimesh.load(str(path), force="mesh", process=False)
            VF = np.asarray(m.vertices), np.asarray(m.faces)
        V, F = VF
    except LbganimError as e:
        raise LbganimError(f"cannot read mesh {path}: {e}") from None
    except ModuleNotFoundError:
        # trimesh guesses the text encoding of a file that is not UTF-8 with an optional module
        raise LbganimError(f"cannot read mesh {path}: it is not a readable {ext[1:].upper()} file "
                           "(not UTF-8 text, nor a binary layout lbganim reads)") from None
    except Exception as e:  # trimesh raises many kinds on bad files
        raise LbganimError(f"cannot read mesh {path}: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    if len(F) == 0:
        raise LbganimError(f"{path} has no triangles")
    if values is not None and len(values) != len(V):
        raise LbganimError(f"the density file has {len(values)} values but {path} has {len(V)} vertices")
    V, F, values, fixed = clean(V, F, values)
    return build(V, F), fixed, values


def write_mesh(path, V, F):
    """Write a mesh atomically; the format follows the extension (PLY: binary little-endian,
    float32 coordinates and int32 indices, as trimesh writes it)."""
    from ..io.atomic import atomic_path

    ext = Path(path).suffix.lower()
    if ext == ".ply":
        data = ply_bytes(V, F)
    else:
        import trimesh

        m = trimesh.Trimesh(np.asarray(V, np.float64), np.asarray(F, np.int64), process=False)
        data = m.export(file_type=ext[1:])
    with atomic_path(path) as tmp:
        tmp.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))


def ply_bytes(V, F) -> bytes:
    """A binary little-endian PLY file of triangles."""
    V = np.asarray(V)
    F = np.asarray(F)
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(V)}\n"
            "property float x\nproperty float y\nproperty float z\n"
            f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    face = np.empty(len(F), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face["n"] = 3
    face["i"] = F
    return head.encode("ascii") + np.ascontiguousarray(V, "<f4").tobytes() + face.tobytes()


#: PLY scalar types and their numpy codes
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def read_ply_triangles(path):
    """(V, F) of a PLY file holding one vertex element of scalar properties (x, y, z among
    them) and one face element of triangles only (one list property), ASCII or binary; None
    for anything else (quads, more elements or face properties, texture coordinates...),
    which trimesh reads instead."""
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        return None
    nl = data.find(b"\n", end)
    if nl < 0:
        return None
    lines = [ln.split() for ln in data[:end].decode("ascii", "replace").splitlines()[1:]]
    fmt, elements = None, []
    for ln in lines:
        if not ln or ln[0] in ("comment", "obj_info"):
            continue
        if ln[0] == "format" and len(ln) >= 2:
            fmt = ln[1]
        elif ln[0] == "element" and len(ln) == 3:
            elements.append((ln[1], int(ln[2]), []))
        elif ln[0] == "property" and elements:
            elements[-1][2].append(ln[1:])
        else:
            return None
    if len(elements) != 2 or elements[0][0] != "vertex" or elements[1][0] != "face":
        return None
    (_, nv, vprops), (_, nf, fprops) = elements
    if any(len(p) != 2 or p[0] not in _PLY_TYPES for p in vprops):
        return None
    names = [p[1] for p in vprops]
    if not {"x", "y", "z"} <= set(names) or len(fprops) != 1:
        return None
    fp = fprops[0]
    if len(fp) != 4 or fp[0] != "list" or fp[1] not in _PLY_TYPES or fp[2] not in _PLY_TYPES \
            or fp[3] not in ("vertex_indices", "vertex_index"):
        return None
    xyz = [names.index(c) for c in "xyz"]
    body = data[nl + 1:]
    if fmt == "ascii":
        import io

        parts = body.split(b"\n", nv)
        if len(parts) < nv + (1 if nf else 0):
            return None
        try:
            v = np.loadtxt(io.BytesIO(b"\n".join(parts[:nv])), dtype=np.float64, comments=None,
                           ndmin=2) if nv else np.zeros((0, len(names)))
            f = np.loadtxt(io.BytesIO(parts[nv] if nf else b""), dtype=np.int64, comments=None,
                           ndmin=2, max_rows=nf) if nf else np.zeros((0, 4), np.int64)
        except ValueError:
            return None  # faces other than triangles, or rows of other lengths
        if v.shape != (nv, len(names)) or f.shape != (nf, 4) or np.any(f[:, 0] != 3):
            return None
        # the declared precision, as a binary file of the same mesh holds it
        V = np.column_stack([v[:, k].astype(_PLY_TYPES[vprops[k][0]]) for k in xyz]).astype(np.float64)
        return V, f[:, 1:]
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    if order is None:
        return None
    vdt = np.dtype([(f"p{k}", order + _PLY_TYPES[p[0]]) for k, p in enumerate(vprops)])
    fdt = np.dtype([("n", order + _PLY_TYPES[fp[1]]), ("i", order + _PLY_TYPES[fp[2]], (3,))])
    if len(body) != nv * vdt.itemsize + nf * fdt.itemsize:
        return None
    v = np.frombuffer(body, vdt, count=nv)
    f = np.frombuffer(body, fdt, count=nf, offset=nv * vdt.itemsize)
    if np.any(f["n"] != 3):
        return None
    V = np.column_stack([v[f"p{k}"].astype(np.float64) for k in xyz])
    return V, f["i"].astype(np.int64)


def height_field(grey: np.ndarray, height: float) -> Mesh:
    """A grid mesh over a height map: the pixel in row r, column c becomes the vertex
    (c + 0.5, r + 0.5, height * grey[r, c]) (docs/formats.md pixel coordinates), two triangles
    per square of four pixel centres, counter-clockwise seen from +z."""
    grey = np.asarray(grey, dtype=np.float64)
    h, w = grey.shape
    if h < 2 or w < 2:
        raise LbganimError(f"a height map needs at least 2x2 pixels (got {w}x{h})")
    yy, xx = np.mgrid[0:h, 0:w]
    V = np.column_stack([xx.ravel() + 0.5, yy.ravel() + 0.5, height * grey.ravel()])
    idx = np.arange(h * w).reshape(h, w)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    # (a, b, c) with b = a + x and c = a + y is counter-clockwise seen from +z
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([b, d, c])])
    m = build(V, F, check=False)
    m.corners = np.array([idx[0, 0], idx[0, -1], idx[-1, 0], idx[-1, -1]], np.int64)
    return m


def icosphere(subdivisions: int = 3, radius: float = 1.0) -> Mesh:
    """A unit icosphere (for tests and demos)."""
    t = (1.0 + 5 ** 0.5) / 2.0
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        ue, inv = np.unique(e, axis=0, return_inverse=True)
        mid = len(V) + inv.reshape(3, -1).T  # midpoints of edges 01, 12, 20
        V = np.vstack([V, 0.5 * (V[ue[:, 0]] + V[ue[:, 1]])])
        a, b, c = F.T
        ab, bc, ca = mid.T
        F = np.concatenate([np.column_stack(x) for x in
                            ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
    V = radius * V / np.linalg.norm(V, axis=1, keepdims=True)
    return build(V, F, check=False)


def torus(n_major: int = 64, n_minor: int = 32, R: float = 1.0, r: float = 0.4) -> Mesh:
    """A torus grid mesh around the z axis (for tests)."""
    u, v = np.meshgrid(np.arange(n_major) * 2 * np.pi / n_major,
                       np.arange(n_minor) * 2 * np.pi / n_minor, indexing="ij")
    V = np.column_stack([((R + r * np.cos(v)) * np.cos(u)).ravel(),
                         ((R + r * np.cos(v)) * np.sin(u)).ravel(), (r * np.sin(v)).ravel()])
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = (i * n_minor + j).ravel()
    b = (((i + 1) % n_major) * n_minor + j).ravel()
    c = (i * n_minor + (j + 1) % n_minor).ravel()
    d = (((i + 1) % n_major) * n_minor + (j + 1) % n_minor).ravel()
    F = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return build(V, F, check=False)
