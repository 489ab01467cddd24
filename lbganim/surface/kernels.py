"""numba kernels of the surface sampler: the restricted Voronoi diagram (RVD) and closest points.

The RVD of seeds on a triangle mesh is the set of Voronoi cells of the seeds (in 3-D,
Euclidean) intersected with the triangles (Yan et al. 2009). Each seed's cell is built
exactly: starting from the triangle that holds the seed, every triangle is clipped by
the bisector planes of the seed's nearest neighbours (nearest first, stopped at the
security radius: a neighbour farther than twice the clipped polygon's radius cannot cut
it), and the walk continues across each mesh edge that still bounds the clipped polygon.
So a cell is the connected part of the restricted cell that holds its seed.

The density is linear over each triangle (per-vertex values), carried through the
clipping as extra coordinates, so cell integrals are exact for it. A polygon corner
between two bisector edges is a point where three cells meet: the restricted Delaunay
triangle (i, a, b) of the remesh (its dual), oriented by the triangle's normal.

Kernels write into arrays the caller owns; each seed is handled from start to end by
one thread, so results do not depend on the thread count.
"""
import numba
import numpy as np

from ..kernels._jit import jit, pjit

#: columns of the cell statistics (moments are taken about the seed, so they stay accurate)
(S_MASS, S_AREA, S_WGT, S_WX, S_WY, S_WZ, S_XX, S_XY, S_XZ, S_YY, S_YZ, S_ZZ,
 S_NX, S_NY, S_NZ, S_BLEN, S_BX, S_BY, S_BZ, S_OPEN) = range(20)
N_SSTATS = 20
#: corner capacity of one clipped triangle
MAX_POLY = 64
#: edge labels of a clipped polygon: >= 0 a bisector with that seed, else mesh edge k as -(3 + k)
_EDGE0 = -3


