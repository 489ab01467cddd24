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
def _clip_cell(i, seeds, nbr, V, F, FA, rho, wgt, stamp, queue, poly, tmp, lab, tlab,
               stats, triples, tri_face, max_triples):
    """Build seed ``i``'s cell; returns the number of dual triangle corners found."""
    px, py, pz = seeds[i, 0], seeds[i, 1], seeds[i, 2]
    k_n = nbr.shape[1]
    for c in range(N_SSTATS):
        stats[i, c] = 0.0
    nt = 0
    # coincident seeds: the lowest index owns the cell, the others are empty
    for q in range(k_n):
        j = nbr[i, q]
        if j < 0:
            break
        if seeds[j, 0] != px or seeds[j, 1] != py or seeds[j, 2] != pz:
            break
        if j < i:
            return 0
    head = 0
    tail = 0
    queue[tail] = tri_face[i, 0]  # start face (the face that holds the seed)
    tail += 1
    stamp[tri_face[i, 0]] = i
    incomplete = 0.0
    while head < tail:
        t = queue[head]
        head += 1
        # the triangle as a polygon: x, y, z (about the seed), rho, weight
        m = 3
        for k in range(3):
            v = F[t, k]
            poly[k, 0] = V[v, 0] - px
            poly[k, 1] = V[v, 1] - py
            poly[k, 2] = V[v, 2] - pz
            poly[k, 3] = rho[v]
            poly[k, 4] = wgt[v]
            lab[k] = _EDGE0 - k
        # clip by the neighbours' bisectors, nearest first
        for q in range(k_n):
            j = nbr[i, q]
            if j < 0:
                break
            dx = seeds[j, 0] - px
            dy = seeds[j, 1] - py
            dz = seeds[j, 2] - pz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 == 0.0:
                continue  # a coincident seed of higher index: this cell owns the place
            r2 = 0.0
            for a in range(m):
                r2 = max(r2, poly[a, 0] ** 2 + poly[a, 1] ** 2 + poly[a, 2] ** 2)
            if d2 > 4.0 * r2:
                break  # security radius reached: no farther seed can cut
            if q == k_n - 1 and k_n < seeds.shape[0] - 1:
                incomplete = 1.0
            # keep x with x.d <= |d|^2 / 2 (closer to seed i than to seed j)
            h = 0.5 * d2
            mm = 0
            for a in range(m):
                b = a + 1 if a + 1 < m else 0
                sa = poly[a, 0] * dx + poly[a, 1] * dy + poly[a, 2] * dz - h
                sb = poly[b, 0] * dx + poly[b, 1] * dy + poly[b, 2] * dz - h
                if sa <= 0.0:
                    if mm < MAX_POLY:
                        for c in range(5):
                            tmp[mm, c] = poly[a, c]
                        tlab[mm] = lab[a]
                        mm += 1
                    if sb > 0.0 and mm < MAX_POLY:
                        f = sa / (sa - sb)
                        for c in range(5):
                            tmp[mm, c] = poly[a, c] + f * (poly[b, c] - poly[a, c])
                        tlab[mm] = j
                        mm += 1
                elif sb <= 0.0 and mm < MAX_POLY:
                    f = sa / (sa - sb)
                    for c in range(5):
                        tmp[mm, c] = poly[a, c] + f * (poly[b, c] - poly[a, c])
                    tlab[mm] = lab[a]
                    mm += 1
            m = mm
            for a in range(m):
                for c in range(5):
                    poly[a, c] = tmp[a, c]
                lab[a] = tlab[a]
            if m < 3:
                break
        if m < 3:
            continue
        # integrate over the fan from corner 0 (the density is linear on the triangle)
        for a in range(1, m - 1):
            b = a + 1
            ux = poly[a, 0] - poly[0, 0]
            uy = poly[a, 1] - poly[0, 1]
            uz = poly[a, 2] - poly[0, 2]
            vx = poly[b, 0] - poly[0, 0]
            vy = poly[b, 1] - poly[0, 1]
            vz = poly[b, 2] - poly[0, 2]
            nx = uy * vz - uz * vy
            ny = uz * vx - ux * vz
            nz = ux * vy - uy * vx
            ar = 0.5 * np.sqrt(nx * nx + ny * ny + nz * nz)
            r0, r1, r2_ = poly[0, 3], poly[a, 3], poly[b, 3]
            w0, w1, w2 = poly[0, 4], poly[a, 4], poly[b, 4]
            sw = w0 + w1 + w2
            stats[i, S_MASS] += ar * (r0 + r1 + r2_) / 3.0
            stats[i, S_AREA] += ar
            stats[i, S_WGT] += ar * sw / 3.0
            stats[i, S_NX] += 0.5 * nx
            stats[i, S_NY] += 0.5 * ny
            stats[i, S_NZ] += 0.5 * nz
            sx = poly[0, 0] + poly[a, 0] + poly[b, 0]
            sy = poly[0, 1] + poly[a, 1] + poly[b, 1]
            sz = poly[0, 2] + poly[a, 2] + poly[b, 2]
            # int w x dA = A/12 (sum w sum x + sum w_k x_k), exact for linear w
            f12 = ar / 12.0
            stats[i, S_WX] += f12 * (sw * sx + w0 * poly[0, 0] + w1 * poly[a, 0] + w2 * poly[b, 0])
            stats[i, S_WY] += f12 * (sw * sy + w0 * poly[0, 1] + w1 * poly[a, 1] + w2 * poly[b, 1])
            stats[i, S_WZ] += f12 * (sw * sz + w0 * poly[0, 2] + w1 * poly[a, 2] + w2 * poly[b, 2])
            # second moments with the mean weight (only the split axis needs them)
            g = f12 * sw / 3.0
            xx = poly[0, 0] ** 2 + poly[a, 0] ** 2 + poly[b, 0] ** 2
            yy = poly[0, 1] ** 2 + poly[a, 1] ** 2 + poly[b, 1] ** 2
            zz = poly[0, 2] ** 2 + poly[a, 2] ** 2 + poly[b, 2] ** 2
            xy = poly[0, 0] * poly[0, 1] + poly[a, 0] * poly[a, 1] + poly[b, 0] * poly[b, 1]
            xz = poly[0, 0] * poly[0, 2] + poly[a, 0] * poly[a, 2] + poly[b, 0] * poly[b, 2]
            yz = poly[0, 1] * poly[0, 2] + poly[a, 1] * poly[a, 2] + poly[b, 1] * poly[b, 2]
            stats[i, S_XX] += g * (xx + sx * sx)
            stats[i, S_YY] += g * (yy + sy * sy)
            stats[i, S_ZZ] += g * (zz + sz * sz)
            stats[i, S_XY] += g * (xy + sx * sy)
            stats[i, S_XZ] += g * (xz + sx * sz)
            stats[i, S_YZ] += g * (yz + sy * sz)
        for a in range(m):
            b = a + 1 if a + 1 < m else 0
            la = lab[a]
            prev = lab[a - 1] if a > 0 else lab[m - 1]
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
                    ex = poly[b, 0] - poly[a, 0]
                    ey = poly[b, 1] - poly[a, 1]
                    ez = poly[b, 2] - poly[a, 2]
                    ln = np.sqrt(ex * ex + ey * ey + ez * ez)
                    stats[i, S_BLEN] += ln
                    stats[i, S_BX] += ln * 0.5 * (poly[a, 0] + poly[b, 0])
                    stats[i, S_BY] += ln * 0.5 * (poly[a, 1] + poly[b, 1])
                    stats[i, S_BZ] += ln * 0.5 * (poly[a, 2] + poly[b, 2])
                elif stamp[nb] != i:
                    stamp[nb] = i
                    queue[tail] = nb
                    tail += 1
    stats[i, S_OPEN] = incomplete
    return nt


