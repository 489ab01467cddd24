"""The remesh: the restricted Delaunay triangulation of the final points (the dual of the
restricted Voronoi cells, Yan et al. 2009).

Each corner where three cells (i, a, b) meet inside a triangle gives the dual triangle
(i, a, b), counter-clockwise about the input's normal there (the kernel reports it from
each of the three cells; duplicates are merged). Where the sampling is too coarse for
the surface (a cell that is not a disk, a Voronoi edge crossing the surface twice) the
dual can have an edge with more than two triangles or a flipped triangle: those are
removed, and the holes they leave are closed by fans where a hole's boundary allows it.
"""
from __future__ import annotations

import numpy as np

from .mesh import triangle_areas


def restricted_delaunay(xyz, cells, mesh):
    """Triangles int64 (M, 3) over the points ``xyz`` from their cells' triple corners."""
    n = len(xyz)
    cap = cells.triples.shape[1]
    cnt = np.minimum(cells.n_triples, cap)
    rows = np.repeat(np.arange(n), cnt)
    col = np.arange(len(rows)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    T = np.column_stack([rows, cells.triples[rows, col, 0], cells.triples[rows, col, 1]])
    face = cells.faces[rows, 1 + col]
    # canonical rotation: smallest index first, orientation kept
    r = np.argmin(T, axis=1)
    T = np.stack([T[np.arange(len(T)), (r + k) % 3] for k in range(3)], axis=1)
    T, first, votes = np.unique(T, axis=0, return_index=True, return_counts=True)
    face = face[first]
    # a triangle and its reverse: keep the one more cells reported
    key = np.sort(T, axis=1)
    _, inv, kc = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    keep = np.ones(len(T), bool)
    for g in np.flatnonzero(kc > 1):
        members = np.flatnonzero(inv == g)
        best = members[np.argmax(votes[members])]
        keep[members] = False
        keep[best] = True
    T, face, votes = T[keep], face[keep], votes[keep]
    # orientation against the input's normal where the corner was found
    fn = np.cross(mesh.V[mesh.F[face, 1]] - mesh.V[mesh.F[face, 0]],
                  mesh.V[mesh.F[face, 2]] - mesh.V[mesh.F[face, 0]])
    tn = np.cross(xyz[T[:, 1]] - xyz[T[:, 0]], xyz[T[:, 2]] - xyz[T[:, 0]])
    flip = np.einsum("ij,ij->i", fn, tn) < 0
    T[flip] = T[flip][:, [0, 2, 1]]
    T = _manifold(T, votes)
    return T


def _edges(T):
    a = T.ravel()
    b = T[:, [1, 2, 0]].ravel()
    return np.minimum(a, b), np.maximum(a, b)


def _manifold(T, votes):
    """Remove triangles until no edge has more than two (the least reported go first)."""
    for _ in range(10):
        if len(T) == 0:  # too few points for any corner where three cells meet
            break
        lo, hi = _edges(T)
        key = lo * (int(T.max()) + 1) + hi
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        bad = cnt[inv].reshape(-1, 3) > 2
        if not bad.any():
            break
        worst = np.flatnonzero(bad.any(axis=1))
        # on each over-full edge drop the triangles reported by fewest cells
        order = worst[np.argsort(votes[worst], kind="stable")]
        drop = order[: max(1, len(order) - 2 * int(np.unique(key.reshape(-1, 3)[bad]).size))]
        keep = np.ones(len(T), bool)
        keep[drop] = False
        T, votes = T[keep], votes[keep]
    return T


def mesh_report(T, n_points=None):
    """Counts that tell whether a triangle set is a closed manifold: edges with one face
    (boundary), with more than two (non-manifold), the Euler characteristic, and how many
    points no triangle uses."""
    lo, hi = _edges(T)
    key = lo * (int(T.max()) + 1) + hi
    _, cnt = np.unique(key, return_counts=True)
    used = np.unique(T)
    nv = len(used)
    return {"boundary_edges": int((cnt == 1).sum()), "nonmanifold_edges": int((cnt > 2).sum()),
            "euler": int(nv - len(cnt) + len(T)),
            "unused_points": int((n_points or nv) - nv)}


def degenerate(xyz, T, tol=1e-12):
    a = triangle_areas(xyz, T)
    return a <= tol * float(np.ptp(xyz, axis=0).max()) ** 2


def _angle_at(P, A, B):
    """Angle at P in triangle (P, A, B), radians (rows)."""
    u = A - P
    v = B - P
    c = np.einsum("ij,ij->i", u, v) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-300)
    return np.arccos(np.clip(c, -1.0, 1.0))


