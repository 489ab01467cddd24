"""The remesh's last pass: no angle under a floor (20 degrees), no triangle under a Q floor.

The restricted Delaunay dual of a relaxed cell set is mostly fat, but where the density
changes fast (an ear, a thin handle) a few vertices sit so that one of their triangles is
a sliver. The pass visits only those triangles and, in turn, (1) flips one of their edges
where the pair's worse triangle gets better and the surface is flat enough across the
edge, and (2) moves one of their vertices along the surface, within a fraction of its
edges (a small pattern search over positions projected onto the input), to the place
where the worst triangle of its star is best. It never adds or removes a vertex, so the
vertex count, the closedness and the Euler characteristic stay as they are.

A triangle's score is min(smallest angle, 50 Q) in degrees: 20 for a triangle at the
angle floor, and for one at Q = 0.4 (Q = 6/sqrt(3) A / (p h), 1 when equilateral), so the
one number guards both Table 1 columns (a flat triangle with a 130 degree angle has fair
smallest angles but a low Q).
"""
from __future__ import annotations

import numpy as np

from .remesh import flip_keeps_surface

#: a triangle's score per unit of Q (Q 0.4 scores 20, the angle floor)
Q_SCALE = 50.0
#: the pattern search's directions in the tangent plane, and its step lengths (shares of
#: the star's mean edge length); the largest step keeps a vertex inside its own cell
DIRECTIONS = 12
STEPS = (0.3, 0.15, 0.07, 0.03)


