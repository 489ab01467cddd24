"""Voronoi cell statistics over a piecewise-constant density, per site (docs/algorithm.md, "Exact cells").

Each site's cell is built exactly as a convex polygon: the domain rectangle clipped by
the bisectors of nearby sites, found by a ring search over a uniform bucket grid and
stopped at the security radius (no site farther than twice the cell's radius can cut
it). The polygon is then integrated along ``ss`` horizontal scanlines per pixel row,
exactly in x with per-row prefix sums of the density, so a cell's cost grows with its
number of rows, not its number of pixels, and no pixel supersampling of the density is
needed: ``ss`` plays the role of the paper's supersampling factor, in y only.

Between iterations the points barely move and a cell's neighbours hardly change, so
:func:`cell_stats_cached` starts each cell from a list of candidate neighbours (last
pass's Voronoi neighbours, carried to the new indices by :func:`carry_neighbours`) and
then only checks that no other site lies within the security radius, a row of buckets
at a time over the sites' coordinates in bucket order: the same exact cells, found
with fewer wasted cuts and no sorting. Every pass records
each cell's neighbours (the sites whose bisectors bound its polygon) for the next.

All kernels write into arrays the caller owns. Every site is handled by one thread
from start to end, so the result does not depend on the thread count.
"""
import numba
import numpy as np

from ._jit import jit, pjit
from ._prefetch import prefetch

#: columns of the statistics array
MASS, CX, CY, IXX, IXY, IYY, AREA, RHO2, MAP, RIN = range(10)
N_STATS = 10
#: columns of the per-row prefix tables
_T0, _T1, _T2, _TQ, _TM = range(5)
N_TABLES = 5
#: vertex capacity of one cell polygon (Voronoi cells average six vertices)
MAX_VERTS = 96
#: width of a neighbour list (cells average six neighbours; a carried list also holds
#: both children of split neighbours)
MAX_NEIGHBOURS = 24
#: first entry of a neighbour list that is unknown (the cell is searched from nothing)
UNKNOWN = -2


def _prefix_tables(rho, size_map, out):
    """Per-row prefix sums used to integrate a row segment in O(1).

    Parameters
    ----------
    rho : float32 (H, W)
        Density (darkness), piecewise constant on pixels.
    size_map : float32 (H, W) or (1, 1)
        Optional map averaged per cell (size model "map"); (1, 1) when unused.
    out : float64 (H, W + 1, 3) or (H, W + 1, 5)
        Written: for column c, the integrals over [0, c) of rho, x*rho, x^2*rho and,
        with 5 tables, rho^2 and the size map, along the row. The values of one position
        are adjacent, so evaluating a row segment's end touches one or two cache lines.
    """
    h, w = rho.shape
    extra = out.shape[2] == N_TABLES
    use_map = size_map.shape[0] == h and size_map.shape[1] == w
    for r in numba.prange(h):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        sq = 0.0
        sm = 0.0
        for k in range(out.shape[2]):
            out[r, 0, k] = 0.0
        for c in range(w):
            v = np.float64(rho[r, c])
            s0 += v
            s1 += v * (c + 0.5)
            s2 += v * ((c * 3.0 + 3.0) * c + 1.0) * (1.0 / 3.0)  # ((c+1)^3 - c^3) / 3
            out[r, c + 1, _T0] = s0
            out[r, c + 1, _T1] = s1
            out[r, c + 1, _T2] = s2
            if extra:
                sq += v * v
                if use_map:
                    sm += size_map[r, c]
                out[r, c + 1, _TQ] = sq
                out[r, c + 1, _TM] = sm


prefix_tables = pjit(_prefix_tables)
#: the same, on the calling thread alone (for a thread beside the stippler's kernels: no
#: parallel launch from two threads at once, which numba's workqueue layer does not allow)
prefix_tables_serial = jit(_prefix_tables)


def table_mass(tables: np.ndarray) -> float:
    """The density's total mass (its integral over the domain) from its prefix tables."""
    return float(tables[:, -1, _T0].sum())


