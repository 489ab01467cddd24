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


def knn_bruteforce(xy, k):
    """Each point's k nearest other points (ties by index), by a full distance matrix."""
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return np.lexsort((np.broadcast_to(np.arange(len(xy)), d.shape), d), axis=1)[:, :k]