@jit
def _clip_cell(i, row, seeds, nbr, V, F, FA, rho, wgt, stamp, queue, poly, lab, sd, cr, cw,
               stats, triples, tri_face, max_triples):
    """Build seed ``i``'s cell (its neighbours in ``nbr[row]``); returns the number of dual
    triangle corners found.

    ``poly`` (2, MAX_POLY, 3) and ``lab`` (2, MAX_POLY) hold a clipped triangle's corners
    and edge labels in two buffers used in turn, so a cut copies each corner once;
    ``sd``, ``cr``, ``cw`` (MAX_POLY,) are scratch (signed distances, density, weight).
    """
    px, py, pz = seeds[i, 0], seeds[i, 1], seeds[i, 2]
    k_n = nbr.shape[1]
    for c in range(N_SSTATS):
        stats[i, c] = 0.0
    nt = 0
    # coincident seeds: the lowest index owns the cell, the others are empty
    for q in range(k_n):
        j = nbr[row, q]
        if j < 0:
            break
        if seeds[j, 0] != px or seeds[j, 1] != py or seeds[j, 2] != pz:
            break
        if j < i:
            return 0
    s_mass = s_area = s_wgt = s_wx = s_wy = s_wz = 0.0
    s_xx = s_xy = s_xz = s_yy = s_yz = s_zz = 0.0
    s_nx = s_ny = s_nz = s_blen = s_bx = s_by = s_bz = 0.0
    head = 0
    tail = 0
    queue[tail] = tri_face[i, 0]  # start face (the face that holds the seed)
    tail += 1
    stamp[tri_face[i, 0]] = i
    incomplete = 0.0
    while head < tail:
        t = queue[head]
        head += 1
        # the triangle as a polygon about the seed
        cur = 0
        m = 3
        r2 = 0.0
        for k in range(3):
            v = F[t, k]
            poly[0, k, 0] = V[v, 0] - px
            poly[0, k, 1] = V[v, 1] - py
            poly[0, k, 2] = V[v, 2] - pz
            lab[0, k] = _EDGE0 - k
            r2 = max(r2, poly[0, k, 0] ** 2 + poly[0, k, 1] ** 2 + poly[0, k, 2] ** 2)
        cuts = 0
        # clip by the neighbours' bisectors, nearest first
        for q in range(k_n):
            j = nbr[row, q]
            if j < 0:
                break
            dx = seeds[j, 0] - px
            dy = seeds[j, 1] - py
            dz = seeds[j, 2] - pz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 == 0.0:
                continue  # a coincident seed of higher index: this cell owns the place
            if d2 > 4.0 * r2:
                break  # security radius reached: no farther seed can cut
            if q == k_n - 1 and k_n < seeds.shape[0] - 1:
                incomplete = 1.0
            if m + 1 > MAX_POLY:
                incomplete = 1.0  # cannot happen for a triangle cut by fewer than 61 planes
                break
            # keep x with x.d <= |d|^2 / 2 (closer to seed i than to seed j)
            h = 0.5 * d2
            out = False
            src = poly[cur]
            for a in range(m):
                sd[a] = src[a, 0] * dx + src[a, 1] * dy + src[a, 2] * dz - h
                if sd[a] > 0.0:
                    out = True
            if not out:
                continue  # the whole polygon is on this seed's side
            dst = poly[1 - cur]
            sl = lab[cur]
            dl = lab[1 - cur]
            mm = 0
            r2 = 0.0
            for a in range(m):
                b = a + 1 if a + 1 < m else 0
                sa = sd[a]
                sb = sd[b]
                if sa <= 0.0:
                    dst[mm, 0] = src[a, 0]
                    dst[mm, 1] = src[a, 1]
                    dst[mm, 2] = src[a, 2]
                    dl[mm] = sl[a]
                    mm += 1
                    if sb > 0.0:
                        f = sa / (sa - sb)
                        dst[mm, 0] = src[a, 0] + f * (src[b, 0] - src[a, 0])
                        dst[mm, 1] = src[a, 1] + f * (src[b, 1] - src[a, 1])
                        dst[mm, 2] = src[a, 2] + f * (src[b, 2] - src[a, 2])
                        dl[mm] = j
                        mm += 1
                elif sb <= 0.0:
                    f = sa / (sa - sb)
                    dst[mm, 0] = src[a, 0] + f * (src[b, 0] - src[a, 0])
                    dst[mm, 1] = src[a, 1] + f * (src[b, 1] - src[a, 1])
                    dst[mm, 2] = src[a, 2] + f * (src[b, 2] - src[a, 2])
                    dl[mm] = sl[a]
                    mm += 1
            for a in range(mm):
                r2 = max(r2, dst[a, 0] ** 2 + dst[a, 1] ** 2 + dst[a, 2] ** 2)
            m = mm
            cur = 1 - cur
            cuts += 1
            if m < 3:
                break
        if m < 3:
            continue
        P = poly[cur]
        L = lab[cur]
        # density and weight at the corners: linear on the triangle
        v0, v1, v2 = F[t, 0], F[t, 1], F[t, 2]
        if cuts == 0:
            cr[0], cr[1], cr[2] = rho[v0], rho[v1], rho[v2]
            cw[0], cw[1], cw[2] = wgt[v0], wgt[v1], wgt[v2]
        else:
            ax, ay, az = V[v0, 0] - px, V[v0, 1] - py, V[v0, 2] - pz
            e1x, e1y, e1z = V[v1, 0] - V[v0, 0], V[v1, 1] - V[v0, 1], V[v1, 2] - V[v0, 2]
            e2x, e2y, e2z = V[v2, 0] - V[v0, 0], V[v2, 1] - V[v0, 1], V[v2, 2] - V[v0, 2]
            d00 = e1x * e1x + e1y * e1y + e1z * e1z
            d01 = e1x * e2x + e1y * e2y + e1z * e2z
            d11 = e2x * e2x + e2y * e2y + e2z * e2z
            den = d00 * d11 - d01 * d01
            inv = 1.0 / den if den > 0.0 else 0.0
            r0, r1r, r2r = rho[v0], rho[v1] - rho[v0], rho[v2] - rho[v0]
            w0, w1r, w2r = wgt[v0], wgt[v1] - wgt[v0], wgt[v2] - wgt[v0]
            for a in range(m):
                ux, uy, uz = P[a, 0] - ax, P[a, 1] - ay, P[a, 2] - az
                d20 = ux * e1x + uy * e1y + uz * e1z
                d21 = ux * e2x + uy * e2y + uz * e2z
                be = (d11 * d20 - d01 * d21) * inv
                ga = (d00 * d21 - d01 * d20) * inv
                cr[a] = r0 + be * r1r + ga * r2r
                cw[a] = w0 + be * w1r + ga * w2r
        # integrate over the fan from corner 0 (the density is linear on the triangle)
        for a in range(1, m - 1):
            b = a + 1
            ux = P[a, 0] - P[0, 0]
            uy = P[a, 1] - P[0, 1]
            uz = P[a, 2] - P[0, 2]
            vx = P[b, 0] - P[0, 0]
            vy = P[b, 1] - P[0, 1]
            vz = P[b, 2] - P[0, 2]
            nx = uy * vz - uz * vy
            ny = uz * vx - ux * vz
            nz = ux * vy - uy * vx
            ar = 0.5 * np.sqrt(nx * nx + ny * ny + nz * nz)
            r0, r1, r2_ = cr[0], cr[a], cr[b]
            w0, w1, w2 = cw[0], cw[a], cw[b]
            sw = w0 + w1 + w2
            s_mass += ar * (r0 + r1 + r2_) / 3.0
            s_area += ar
            s_wgt += ar * sw / 3.0
            s_nx += 0.5 * nx
            s_ny += 0.5 * ny
            s_nz += 0.5 * nz
            sx = P[0, 0] + P[a, 0] + P[b, 0]
            sy = P[0, 1] + P[a, 1] + P[b, 1]
            sz = P[0, 2] + P[a, 2] + P[b, 2]
            # int w x dA = A/12 (sum w sum x + sum w_k x_k), exact for linear w
            f12 = ar / 12.0
            s_wx += f12 * (sw * sx + w0 * P[0, 0] + w1 * P[a, 0] + w2 * P[b, 0])
            s_wy += f12 * (sw * sy + w0 * P[0, 1] + w1 * P[a, 1] + w2 * P[b, 1])
            s_wz += f12 * (sw * sz + w0 * P[0, 2] + w1 * P[a, 2] + w2 * P[b, 2])
            # second moments with the mean weight (only the split axis needs them)
            g = f12 * sw / 3.0
            xx = P[0, 0] ** 2 + P[a, 0] ** 2 + P[b, 0] ** 2
            yy = P[0, 1] ** 2 + P[a, 1] ** 2 + P[b, 1] ** 2
            zz = P[0, 2] ** 2 + P[a, 2] ** 2 + P[b, 2] ** 2
            xy = P[0, 0] * P[0, 1] + P[a, 0] * P[a, 1] + P[b, 0] * P[b, 1]
            xz = P[0, 0] * P[0, 2] + P[a, 0] * P[a, 2] + P[b, 0] * P[b, 2]
            yz = P[0, 1] * P[0, 2] + P[a, 1] * P[a, 2] + P[b, 1] * P[b, 2]
            s_xx += g * (xx + sx * sx)
            s_yy += g * (yy + sy * sy)
            s_zz += g * (zz + sz * sz)
            s_xy += g * (xy + sx * sy)
            s_xz += g * (xz + sx * sz)
            s_yz += g * (yz + sy * sz)
        for a in range(m):
            b = a + 1 if a + 1 < m else 0
            la = L[a]
            prev = L[a - 1] if a > 0 else L[m - 1]
            if prev >= 0 and la >= 0 and prev != la and nt < max_triples:
                # three cells meet here: dual triangle (i, prev, la), counter-clockwise
                triples[i, nt, 0] = prev
                triples[i, nt, 1] = la
                tri_face[i, 1 + nt] = t
                nt += 1
            if la < 0:
                k = _EDGE0 - la
                nb = FA[t, k]
                if nb < 0:
                    # a piece of the mesh boundary bounds the cell
                    ex = P[b, 0] - P[a, 0]
                    ey = P[b, 1] - P[a, 1]
                    ez = P[b, 2] - P[a, 2]
                    ln = np.sqrt(ex * ex + ey * ey + ez * ez)
                    s_blen += ln
                    s_bx += ln * 0.5 * (P[a, 0] + P[b, 0])
                    s_by += ln * 0.5 * (P[a, 1] + P[b, 1])
                    s_bz += ln * 0.5 * (P[a, 2] + P[b, 2])
                elif stamp[nb] != i:
                    stamp[nb] = i
                    queue[tail] = nb
                    tail += 1
    stats[i, S_MASS] = s_mass
    stats[i, S_AREA] = s_area
    stats[i, S_WGT] = s_wgt
    stats[i, S_WX] = s_wx
    stats[i, S_WY] = s_wy
    stats[i, S_WZ] = s_wz
    stats[i, S_XX] = s_xx
    stats[i, S_XY] = s_xy
    stats[i, S_XZ] = s_xz
    stats[i, S_YY] = s_yy
    stats[i, S_YZ] = s_yz
    stats[i, S_ZZ] = s_zz
    stats[i, S_NX] = s_nx
    stats[i, S_NY] = s_ny
    stats[i, S_NZ] = s_nz
    stats[i, S_BLEN] = s_blen
    stats[i, S_BX] = s_bx
    stats[i, S_BY] = s_by
    stats[i, S_BZ] = s_bz
    stats[i, S_OPEN] = incomplete
    return nt