@jit
def build_buckets(xy, bucket_size, gw, gh, start, order):
    """Counting sort of the sites into a gw x gh grid of square buckets.

    ``start`` is int64 (gw * gh + 1,) and ``order`` int64 (N,); both are written.
    Sites of bucket b are ``order[start[b]:start[b + 1]]``. The caller gives the grid
    size: recomputing ceil(width / bucket) here could differ by one from the caller's
    under fastmath and overrun ``start``.
    """
    n = xy.shape[0]
    count = np.zeros(gw * gh, np.int64)
    cell = np.empty(n, np.int64)
    for i in range(n):
        bx = min(max(int(xy[i, 0] / bucket_size), 0), gw - 1)
        by = min(max(int(xy[i, 1] / bucket_size), 0), gh - 1)
        cell[i] = by * gw + bx
        count[cell[i]] += 1
    start[0] = 0
    for b in range(gw * gh):
        start[b + 1] = start[b] + count[b]
        count[b] = start[b]
    for i in range(n):
        order[count[cell[i]]] = i
        count[cell[i]] += 1


#: rows of a polygon buffer: vertex x, vertex y, label of the edge from the vertex to the
#: next, signed distance scratch
_PX, _PY, _PL, _PD = range(4)
#: edge labels of the domain rectangle's sides (a site's bisector is labelled with the site)
_BOTTOM, _RIGHT, _TOP, _LEFT = -1, -2, -3, -4


@jit(inline="always")
def _clip(poly, cur, nv, ax, ay, c, j):
    """Clip polygon ``poly[cur]`` (nv vertices) to the half-plane a.v <= c into ``poly[1 - cur]``.

    ``poly`` is float64 (2, 4, MAX_VERTS): two buffers used in turn, so a cut never copies
    (the copy, and a capacity check inside the loop, made a cut 3-4x slower, measured).
    Row ``_PL`` labels the edge from vertex k to k + 1 with the site whose bisector it lies
    on (negative: a side of the domain); the new edge along the cut gets ``j``.
    Returns -1 when no vertex lies outside (the polygon is unchanged and nothing is
    written): most candidate bisectors miss the cell, and this test is cheap. Each vertex
    writes at most two, so a polygon of more than MAX_VERTS / 2 vertices, which a Voronoi
    cell never has in practice, is not cut.
    """
    if 2 * nv > MAX_VERTS:
        return -1
    outside = False
    for k in range(nv):
        d = ax * poly[cur, _PX, k] + ay * poly[cur, _PY, k] - c
        poly[cur, _PD, k] = d
        outside |= d > 0.0
    if not outside:
        return -1
    nx = 1 - cur
    m = 0
    s = nv - 1
    for k in range(nv):
        sd = poly[cur, _PD, s]
        ed = poly[cur, _PD, k]
        if ed <= 0.0:
            if sd > 0.0:  # entering: the rest of the edge s -> k keeps its label
                t = sd / (sd - ed)
                poly[nx, _PX, m] = poly[cur, _PX, s] + t * (poly[cur, _PX, k] - poly[cur, _PX, s])
                poly[nx, _PY, m] = poly[cur, _PY, s] + t * (poly[cur, _PY, k] - poly[cur, _PY, s])
                poly[nx, _PL, m] = poly[cur, _PL, s]
                m += 1
            poly[nx, _PX, m] = poly[cur, _PX, k]
            poly[nx, _PY, m] = poly[cur, _PY, k]
            poly[nx, _PL, m] = poly[cur, _PL, k]
            m += 1
        elif sd <= 0.0:  # leaving: the edge from here runs along the cut
            t = sd / (sd - ed)
            poly[nx, _PX, m] = poly[cur, _PX, s] + t * (poly[cur, _PX, k] - poly[cur, _PX, s])
            poly[nx, _PY, m] = poly[cur, _PY, s] + t * (poly[cur, _PY, k] - poly[cur, _PY, s])
            poly[nx, _PL, m] = j
            m += 1
        s = k
    return m


@jit(inline="always")
def _radius2(poly, cur, nv, x, y):
    r2 = 0.0
    for k in range(nv):
        r2 = max(r2, (poly[cur, _PX, k] - x) ** 2 + (poly[cur, _PY, k] - y) ** 2)
    return r2


@jit(inline="always")
def _cut(i, j, xy, x, y, poly, cur, nv, r2):
    """:func:`_cut_always` where the bisector can reach the polygon (site j within twice
    the security radius r2); returns (nv, cur, r2) with the new security radius."""
    ax = xy[j, 0] - x
    ay = xy[j, 1] - y
    if ax * ax + ay * ay < 4.0 * r2:  # else the bisector lies beyond every vertex
        m, side = _cut_always(i, j, xy, x, y, poly, cur, nv)
        if m != nv or side != cur:
            r2 = _radius2(poly, side, m, x, y)  # 0 for a cell given to a coincident site
        nv, cur = m, side
    return nv, cur, r2


