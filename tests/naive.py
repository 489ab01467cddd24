"""Slow, obviously correct references for the kernels (brute force, numpy only)."""
import math

import numpy as np


def cell_stats_bruteforce(xy, rho, ss=2, sub=16):
    """Cell mass, centroid, area by labelling fine samples with their nearest site.

    Samples lie on the same ``ss`` scanlines per row as the fast kernel and ``sub`` per
    pixel in x, so only the x-resolution of cell boundaries differs (1/sub px).
    Returns mass, cx, cy, area (each (N,)).
    """
    h, w = rho.shape
    n = len(xy)
    mass = np.zeros(n)
    mx = np.zeros(n)
    my = np.zeros(n)
    area = np.zeros(n)
    xs = (np.arange(w * sub) + 0.5) / sub
    cols = (np.arange(w * sub) // sub)
    for t in range(h * ss):
        y = (t + 0.5) / ss
        r = t // ss
        d2 = (xs[:, None] - xy[None, :, 0]) ** 2 + (y - xy[None, :, 1]) ** 2
        lab = np.argmin(d2, axis=1)
        wgt = rho[r, cols].astype(np.float64) / (sub * ss)
        np.add.at(mass, lab, wgt)
        np.add.at(mx, lab, wgt * xs)
        np.add.at(my, lab, wgt * y)
        np.add.at(area, lab, 1.0 / (sub * ss))
    with np.errstate(invalid="ignore", divide="ignore"):
        return mass, mx / mass, my / mass, area


def density_moments(rho):
    """Total mass and exact centroid of a piecewise-constant density."""
    h, w = rho.shape
    r = rho.astype(np.float64)
    m = r.sum()
    cx = (r * (np.arange(w) + 0.5)[None, :]).sum() / m
    cy = (r * (np.arange(h) + 0.5)[:, None]).sum() / m
    return m, cx, cy


def splat_reference(xy, radius, h, w):
    """Black disks on white, one pixel-centre coverage ramp per dot, multiplied."""
    out = np.ones((h, w))
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    for (x, y), r in zip(xy, radius):
        cov = np.clip(r + 0.5 - np.hypot(xx - x, yy - y), 0.0, 1.0)
        out *= 1.0 - cov
    return out


def bilinear_sample(xy, flow):
    """Slow, obvious bilinear sampling with edge replication by index clamping."""
    h, w = flow.shape[:2]
    out = np.empty((len(xy), 2))
    for i, (x, y) in enumerate(xy):
        u, v = x - 0.5, y - 0.5  # pixel centres sit at index + 0.5
        c0, r0 = int(np.floor(u)), int(np.floor(v))
        fu, fv = u - c0, v - r0

        def at(r, c):
            return flow[min(max(r, 0), h - 1), min(max(c, 0), w - 1)].astype(np.float64)

        out[i] = ((1 - fv) * ((1 - fu) * at(r0, c0) + fu * at(r0, c0 + 1))
                  + fv * ((1 - fu) * at(r0 + 1, c0) + fu * at(r0 + 1, c0 + 1)))
    return out


def smooth_count(c, max_iter, bailout2=256.0 ** 2):
    """Slow pure-Python smooth count and |grad mu|, complex arithmetic, no shortcuts
    except the same cardioid / period-2 bulb tests."""
    x, y = c.real, c.imag
    q = (x - 0.25) ** 2 + y * y
    if q * (q + (x - 0.25)) <= 0.25 * y * y or (x + 1.0) ** 2 + y * y <= 0.0625:
        return -1.0, 0.0
    z = 0j
    dz = 0j
    for n in range(1, max_iter + 1):
        dz = 2.0 * z * dz + 1.0
        z = z * z + c
        if abs(z) ** 2 > bailout2:
            lnz = math.log(abs(z))
            mu = n + 1.0 - math.log2(lnz)
            return mu, abs(dz) / (abs(z) * lnz * math.log(2.0))
    return -1.0, 0.0


def nearest_neighbour_distances(xy, periodic):
    """Distance of each point to its nearest other point, all pairs (unit torus if periodic)."""
    d = np.abs(xy[:, None, :] - xy[None, :, :])
    if periodic:
        d = np.minimum(d, 1.0 - d)
    d = np.sqrt((d * d).sum(-1))
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def cut_score_reference(a, b):
    """Mean distance of each picture's pixels outside the other's 3x3 [min, max] range
    (neighbours clipped at the border), averaged over both directions; loops, no OpenCV."""
    def outside(p, q):
        h, w = p.shape
        total = 0.0
        for r in range(h):
            for c in range(w):
                win = p[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
                v = float(q[r, c])
                total += max(v - float(win.max()), float(win.min()) - v, 0.0)
        return total / (h * w)

    # the new picture's mean and contrast matched to the previous one's (a fade is no cut)
    ma, mb, sa, sb = float(np.mean(a, dtype=np.float64)), float(np.mean(b, dtype=np.float64)), \
        float(np.std(a, dtype=np.float64)), float(np.std(b, dtype=np.float64))
    gain = sa / sb if sa > 1e-3 and sb > 1e-3 else 1.0
    b = [[(float(v) - mb) * gain + ma for v in row] for row in b]
    b = np.asarray(b)
    # in units of the previous picture's contrast, scaled to 0.2 (at most 6 times)
    scale = min(0.2 / sa, 6.0) if sa < 0.2 else 1.0
    return scale * 0.5 * (outside(a, b) + outside(b, a))


def knn_bruteforce(xy, k):
    """Each point's k nearest other points (ties by index), by a full distance matrix."""
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return np.lexsort((np.broadcast_to(np.arange(len(xy)), d.shape), d), axis=1)[:, :k]


def voronoi_neighbours_bruteforce(xy, width, height, min_edge=1e-9):
    """Sites whose bisectors bound each site's cell with an edge longer than ``min_edge``.

    Every cell is the domain rectangle clipped by the half-planes of all other sites
    (no search, no security radius), in plain Python.
    """
    xy = np.asarray(xy, np.float64)
    out = []
    for i, (x, y) in enumerate(xy):
        poly = [((0.0, 0.0), -1), ((width, 0.0), -1), ((width, height), -1), ((0.0, height), -1)]
        for j, (u, v) in enumerate(xy):
            if j == i:
                continue
            ax, ay = u - x, v - y
            c = 0.5 * (ax * (u + x) + ay * (v + y))
            new = []
            for k, ((px, py), lab) in enumerate(poly):
                (qx, qy), _ = poly[(k + 1) % len(poly)]
                dp, dq = ax * px + ay * py - c, ax * qx + ay * qy - c
                if dp <= 0:
                    new.append(((px, py), lab))
                if (dp <= 0) != (dq <= 0):
                    t = dp / (dp - dq)
                    new.append(((px + t * (qx - px), py + t * (qy - py)), j if dp <= 0 else lab))
            poly = new
        found = set()
        for k, ((px, py), lab) in enumerate(poly):
            (qx, qy), _ = poly[(k + 1) % len(poly)]
            if lab >= 0 and np.hypot(qx - px, qy - py) > min_edge:
                found.add(lab)
        out.append(found)
    return out


def triangle_angles_bruteforce(V, F):
    """Each triangle's three angles in degrees (corner k at vertex F[t, k]) and its
    quality Q = 6/sqrt(3) A / (p h), one corner at a time from the two edge vectors."""
    ang = np.zeros((len(F), 3))
    q = np.zeros(len(F))
    for t, tri in enumerate(F):
        P = [np.asarray(V[i], float) for i in tri]
        for k in range(3):
            u = P[(k + 1) % 3] - P[k]
            w = P[(k + 2) % 3] - P[k]
            c = float(u @ w) / math.sqrt(float(u @ u) * float(w @ w))
            ang[t, k] = math.degrees(math.acos(max(-1.0, min(1.0, c))))
        sides = [math.dist(P[k], P[(k + 1) % 3]) for k in range(3)]
        s = 0.5 * sum(sides)
        area = math.sqrt(max(s * (s - sides[0]) * (s - sides[1]) * (s - sides[2]), 0.0))  # Heron
        q[t] = 6.0 / math.sqrt(3.0) * area / (s * max(sides))
    return ang, q


def smooth_count_mp(cre, cim, max_iter, prec, radius=256.0):
    """(escape iteration n, smooth count n + 1 - log2(ln|z_n|)) of ``c = cre + i cim`` by the
    plain iteration ``z <- z^2 + c`` in mpmath at ``prec`` bits; (max_iter + 1, -1.0) when it
    does not escape within ``max_iter``. ``cre``, ``cim``: mpf or decimal strings."""
    import mpmath

    with mpmath.workprec(prec):
        c = mpmath.mpc(mpmath.mpf(cre), mpmath.mpf(cim))
        z = mpmath.mpc(0)
        r2 = mpmath.mpf(radius) ** 2
        for n in range(1, max_iter + 1):
            z = z * z + c
            m2 = z.real ** 2 + z.imag ** 2
            if m2 > r2:
                return n, n + 1.0 - math.log2(float(mpmath.log(m2)) / 2.0)
    return max_iter + 1, -1.0


# -- the regional tone of an animation frame (lbganim.video.tone) --------------------------------
def _corners(xy, sx, sy, gw, gh):
    """Bilinear weights of points on a coarse grid whose cell (i, j) is centred at
    ((j + 0.5) sx, (i + 0.5) sy): four (flat index, weight) pairs per point."""
    u = xy[:, 0] / sx - 0.5
    v = xy[:, 1] / sy - 0.5
    j0 = np.floor(u)
    i0 = np.floor(v)
    fu = u - j0
    fv = v - i0
    j0 = j0.astype(np.int64)
    i0 = i0.astype(np.int64)
    out = []
    for di, dj, wgt in ((0, 0, (1 - fu) * (1 - fv)), (0, 1, fu * (1 - fv)),
                        (1, 0, (1 - fu) * fv), (1, 1, fu * fv)):
        i = np.clip(i0 + di, 0, gh - 1)
        j = np.clip(j0 + dj, 0, gw - 1)
        out.append((i * gw + j, wgt))
    return out


def regional_ratio(xy, mass, ink, width, height, sigma):
    """Blurred mass over blurred ink at each point, in numpy (bincount splat, gather)."""
    import math

    import cv2

    n = len(xy)
    if n == 0:
        return np.zeros(0)
    block = max(1.0, sigma / 3.0)
    gw = max(1, int(math.ceil(width / block)))
    gh = max(1, int(math.ceil(height / block)))
    sx, sy = width / gw, height / gh
    corners = _corners(np.asarray(xy, np.float64), sx, sy, gw, gh)
    # every point's four corners in turn
    flat = np.stack([idx for idx, _ in corners], axis=1).ravel()
    grids = []
    for values in (mass, ink):
        g = np.zeros(gw * gh)
        np.add.at(g, flat, np.stack([wgt * values for _, wgt in corners], axis=1).ravel())
        g = cv2.GaussianBlur(g.reshape(gh, gw).astype(np.float32), (0, 0), sigma / block,
                             borderType=cv2.BORDER_REFLECT).ravel().astype(np.float64)
        grids.append(sum(g[idx] * wgt for idx, wgt in corners))
    m, k = grids
    return m / np.maximum(k, 1e-12)


def dither_reference(q, seed, jitter, hash01):
    """Serpentine Floyd-Steinberg of ``q`` (expected dots per pixel), one pixel at a time in
    plain Python: a site where the pixel's value plus the error it received reaches 1/2 plus
    the seeded threshold noise, placed in its pixel by ``hash01(seed, pixel, 1 / 2)``."""
    h, w = q.shape
    err = np.zeros((h + 1, w + 2))
    out = []
    for y in range(h):
        xs = range(w) if y % 2 == 0 else range(w - 1, -1, -1)
        dx = 1 if y % 2 == 0 else -1
        for x in xs:
            k = y * w + x
            v = q[y, x] + err[y, x + 1]
            if v >= 0.5 + jitter * (2.0 * hash01(seed, k, 0) - 1.0):
                v -= 1.0
                out.append((x + hash01(seed, k, 1), y + hash01(seed, k, 2)))
            # weights of neighbours outside the picture go to the pixel below (last row: ahead)
            share = {(x + dx, y): 7 / 16, (x - dx, y + 1): 3 / 16, (x, y + 1): 5 / 16, (x + dx, y + 1): 1 / 16}
            for (nx, ny), wgt in share.items():
                if ny < h and 0 <= nx < w:
                    err[ny, nx + 1] += v * wgt
                elif y + 1 < h:
                    err[y + 1, x + 1] += v * wgt
                elif 0 <= x + dx < w:
                    err[y, x + 1 + dx] += v * wgt
    return np.array(out, np.float64).reshape(-1, 2)


def overrelax(out_xy, xy, decision, counts, omega, width, height):
    """A copy of ``out_xy`` whose KEEP cells' points are moved ``omega`` times the way from
    ``xy``, kept within a margin of the sides (numpy's masks and clip)."""
    out = out_xy.copy()
    kept = decision == 1
    o = (np.cumsum(counts) - counts)[kept]
    x0 = xy[kept]
    margin = 1e-6 * max(width, height)
    out[o] = np.clip(x0 + omega * (out[o] - x0), margin, (width - margin, height - margin))
    return out
