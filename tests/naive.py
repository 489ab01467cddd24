"""Slow, obviously correct references for the kernels (brute force, numpy only)."""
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