@jit(inline="always")
def _cut_always(i, j, xy, x, y, poly, cur, nv):
    """Clip site i's polygon by the bisector with site j; returns (nv, cur)."""
    ax = xy[j, 0] - x
    ay = xy[j, 1] - y
    if ax == 0.0 and ay == 0.0:
        # coincident sites: the lower index owns the cell
        if j < i:
            nv = 0
    else:
        c = 0.5 * (ax * (xy[j, 0] + x) + ay * (xy[j, 1] + y))
        m = _clip(poly, cur, nv, ax, ay, c, j)
        if m >= 0:
            cur = 1 - cur
            nv = m
    return nv, cur


@jit(inline="always")
def _domain(poly, width, height):
    """The domain rectangle as the starting polygon, in buffer 0; returns its vertex count."""
    poly[0, _PX, 0] = 0.0
    poly[0, _PY, 0] = 0.0
    poly[0, _PX, 1] = width
    poly[0, _PY, 1] = 0.0
    poly[0, _PX, 2] = width
    poly[0, _PY, 2] = height
    poly[0, _PX, 3] = 0.0
    poly[0, _PY, 3] = height
    poly[0, _PL, 0] = _BOTTOM
    poly[0, _PL, 1] = _RIGHT
    poly[0, _PL, 2] = _TOP
    poly[0, _PL, 3] = _LEFT
    return 4


@jit(inline="always")
def _edge_line(j, xy, x, y, width, height):
    """(a_x, a_y, c): the line a.v = c of an edge labelled j of site (x, y)'s polygon."""
    if j >= 0:
        ax = xy[j, 0] - x
        ay = xy[j, 1] - y
        return ax, ay, 0.5 * (ax * (xy[j, 0] + x) + ay * (xy[j, 1] + y))
    if j == _BOTTOM:
        return 0.0, 1.0, 0.0
    if j == _RIGHT:
        return 1.0, 0.0, width
    if j == _TOP:
        return 0.0, 1.0, height
    return 1.0, 0.0, 0.0


@jit(inline="always")
def _canonical(i, xy, poly, cur, nv, width, height):
    """Each vertex of site i's polygon recomputed from the two lines that meet there (the
    labels of its edges), so a cell's coordinates do not depend on the order its cuts came
    in: cells from any candidate lists, or from a search from nothing, are the same bit for
    bit. Returns the vertex count.

    A polygon runs counter-clockwise whatever its history, so a vertex is always the
    meeting of the same incoming and outgoing line, computed by the same operations. A
    vertex between two edges on one line (a coincident twin's bisector, which only a
    rounding cut leaves) is dropped; one whose meeting rounding would move by more than
    1e-6 of the domain (lines within rounding of parallel) stays where the clip put it.
    """
    x = xy[i, 0]
    y = xy[i, 1]
    tol = 1e-6 * (width + height)
    ax, ay, c1 = _edge_line(int(poly[cur, _PL, nv - 1]), xy, x, y, width, height)
    drop = 0
    for k in range(nv):
        bx, by, c2 = _edge_line(int(poly[cur, _PL, k]), xy, x, y, width, height)
        det = ax * by - ay * bx
        poly[cur, _PD, k] = 1.0  # kept
        # (a fused multiply-add leaves a det of rounding size, not 0, for one line twice)
        if abs(det) > 1e-9 * (abs(ax * by) + abs(ay * bx)):
            inv = 1.0 / det
            vx = (c1 * by - c2 * ay) * inv
            vy = (ax * c2 - bx * c1) * inv
            if abs(vx - poly[cur, _PX, k]) + abs(vy - poly[cur, _PY, k]) < tol:
                poly[cur, _PX, k] = vx
                poly[cur, _PY, k] = vy
        elif ax == bx and ay == by and c1 == c2:
            poly[cur, _PD, k] = 0.0
            drop += 1
        ax, ay, c1 = bx, by, c2
    if drop == 0 or nv - drop < 3:
        return nv
    m = 0
    for k in range(nv):
        if poly[cur, _PD, k] != 0.0:
            poly[cur, _PX, m] = poly[cur, _PX, k]
            poly[cur, _PY, m] = poly[cur, _PY, k]
            poly[cur, _PL, m] = poly[cur, _PL, k]
            m += 1
    return m