def flip_keeps_surface(V, u, v, c, d, cos_turn: float) -> bool:
    """Whether flipping edge (u, v) of the triangles (u, v, c) and (v, u, d) to (c, d)
    keeps the surface: the pair is flat across the edge (its normals within ``cos_turn``,
    no crease) and neither new triangle (u, d, c), (d, v, c) is degenerate or turns away
    from the pair's mean normal by more than that."""
    o1 = np.cross(V[v] - V[u], V[c] - V[u])
    o2 = np.cross(V[u] - V[v], V[d] - V[v])
    if o1 @ o2 < cos_turn * np.linalg.norm(o1) * np.linalg.norm(o2):
        return False
    old = o1 + o2
    old /= max(np.linalg.norm(old), 1e-300)
    n1 = np.cross(V[d] - V[u], V[c] - V[u])
    n2 = np.cross(V[v] - V[d], V[c] - V[d])
    l1, l2 = np.linalg.norm(n1), np.linalg.norm(n2)
    return not (l1 <= 0 or l2 <= 0 or n1 @ old < cos_turn * l1 or n2 @ old < cos_turn * l2)


def delaunay_flips(V, F, rounds=4, max_turn_deg=15.0):
    """Flip edges whose opposite angles add up to more than 180 degrees (the Delaunay
    criterion in each triangle's own plane), where the old pair is flat within
    ``max_turn_deg``, the two new triangles stay within it of the pair's normal and the new
    edge does not exist yet.

    Where four cells meet almost at one point the dual's choice of diagonal is decided by
    rounding and curvature; the flip picks the better one. Returns a new F.
    """
    F = F.copy()
    cos_turn = np.cos(np.radians(max_turn_deg))
    for _ in range(rounds):
        a = F.ravel()
        b = F[:, [1, 2, 0]].ravel()
        opp = F[:, [2, 0, 1]].ravel()
        n = int(F.max()) + 1
        key = np.minimum(a, b) * n + np.maximum(a, b)
        order = np.argsort(key, kind="stable")
        ks = key[order]
        pair = np.flatnonzero(ks[1:] == ks[:-1])
        if not len(pair):
            break
        e1, e2 = order[pair], order[pair + 1]
        ang = _angle_at(V[opp[e1]], V[a[e1]], V[b[e1]]) + _angle_at(V[opp[e2]], V[a[e2]], V[b[e2]])
        cand = np.flatnonzero(ang > np.pi + 1e-9)
        if not len(cand):
            break
        cand = cand[np.argsort(-ang[cand], kind="stable")]
        edges = set(key.tolist())
        touched = np.zeros(len(F), bool)
        flipped = 0
        for k in cand:
            h1, h2 = e1[k], e2[k]
            f1, f2 = h1 // 3, h2 // 3
            if touched[f1] or touched[f2]:
                continue
            u, v, c, d = a[h1], b[h1], opp[h1], opp[h2]
            if c == d or min(c, d) * n + max(c, d) in edges:
                continue
            if not flip_keeps_surface(V, u, v, c, d, cos_turn):
                continue  # a crease, or the new pair would turn away from the old
            F[f1] = (u, d, c)
            F[f2] = (d, v, c)
            touched[f1] = touched[f2] = True
            edges.discard(min(u, v) * n + max(u, v))
            edges.add(min(c, d) * n + max(c, d))
            flipped += 1
        if not flipped:
            break
    return F


def smooth_obtuse(V, F, project, passes=3, obtuse_deg=120.0):
    """Move each interior vertex at an angle wider than ``obtuse_deg`` to the mean of its
    one-ring, back on the surface (``project(P, rows)`` maps (M, 3) points, the new places
    of vertices ``rows``, onto the input).

    The dual of a relaxed cell set still has a few vertices squeezed towards an edge of
    their ring (a four-sided cell beside a density gradient); the one-ring mean opens the
    angle. A move that would turn a triangle over (against its normal before) is undone.
    Returns new vertex positions.
    """
    V = V.copy()
    nv = len(V)
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = lo * nv + hi
    u, cnt = np.unique(key, return_counts=True)
    boundary = np.zeros(nv, bool)
    boundary[(u[cnt == 1] // nv)] = True
    boundary[(u[cnt == 1] % nv)] = True
    e = np.unique(np.column_stack([lo, hi]), axis=0)
    deg = np.bincount(e.ravel(), minlength=nv)
    for _ in range(passes):
        ang = np.stack([_angle_at(V[F[:, k]], V[F[:, (k + 1) % 3]], V[F[:, (k + 2) % 3]])
                        for k in range(3)], axis=1)
        bad = np.unique(F[np.degrees(ang) > obtuse_deg])
        bad = bad[~boundary[bad]]
        if not len(bad):
            break
        s = np.zeros((nv, 3))
        np.add.at(s, e[:, 0], V[e[:, 1]])
        np.add.at(s, e[:, 1], V[e[:, 0]])
        mean = s[bad] / np.maximum(deg[bad], 1)[:, None]
        before = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        old = V[bad].copy()
        V[bad] = project(mean, bad)
        after = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        turned = np.einsum("ij,ij->i", before, after) <= 0
        if turned.any():
            undo = np.isin(bad, F[turned])
            V[bad[undo]] = old[undo]
    return V