def scores(V, F):
    """Each triangle's score, min(smallest angle in degrees, Q_SCALE * Q), float64 (M,)."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return _score(A, B, C)


def _score(A, B, C):
    a = np.linalg.norm(B - C, axis=-1)
    b = np.linalg.norm(C - A, axis=-1)
    c = np.linalg.norm(A - B, axis=-1)
    area = 0.5 * np.linalg.norm(np.cross(B - A, C - A), axis=-1)
    p = 0.5 * (a + b + c)
    h = np.maximum(np.maximum(a, b), c)
    lo = np.minimum(np.minimum(a, b), c)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = 6.0 / np.sqrt(3.0) * area / (p * h)
        # the smallest angle faces the shortest edge: sin = 2 area / (product of the others)
        s = np.clip(2.0 * area * lo / np.maximum(a * b * c, 1e-300), 0.0, 1.0)
    theta = np.degrees(np.arcsin(s))
    return np.nan_to_num(np.minimum(theta, Q_SCALE * q))


def _normals(V, F):
    return np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])


def _boundary_vertices(F, nv):
    i = F.ravel()
    j = F[:, [1, 2, 0]].ravel()
    key = np.minimum(i, j) * nv + np.maximum(i, j)
    u, cnt = np.unique(key, return_counts=True)
    b = np.zeros(nv, bool)
    b[u[cnt == 1] // nv] = True
    b[u[cnt == 1] % nv] = True
    return b


def _boundary_lines(V, F, straight_deg):
    """For each boundary vertex where the boundary runs straight (its two boundary edges
    turn by less than ``straight_deg``), the unit direction of the run; NaN elsewhere
    (interior vertices, corners, vertices on more than one boundary loop)."""
    nv = len(V)
    i = F.ravel()
    j = F[:, [1, 2, 0]].ravel()
    key = np.minimum(i, j) * nv + np.maximum(i, j)
    u, cnt = np.unique(key, return_counts=True)
    e = u[cnt == 1]
    a, b = e // nv, e % nv
    ends = np.concatenate([a, b])
    other = np.concatenate([b, a])
    order = np.argsort(ends, kind="stable")
    ends, other = ends[order], other[order]
    out = np.full((nv, 3), np.nan)
    first = np.flatnonzero(np.r_[True, ends[1:] != ends[:-1]])
    n = np.diff(np.r_[first, len(ends)])
    two = first[n == 2]
    v = ends[two]
    d1 = V[other[two]] - V[v]
    d2 = V[v] - V[other[two + 1]]
    l1 = np.linalg.norm(d1, axis=1)
    l2 = np.linalg.norm(d2, axis=1)
    ok = np.einsum("ij,ij->i", d1, d2) > np.cos(np.radians(straight_deg)) * l1 * l2
    d = V[other[two[ok]]] - V[other[two[ok] + 1]]
    out[v[ok]] = d / np.linalg.norm(d, axis=1)[:, None]
    return out


def _stars(F, nv):
    """The faces around each vertex: CSR (start (nv + 1,), faces)."""
    v = F.ravel()
    order = np.argsort(v, kind="stable")
    start = np.zeros(nv + 1, np.int64)
    np.cumsum(np.bincount(v, minlength=nv), out=start[1:])
    return start, order // 3


def _flip_pass(V, F, floor, max_turn_deg, boundary):
    """Flip edges of triangles scoring under ``floor`` where the pair's worse score rises;
    returns the number of flips (F is changed in place)."""
    s = scores(V, F)
    bad = np.flatnonzero(s < floor)
    if not len(bad):
        return 0
    nv = len(V)
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * nv + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    twin = np.full(len(key), -1, np.int64)
    same = np.flatnonzero(ks[1:] == ks[:-1])
    twin[order[same]] = order[same + 1]
    twin[order[same + 1]] = order[same]
    edges = set(key.tolist())
    val = np.bincount(np.unique(key) // nv, minlength=nv) + np.bincount(np.unique(key) % nv, minlength=nv)
    cos_turn = np.cos(np.radians(max_turn_deg))
    touched = np.zeros(len(F), bool)
    flips = 0
    for f in bad[np.argsort(s[bad], kind="stable")]:
        best = None
        for k in range(3):
            h1 = 3 * f + k
            h2 = twin[h1]
            if h2 < 0:
                continue
            g = h2 // 3
            if touched[f] or touched[g]:
                break
            u, v = F[f, k], F[f, (k + 1) % 3]
            c = F[f, (k + 2) % 3]
            d = F[g, (h2 % 3 + 2) % 3]
            if c == d or min(c, d) * nv + max(c, d) in edges or val[u] <= 3 or val[v] <= 3:
                continue
            if not flip_keeps_surface(V, u, v, c, d, cos_turn):
                continue  # a crease: the flip would move the surface
            before = min(s[f], s[g])
            after = float(_score(V[[u, d]], V[[d, v]], V[[c, c]]).min())
            if after > before + 1e-9 and (best is None or after > best[0]):
                best = (after, g, u, v, c, d)
        if best is None:
            continue
        _, g, u, v, c, d = best
        F[f] = (u, d, c)
        F[g] = (d, v, c)
        touched[f] = touched[g] = True
        edges.discard(min(u, v) * nv + max(u, v))
        edges.add(min(c, d) * nv + max(c, d))
        val[u] -= 1
        val[v] -= 1
        val[c] += 1
        val[d] += 1
        flips += 1
    return flips


def _move_pass(V, F, floor, project, boundary, lines, max_turn_deg):
    """Move vertices of triangles scoring under ``floor`` to raise their star's worst
    score; returns the number of vertices moved (V is changed in place)."""
    s = scores(V, F)
    bad = np.flatnonzero(s < floor)
    if not len(bad):
        return 0
    start, faces = _stars(F, len(V))
    cos_turn = np.cos(np.radians(max_turn_deg))
    ang = np.arange(DIRECTIONS) * (2 * np.pi / DIRECTIONS)
    moved = 0
    verts = np.unique(F[bad])
    # the worst first: a vertex's move changes its neighbours' stars
    vs = np.array([s[faces[start[v]:start[v + 1]]].min() for v in verts])
    for v in verts[np.argsort(vs, kind="stable")]:
        if boundary[v] and np.isnan(lines[v, 0]):
            continue  # a corner of the boundary, or a bend: it keeps its place
        star = faces[start[v]:start[v + 1]]
        T = F[star]
        n0 = _normals(V, T)
        nn = n0.sum(0)
        nn /= max(np.linalg.norm(nn), 1e-300)
        # the tangent plane's axes
        e1 = np.cross(nn, [1.0, 0.0, 0.0] if abs(nn[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nn, e1)
        ring = np.unique(T[T != v])
        h = float(np.linalg.norm(V[ring] - V[v], axis=1).mean())
        here = V[v].copy()
        V0 = here.copy()
        best = float(_score(V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]).min())
        if best >= floor:
            continue
        start_best = best
        if boundary[v]:  # along its straight boundary run only
            dirs = np.vstack([lines[v], -lines[v]])
            extra = np.empty((0, 3))
        else:
            dirs = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
            extra = V[ring].mean(0)[None]
        for step in STEPS:
            if best >= floor:
                break  # the smallest move that reaches the floor disturbs least
            for _ in range(3):
                P = np.vstack([here + step * h * dirs, extra])
                P = project(P, v)
                cand = np.repeat(P[:, None, :], len(T), axis=1)  # (K, |star|, 3)
                pts = [np.where((T[:, k] == v)[None, :, None], cand, V[T[:, k]][None]) for k in range(3)]
                sc = _score(*pts).min(axis=1)
                nk = np.cross(pts[1] - pts[0], pts[2] - pts[0])
                dots = np.einsum("kij,ij->ki", nk, n0)
                lens = np.linalg.norm(nk, axis=2) * np.linalg.norm(n0, axis=1)[None]
                ok = np.all(dots > cos_turn * lens, axis=1)
                if boundary[v]:  # still on the boundary's line after the projection
                    r = P - V0
                    off = r - np.outer(r @ lines[v], lines[v])
                    ok &= np.linalg.norm(off, axis=1) <= 1e-9 * h
                sc = np.where(ok, sc, -np.inf)
                k = int(np.argmax(sc))
                if sc[k] <= best + 1e-9:
                    break
                best = float(sc[k])
                here = P[k]
                V[v] = here  # neighbours see the new place
        if best > start_best:
            moved += 1
    return moved


def lift_small_angles(V, F, project, *, floor=20.0, margin=0.5, rounds=6, max_turn_deg=15.0,
                      straight_deg=1.0):
    """Raise every triangle's score (min(smallest angle, 50 Q), degrees) to ``floor`` +
    ``margin`` where flips and moves along the surface can.

    ``project(P, v)`` maps candidate places P (M, 3) of vertex ``v`` onto the input
    surface. A vertex on a boundary moves only along it, where the boundary runs straight
    (within ``straight_deg``) through it, and where the projection keeps it on the
    boundary's line; corners and bends stay. An edge is flipped only where the surface across
    it turns by less than ``max_turn_deg``, and a move turns no triangle of the star by
    more than that. Returns new (V, F) with the same vertices in the same order.
    """
    V = np.array(V, np.float64)
    F = np.array(F, np.int64)
    if len(F) == 0:
        return V, F
    boundary = _boundary_vertices(F, len(V))
    lines = _boundary_lines(V, F, straight_deg)
    goal = floor + margin
    for _ in range(rounds):
        flips = _flip_pass(V, F, goal, max_turn_deg, boundary)
        moves = _move_pass(V, F, goal, project, boundary, lines, max_turn_deg)
        if not flips and not moves:
            break
    return V, F