@jit(inline="always")
def _ring_gap2(x, y, bx, by, k, bucket_size, gw, gh):
    """Squared nearest possible distance from (x, y) of a site in ring ``k`` of buckets
    around bucket (bx, by); infinite when the ring lies wholly outside the grid."""
    dmin = np.inf
    if bx - k >= 0:
        dmin = min(dmin, x - (bx - k + 1) * bucket_size)
    if bx + k < gw:
        dmin = min(dmin, (bx + k) * bucket_size - x)
    if by - k >= 0:
        dmin = min(dmin, y - (by - k + 1) * bucket_size)
    if by + k < gh:
        dmin = min(dmin, (by + k) * bucket_size - y)
    return dmin * dmin


@jit(inline="always")
def _cut_ring(i, k, bx, by, xy, x, y, grid, skip, n_skip, poly, cur, nv, r2):
    """Cut site i's polygon by every site of ring ``k`` of buckets (around its bucket
    (bx, by)) within twice the security radius, except i and ``skip[:n_skip]`` (cut
    already); stops when the polygon is empty. Returns (nv, buffer, r2)."""
    bucket_size, gw, gh, start, order = grid
    for gy in range(by - k, by + k + 1):
        if gy < 0 or gy >= gh:
            continue
        step = 1 if (gy == by - k or gy == by + k) else 2 * k
        # nearest possible distance of this row of buckets, in y
        ey = max(gy * bucket_size - y, 0.0, y - (gy + 1) * bucket_size)
        gx = bx - k
        while gx <= bx + k:
            ex = max(gx * bucket_size - x, 0.0, x - (gx + 1) * bucket_size)
            if gx >= 0 and gx < gw and ex * ex + ey * ey < 4.0 * r2:
                b = gy * gw + gx
                for s in range(start[b], start[b + 1]):
                    j = order[s]
                    # the cheap rejection first: most sites this far out miss the cell
                    if j == i or (xy[j, 0] - x) ** 2 + (xy[j, 1] - y) ** 2 >= 4.0 * r2:
                        continue
                    seen = False
                    for c in range(n_skip):
                        if skip[c] == j:
                            seen = True
                            break
                    if not seen:
                        nv, cur, r2 = _cut(i, j, xy, x, y, poly, cur, nv, r2)
                        if nv == 0:
                            return 0, cur, r2
            gx += step
    return nv, cur, r2


#: sites a disc scan tests at a time before cutting by those within the radius
_SCAN_BLOCK = 32
#: largest twice-security-radius, in buckets, checked by a disc scan (a larger polygon is
#: checked by rings of buckets outwards, which shrink it sooner)
_SCAN_MAX = 3.0


@jit(inline="always")
def _scan_disc(i, xy, x, y, grid, sxy, skip, n_skip, poly, cur, nv, r2, buf):
    """Cut site i's polygon by every site within twice the security radius, except i and
    ``skip[:n_skip]`` (cut already); stops when the polygon is empty. Returns (nv, buffer).

    The buckets meeting the disc are those of a column range per row of buckets, and
    the sites of a range of buckets of one row are one run of ``sxy`` (the sites'
    coordinates in bucket order), so each row is one loop over contiguous coordinates
    that writes the sites within the radius to ``buf`` without a branch per site or per
    bucket (those mispredict: a bucket holds 0 to 3 sites). The disc shrinks as cuts
    shrink the polygon; a site beyond it cannot cut, so the order of the rows does not
    matter. The ranges are widened by 1e-6 px against rounding at bucket borders.
    """
    bucket_size, gw, gh, start, order = grid
    pad = 1e-6
    gy = max(int((y - np.sqrt(4.0 * r2) - pad) / bucket_size), 0)
    while gy < gh:
        lim = np.sqrt(4.0 * r2) + pad
        if gy * bucket_size > y + lim:
            break
        ey = max(gy * bucket_size - y, 0.0, y - (gy + 1) * bucket_size)
        hw2 = lim * lim - ey * ey
        if hw2 > 0.0:
            hw = np.sqrt(hw2)
            gx0 = min(max(int((x - hw) / bucket_size), 0), gw - 1)
            gx1 = min(max(int((x + hw) / bucket_size), 0), gw - 1)
            s = start[gy * gw + gx0]
            s1 = start[gy * gw + gx1 + 1]
            while s < s1:
                e = min(s + _SCAN_BLOCK, s1)
                lim2 = 4.0 * r2
                nb = 0
                for q in range(s, e):
                    dx = sxy[q, 0] - x
                    dy = sxy[q, 1] - y
                    buf[nb] = q
                    nb += dx * dx + dy * dy < lim2
                for b in range(nb):
                    j = order[buf[b]]
                    seen = j == i
                    for c in range(n_skip):  # no early exit: a fixed-length compare
                        seen |= skip[c] == j
                    if not seen:
                        nv, cur, r2 = _cut(i, j, xy, x, y, poly, cur, nv, r2)
                        if nv == 0:
                            return 0, cur
                s = e
        gy += 1
    return nv, cur