@pjit
def rvd(seeds, nbr, V, F, FA, rho, wgt, which, n_chunks, stats, triples, tri_face, n_triples):
    """Restricted Voronoi cells of the seeds listed in ``which``.

    Parameters
    ----------
    seeds : float64 (N, 3) on the surface; nbr : int64 (N, K) each seed's nearest other
        seeds, nearest first (-1 pads).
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
        poly = np.empty((MAX_POLY, 5))
        tmp = np.empty((MAX_POLY, 5))
        lab = np.empty(MAX_POLY, np.int64)
        tlab = np.empty(MAX_POLY, np.int64)
        for w in range(c * m // n_chunks, (c + 1) * m // n_chunks):
            i = which[w]
            n_triples[i] = _clip_cell(i, seeds, nbr, V, F, FA, rho, wgt, stamp, queue, poly, tmp,
                                      lab, tlab, stats, triples, tri_face, t_cap)


@jit
def _closest_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz, out):
    """Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5);
    writes it to out[0:3] and returns the squared distance."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = ax, ay, az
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
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = cx, cy, cz
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            v = d1 / (d1 - d3)
            qx, qy, qz = ax + v * abx, ay + v * aby, az + v * abz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            w = d2 / (d2 - d6)
            qx, qy, qz = ax + w * acx, ay + w * acy, az + w * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx, qy, qz = bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
        else:
            den = 1.0 / (va + vb + vc)
            v = vb * den
            w = vc * den
            qx = ax + abx * v + acx * w
            qy = ay + aby * v + acy * w
            qz = az + abz * v + acz * w
    out[0] = qx
    out[1] = qy
    out[2] = qz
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
        q = np.empty(3)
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