@pjit
def rvd(seeds, nbr, V, F, FA, rho, wgt, which, n_chunks, stats, triples, tri_face, n_triples):
    """Restricted Voronoi cells of the seeds listed in ``which``.

    Parameters
    ----------
    seeds : float64 (N, 3) on the surface; nbr : int64 (M, K) the nearest other seeds of
        each seed in ``which``, nearest first (-1 pads).
    V : float64 (NV, 3); F : int64 (NF, 3); FA : int64 (NF, 3) the face across edge
        (F[t, k], F[t, k + 1]) or -1 on the boundary.
    rho : float64 (NV,) density (mass); wgt : float64 (NV,) centroid weight.
    which : int64 (M,) seeds to compute; n_chunks : work split (any value, same result).
    stats : float64 (N, N_SSTATS), written for the seeds in ``which``.
    triples : int64 (N, T, 2) the other two seeds of each dual triangle corner;
    tri_face : int64 (N, T + 1): column 0 is read (the seed's face), the rest written;
    n_triples : int64 (N,) written.
    """
    nf = F.shape[0]
    m = which.shape[0]
    t_cap = triples.shape[1]
    for c in numba.prange(n_chunks):
        stamp = np.full(nf, -1, np.int64)
        queue = np.empty(nf, np.int64)
        poly = np.empty((2, MAX_POLY, 3))
        lab = np.empty((2, MAX_POLY), np.int64)
        sd = np.empty(MAX_POLY)
        cr = np.empty(MAX_POLY)
        cw = np.empty(MAX_POLY)
        for w in range(c * m // n_chunks, (c + 1) * m // n_chunks):
            i = which[w]
            n_triples[i] = _clip_cell(i, w, seeds, nbr, V, F, FA, rho, wgt, stamp, queue, poly, lab,
                                      sd, cr, cw, stats, triples, tri_face, t_cap)


#: where a closest point lies on a triangle: inside, at corner k (REGION_V0 + k), or on
#: edge k (REGION_E0 + k), the edge (F[t, k], F[t, k + 1 mod 3])
REGION_FACE, REGION_V0, REGION_E0 = 0, 1, 4


@jit
def _closest_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz, out):
    """Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5);
    writes it to out[0:3], where it lies to out[3] (REGION_*) and returns the squared
    distance."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
        reg = REGION_V0
    else:
        bpx, bpy, bpz = px - bx, py - by, pz - bz
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        cpx, cpy, cpz = px - cx, py - cy, pz - cz
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = bx, by, bz
            reg = REGION_V0 + 1
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = cx, cy, cz
            reg = REGION_V0 + 2
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            v = d1 / (d1 - d3)
            qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
            reg = REGION_E0
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            w = d2 / (d2 - d6)
            qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
            reg = REGION_E0 + 2
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx, qy, qz = bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
            reg = REGION_E0 + 1
        else:
            den = 1.0 / (va + vb + vc)
            v = vb * den
            w = vc * den
            qx = ax + abx * v + acx * w
            qy = ay + aby * v + acy * w
            qz = az + abz * v + acz * w
            reg = REGION_FACE
    out[0] = qx
    out[1] = qy
    out[2] = qz
    out[3] = reg
    return (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2


@pjit
def closest_points(P, cand, V, F, vf_start, vf_face, out_xyz, out_face, out_d2):
    """Closest point on the mesh to each point, among the faces around candidate vertices.

    Parameters
    ----------
    P : float64 (M, 3); cand : int64 (M, K) mesh vertices near each point (e.g. its K
        nearest), whose incident faces are searched.
    vf_start : int64 (NV + 1,), vf_face : int64 (3 NF,) faces around each vertex (CSR).
    out_xyz : float64 (M, 3), out_face : int64 (M,), out_d2 : float64 (M,), written.
    """
    for p in numba.prange(P.shape[0]):
        q = np.empty(4)
        best = np.inf
        bf = -1
        bx = by = bz = 0.0
        for k in range(cand.shape[1]):
            v = cand[p, k]
            if v < 0:
                continue
            for s in range(vf_start[v], vf_start[v + 1]):
                t = vf_face[s]
                a, b, c = F[t, 0], F[t, 1], F[t, 2]
                d2 = _closest_on_triangle(P[p, 0], P[p, 1], P[p, 2], V[a, 0], V[a, 1], V[a, 2],
                                          V[b, 0], V[b, 1], V[b, 2], V[c, 0], V[c, 1], V[c, 2], q)
                if d2 < best:
                    best = d2
                    bf = t
                    bx, by, bz = q[0], q[1], q[2]
        out_xyz[p, 0] = bx
        out_xyz[p, 1] = by
        out_xyz[p, 2] = bz
        out_face[p] = bf
        out_d2[p] = best


@jit
def _face_d2(px, py, pz, V, F, t, q):
    a, b, c = F[t, 0], F[t, 1], F[t, 2]
    return _closest_on_triangle(px, py, pz, V[a, 0], V[a, 1], V[a, 2], V[b, 0], V[b, 1], V[b, 2],
                                V[c, 0], V[c, 1], V[c, 2], q)


@pjit
def walk_closest(P, start, V, F, FA, vf_start, vf_face, max_steps, out_xyz, out_face, out_d2):
    """Closest point on the mesh to each point, by a walk from a face near it: from the
    closest point on the current face, step to the face across its edge, or to the nearest
    face around its corner, while that is strictly closer. It ends at a local minimum of
    the distance, the closest point when the walk starts within the region the point
    projects to (a point moved by less than a cell from its face, on a surface curved over
    more than a cell). Returns nothing; ``out_face[p]`` is -1 where ``max_steps`` ran out.

    Parameters
    ----------
    P : float64 (M, 3); start : int64 (M,) a face near each point.
    FA : int64 (NF, 3) face adjacency (-1 on the boundary); vf_start, vf_face : faces
        around each vertex (CSR).
    out_xyz : float64 (M, 3), out_face : int64 (M,), out_d2 : float64 (M,), written.
    """
    for p in numba.prange(P.shape[0]):
        q = np.empty(4)
        px, py, pz = P[p, 0], P[p, 1], P[p, 2]
        t = start[p]
        best = _face_d2(px, py, pz, V, F, t, q)
        bx, by, bz, reg = q[0], q[1], q[2], int(q[3])
        done = False
        for _ in range(max_steps):
            nxt = -1
            r2 = reg
            if reg == REGION_FACE:
                done = True
                break
            if reg >= REGION_E0:
                k = reg - REGION_E0
                nb = FA[t, k]
                if nb >= 0:
                    d2 = _face_d2(px, py, pz, V, F, nb, q)
                    if d2 < best:
                        best, nxt = d2, nb
                        bx, by, bz, r2 = q[0], q[1], q[2], int(q[3])
                if nxt < 0:
                    # a local minimum of the two faces: look at every face around the edge's ends
                    for e in range(2):
                        v = F[t, (k + e) % 3]
                        for s in range(vf_start[v], vf_start[v + 1]):
                            u = vf_face[s]
                            if u == t or u == nb:
                                continue
                            d2 = _face_d2(px, py, pz, V, F, u, q)
                            if d2 < best:
                                best, nxt = d2, u
                                bx, by, bz, r2 = q[0], q[1], q[2], int(q[3])
            else:
                v = F[t, reg - REGION_V0]
                for s in range(vf_start[v], vf_start[v + 1]):
                    u = vf_face[s]
                    if u == t:
                        continue
                    d2 = _face_d2(px, py, pz, V, F, u, q)
                    if d2 < best:
                        best, nxt = d2, u
                        bx, by, bz, r2 = q[0], q[1], q[2], int(q[3])
            if nxt < 0:
                done = True  # no neighbour is closer: a local minimum on an edge or corner
                break
            t, reg = nxt, r2
        out_xyz[p, 0] = bx
        out_xyz[p, 1] = by
        out_xyz[p, 2] = bz
        out_face[p] = t if done else -1
        out_d2[p] = best


@jit
def face_components(FA, comp):
    """Label each face with its connected component (through shared edges), 0, 1, ...;
    ``comp`` int64 (NF,) is written. Returns the number of components."""
    nf = FA.shape[0]
    for t in range(nf):
        comp[t] = -1
    stack = np.empty(nf, np.int64)
    c = 0
    for s in range(nf):
        if comp[s] >= 0:
            continue
        comp[s] = c
        top = 0
        stack[top] = s
        top += 1
        while top > 0:
            top -= 1
            t = stack[top]
            for k in range(3):
                u = FA[t, k]
                if u >= 0 and comp[u] < 0:
                    comp[u] = c
                    stack[top] = u
                    top += 1
        c += 1
    return c