@jit
def _search(i, xy, width, height, grid, poly, cand_j, cand_d):
    """Site i's cell polygon from nothing, by the ring search; returns (nv, buffer)."""
    bucket_size, gw, gh, start, order = grid
    x = xy[i, 0]
    y = xy[i, 1]
    nv = _domain(poly, width, height)
    cur = 0
    r2 = _radius2(poly, cur, nv, x, y)
    bx = min(max(int(x / bucket_size), 0), gw - 1)
    by = min(max(int(y / bucket_size), 0), gh - 1)
    # the 3x3 buckets around the site first, nearest first: the polygon shrinks to
    # nearly its final shape in a few cuts and later candidates are mostly rejected
    # by the security radius test alone
    cap = cand_j.shape[0]
    nc = 0
    for gy in range(max(by - 1, 0), min(by + 2, gh)):
        for gx in range(max(bx - 1, 0), min(bx + 2, gw)):
            b = gy * gw + gx
            for s in range(start[b], start[b + 1]):
                j = order[s]
                if j == i:
                    continue
                d2 = (xy[j, 0] - x) ** 2 + (xy[j, 1] - y) ** 2
                if nc < cap:
                    k = nc
                    while k > 0 and cand_d[k - 1] > d2:
                        cand_d[k] = cand_d[k - 1]
                        cand_j[k] = cand_j[k - 1]
                        k -= 1
                    cand_d[k] = d2
                    cand_j[k] = j
                    nc += 1
                elif nv > 0:  # more than cap: cut unsorted, still exact
                    nv, cur, r2 = _cut(i, j, xy, x, y, poly, cur, nv, r2)
    for k in range(nc):
        if nv == 0 or cand_d[k] >= 4.0 * r2:
            break
        nv, cur, r2 = _cut(i, cand_j[k], xy, x, y, poly, cur, nv, r2)
    for k in range(2, max(gw, gh) + 1):
        if nv == 0 or _ring_gap2(x, y, bx, by, k, bucket_size, gw, gh) >= 4.0 * r2:
            break
        nv, cur, r2 = _cut_ring(i, k, bx, by, xy, x, y, grid, cand_j, 0, poly, cur, nv, r2)
    return nv, cur


@jit
def _search_cached(i, xy, width, height, grid, cand, poly, sxy, buf):
    """Site i's cell polygon, cut first by its candidate neighbours ``cand[i]``.

    Then every site within the security radius is checked (:func:`_scan_disc`): a site
    that bounds the cell but is missing from the list is cut there, so the polygon is
    the exact cell whatever the candidates (they only save work). Returns (nv, buffer).
    """
    x = xy[i, 0]
    y = xy[i, 1]
    nv = _domain(poly, width, height)
    cur = 0
    r2 = _radius2(poly, cur, nv, x, y)
    k_max = cand.shape[1]
    nc = 0
    # the candidates are nearly all neighbours: each is cut without the security-radius
    # test (it would keep nearly all), the radius is measured once after them
    while nc < k_max and cand[i, nc] >= 0:
        nv, cur = _cut_always(i, cand[i, nc], xy, x, y, poly, cur, nv)
        nc += 1
        if nv == 0:
            return 0, cur
    r2 = _radius2(poly, cur, nv, x, y)
    bucket_size, gw, gh, start, order = grid
    if 4.0 * r2 <= (_SCAN_MAX * bucket_size) ** 2:
        return _scan_disc(i, xy, x, y, grid, sxy, cand[i], nc, poly, cur, nv, r2, buf)
    # a poor list leaves a large polygon: rings of buckets outwards from the site's own
    # until no site in a ring can lie within twice the security radius (they stop as
    # soon as the cuts found on the way have shrunk it)
    bx = min(max(int(x / bucket_size), 0), gw - 1)
    by = min(max(int(y / bucket_size), 0), gh - 1)
    for k in range(max(gw, gh) + 1):
        if k > 0 and _ring_gap2(x, y, bx, by, k, bucket_size, gw, gh) >= 4.0 * r2:
            break
        nv, cur, r2 = _cut_ring(i, k, bx, by, xy, x, y, grid, cand[i], nc, poly, cur, nv, r2)
        if nv == 0:
            return 0, cur
    return nv, cur


@jit(inline="always")
def _record(i, pl, nv, neighbours):
    """Write the sites bounding cell i (its edges' labels) into ``neighbours[i]``."""
    k_max = neighbours.shape[1]
    m = 0
    for v in range(nv):
        if pl[v] >= 0:
            if m == k_max:  # more than a list holds: searched from nothing next time
                neighbours[i, 0] = UNKNOWN
                return
            neighbours[i, m] = int(pl[v])
            m += 1
    if nv < 3:
        neighbours[i, 0] = UNKNOWN
        return
    if m < k_max:
        neighbours[i, m] = -1


@jit
def _integrate(i, xy, width, height, tables, ss, use_extra, px, py, nv, xlo, xhi, stats):
    """Integrate site i's cell polygon (px, py)[:nv] over the density into ``stats[i]``."""
    x = xy[i, 0]
    y = xy[i, 1]
    for k in range(N_STATS):
        stats[i, k] = 0.0
    if nv < 3:
        stats[i, CX] = x
        stats[i, CY] = y
        return
    ymin = py[0]
    ymax = py[0]
    for v in range(1, nv):
        ymin = min(ymin, py[v])
        ymax = max(ymax, py[v])
    w = tables.shape[1] - 1
    inv = 1.0 / ss
    t0 = max(int(np.ceil(ymin * ss - 0.5)), 0)
    t1 = min(int(np.ceil(ymax * ss - 0.5)), int(height) * ss)  # scanlines ymin <= y_t < ymax
    if t1 <= t0:
        stats[i, CX] = x
        stats[i, CY] = y
        return
    # each edge covers a contiguous run of scanlines: write its crossings into the
    # left/right bounds of those scanlines (two crossings per scanline, no search)
    for t in range(t1 - t0):
        xlo[t] = width
        xhi[t] = 0.0
    for v in range(nv):
        u = v + 1 if v + 1 < nv else 0
        ya = py[v]
        yb = py[u]
        if ya == yb:
            continue
        if ya > yb:
            ya, yb = yb, ya
            xa, xb = px[u], px[v]
        else:
            xa, xb = px[v], px[u]
        ta = max(int(np.ceil(ya * ss - 0.5)), t0)
        tb = min(int(np.ceil(yb * ss - 0.5)), t1)
        slope = (xb - xa) / (yb - ya)
        for t in range(ta, tb):
            xc = xa + ((t + 0.5) * inv - ya) * slope
            k = t - t0
            # unconditional stores: a compare-and-store per crossing mispredicts
            xlo[k] = min(xlo[k], xc)
            xhi[k] = max(xhi[k], xc)
            # a crossing is one end of its scanline: the table rows are far apart (30 KB at
            # 1280 px), so all the ends' cache lines are asked for now, not waited for one
            # by one in the loop below (the row as (t + 1/2) / ss, floored: t // ss without
            # an integer division)
            prefetch(tables, int((t + 0.5) * inv), min(max(int(xc), 0), w - 1))
    mass = 0.0
    sx = 0.0
    sy = 0.0
    sxx = 0.0
    sxy = 0.0
    syy = 0.0
    area = 0.0
    sq = 0.0
    sm = 0.0
    r = t0 // ss  # the pixel row of scanline t, stepped along (no division per scanline)
    sub = t0 - r * ss
    for t in range(t0, t1):
        if sub == ss:
            r += 1
            sub = 0
        sub += 1
        xl = max(xlo[t - t0], 0.0)
        xr = min(xhi[t - t0], width)
        if xr <= xl:
            continue
        yt = (t + 0.5) * inv
        # integrals over [xl, xr) of row r, the end pixels exact (rho constant on them)
        c = min(int(xr), w - 1)
        f = xr - c
        v0 = tables[r, c, _T0]
        rho_c = tables[r, c + 1, _T0] - v0
        m = v0 + rho_c * f
        m1 = tables[r, c, _T1] + rho_c * (xr * xr - c * c) * 0.5
        m2 = tables[r, c, _T2] + rho_c * (xr * xr * xr - c * c * c) * (1.0 / 3.0)
        if use_extra:
            q = tables[r, c, _TQ] + (tables[r, c + 1, _TQ] - tables[r, c, _TQ]) * f
            mm = tables[r, c, _TM] + (tables[r, c + 1, _TM] - tables[r, c, _TM]) * f
        c = min(int(xl), w - 1)
        f = xl - c
        v0 = tables[r, c, _T0]
        rho_c = tables[r, c + 1, _T0] - v0
        m -= v0 + rho_c * f
        m1 -= tables[r, c, _T1] + rho_c * (xl * xl - c * c) * 0.5
        m2 -= tables[r, c, _T2] + rho_c * (xl * xl * xl - c * c * c) * (1.0 / 3.0)
        if use_extra:
            q -= tables[r, c, _TQ] + (tables[r, c + 1, _TQ] - tables[r, c, _TQ]) * f
            mm -= tables[r, c, _TM] + (tables[r, c + 1, _TM] - tables[r, c, _TM]) * f
            sq += q
            sm += mm
        mass += m
        sx += m1
        sy += yt * m
        sxx += m2
        sxy += yt * m1
        syy += yt * yt * m
        area += xr - xl
    mass *= inv
    area *= inv
    stats[i, MASS] = mass
    stats[i, AREA] = area
    if area > 0.0:
        stats[i, RHO2] = sq * inv / area
        stats[i, MAP] = sm * inv / area
    if mass > 0.0:
        cx = sx * inv / mass
        cy = sy * inv / mass
        stats[i, CX] = cx
        stats[i, CY] = cy
        stats[i, IXX] = max(sxx * inv / mass - cx * cx, 0.0)
        stats[i, IXY] = sxy * inv / mass - cx * cy
        stats[i, IYY] = max(syy * inv / mass - cy * cy, 0.0)
    else:
        cx = x
        cy = y
        stats[i, CX] = x
        stats[i, CY] = y
    # inscribed-circle radius estimate: distance from the centroid to the nearest edge
    rin = np.inf
    for v in range(nv):
        u = v + 1 if v + 1 < nv else 0
        ex = px[u] - px[v]
        ey = py[u] - py[v]
        ln = np.sqrt(ex * ex + ey * ey)
        if ln > 0.0:
            d = abs(ex * (cy - py[v]) - ey * (cx - px[v])) / ln
            rin = min(rin, d)
    stats[i, RIN] = rin if rin < np.inf else 0.0


@pjit
def cell_stats_cached(xy, width, height, grid, tables, ss, use_extra, cand, neighbours, visit, n_chunks,
                      stats):
    """Statistics of every site's Voronoi cell.

    Parameters
    ----------
    xy : float64 (N, 2)
        Sites in pixel coordinates, inside [0, width] x [0, height].
    width, height : float
        Domain size in pixels (the density's shape is (height, width)).
    grid : (bucket_size, gw, gh, start, order)
        The bucket grid of the sites: the buckets' side, the grid's size and the
        counting sort ``start``/``order`` from :func:`build_buckets`.
    tables : float64 (H, W + 1, 3 or 5)
        From :func:`prefix_tables` (the density and size map enter only through them).
    ss : int
        Scanlines per pixel row (>= 1).
    use_extra : bool
        Also integrate rho^2 and the size map (5 tables; the variance and map models).
    n_chunks : int
        Work items the sites are cut into (a few per thread balances the load).
    cand : int32 (N, MAX_NEIGHBOURS) or (0, MAX_NEIGHBOURS)
        Candidate neighbours of each site (indices into ``xy``, ended by -1 unless full;
        ``UNKNOWN`` first: search from nothing), e.g. from :func:`carry_neighbours`.
        Any lists give the same cells; good ones make the search cheaper. (0, ...):
        every cell is searched from nothing.
    neighbours : int32 (N, MAX_NEIGHBOURS) or (0, MAX_NEIGHBOURS)
        Written unless empty: the sites bounding each cell, in the layout of ``cand``.
    visit : int64 (K,)
        The sites whose cells are computed, in the order they are visited: ``order`` for
        all (bucket order: neighbouring cells share table rows and sites in cache), or a
        subset of it (an animation frame's active set). The cells are those of the whole
        point set; rows of ``stats`` and ``neighbours`` of other sites are not written.
    stats : float64 (N, N_STATS)
        Written: mass (integral of rho, pixel^2 units), centroid, central second moments
        per unit mass, area, mean rho^2, mean size map, inscribed-radius estimate. Empty
        cells have mass and area 0 and the site as centroid.
    """
    n = xy.shape[0]
    k = visit.shape[0]
    cached = cand.shape[0] == n and n > 0
    record = neighbours.shape[0] == n and n > 0
    order = grid[4]
    # the sites' coordinates in bucket order, for the disc scans of the cached search
    sxy = np.empty((n if cached else 0, 2))
    for s in numba.prange(sxy.shape[0]):
        sxy[s, 0] = xy[order[s], 0]
        sxy[s, 1] = xy[order[s], 1]
    for ch in numba.prange(n_chunks):
        poly = np.empty((2, 4, MAX_VERTS))
        xlo = np.empty(int(height) * ss + 2)
        xhi = np.empty(int(height) * ss + 2)
        cand_j = np.empty(32, np.int64)
        cand_d = np.empty(32)
        buf = np.empty(_SCAN_BLOCK, np.int64)
        lo = ch * k // n_chunks
        hi = (ch + 1) * k // n_chunks
        for s in range(lo, hi):
            i = visit[s]
            # the next cells' rows of the per-site arrays, read in bucket order, not index
            # order: the list two ahead, then the sites named by the list one ahead (asked
            # for one cell ago), and the rows the next cell writes
            if cached and s + 2 < hi:
                prefetch(cand, visit[s + 2], 0)
            if s + 1 < hi:
                nx = visit[s + 1]
                prefetch(stats, nx, 0)
                if record:
                    prefetch(neighbours, nx, 0)
                if cached and cand[nx, 0] != UNKNOWN:
                    for c in range(cand.shape[1]):
                        j = cand[nx, c]
                        if j < 0:
                            break
                        prefetch(xy, j, 0)
            if cached and cand[i, 0] != UNKNOWN:
                nv, cur = _search_cached(i, xy, width, height, grid, cand, poly, sxy, buf)
            else:
                nv, cur = _search(i, xy, width, height, grid, poly, cand_j, cand_d)
            if nv >= 3:
                nv = _canonical(i, xy, poly, cur, nv, width, height)
            px = poly[cur, _PX]
            py = poly[cur, _PY]
            if record:
                _record(i, poly[cur, _PL], nv, neighbours)
            _integrate(i, xy, width, height, tables, ss, use_extra, px, py, nv, xlo, xhi, stats)


@jit
def carry_neighbours(neighbours, parent, first, count, cand):
    """Carry neighbour lists over to a new point set, as candidates for the next pass.

    Serial: a few loads and stores a point, less than the cost of starting threads
    (beside an animation's busy threads a parallel start may wait for a free core).

    Parameters
    ----------
    neighbours : int32 (M, MAX_NEIGHBOURS)
        Last pass's lists (indices of the old points), as written by
        :func:`cell_stats_cached`.
    parent : int64 (N,)
        The old point each new point comes from (-1: none, it is searched from nothing).
    first, count : int64 (M,)
        Old point q became the new points ``first[q] .. first[q] + count[q] - 1`` (count 0:
        removed; 2: split into two children).
    cand : int32 (N, MAX_NEIGHBOURS)
        Written: for each new point its siblings, then the new points of its parent's
        neighbours, ended by -1 unless full (a full list is cut short: any lists give the
        same cells); ``UNKNOWN`` first where nothing is known.
    """
    k_max = cand.shape[1]
    for m in range(parent.shape[0]):
        p = parent[m]
        if p < 0 or neighbours[p, 0] == UNKNOWN:
            cand[m, 0] = UNKNOWN
            continue
        nc = 0
        for c in range(first[p], first[p] + count[p]):
            if c != m and nc < k_max:
                cand[m, nc] = c
                nc += 1
        for k in range(neighbours.shape[1]):
            q = neighbours[p, k]
            if q < 0:
                break
            for c in range(first[q], first[q] + count[q]):
                if nc < k_max:
                    cand[m, nc] = c
                    nc += 1
        if nc < k_max:
            cand[m, nc] = -1
