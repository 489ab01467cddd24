"""Pen order for a plotter: an open travelling-salesman path over the dot centres.

A nearest-neighbour path over a uniform grid gives the start (about 25 % above the
optimum on even point sets); 2-opt and Or-opt moves restricted to each point's k
nearest neighbours, driven by a queue of points whose surroundings changed ("don't
look bits"), take it to a few per cent above. The open path is a cycle through one
extra *free* node (index N) whose distance to every point is zero: the best cycle
through it is the best path with free ends.

The tour is an array ``t`` of nodes with ``pos[t[i]] == i``; every move is a sequence
of 2-opt reconnections, each reversing the shorter side of the cycle, so a move costs
the length of the shorter side and never more than N / 2.
"""
import numba
import numpy as np

from ._jit import jit, pjit
from .voronoi import build_buckets as build_grid  # noqa: F401 - the one counting sort of points into a grid

#: a move must gain more than this (pixels), so rounding cannot make the search cycle
EPS = 1e-9


@jit
def ring_cells(cx, cy, r, gw, gh, out):
    """The grid cells at Chebyshev distance ``r`` from cell (cx, cy) that lie in the
    gw x gh grid, written to ``out`` (at least 8 r + 1 long); returns their count."""
    n = 0
    for yy in range(max(cy - r, 0), min(cy + r, gh - 1) + 1):
        edge = yy == cy - r or yy == cy + r
        step = 1 if edge or r == 0 else 2 * r
        xx = cx - r
        while xx <= cx + r:
            if 0 <= xx < gw:
                out[n] = yy * gw + xx
                n += 1
            xx += step
    return n


@pjit
def neighbours(xy, cell, gw, gh, start, order, out):
    """The k nearest other points of every point (k = out.shape[1]), nearest first.

    ``out`` int64 (N, k) is written; rows of points with fewer than k others are
    padded with -1. Ring search over the grid: ring r+1 lies at least r cells away.
    """
    n = xy.shape[0]
    k = out.shape[1]
    for i in numba.prange(n):
        best_d = np.full(k, np.inf)
        best_j = np.full(k, -1, np.int64)
        x = xy[i, 0]
        y = xy[i, 1]
        cx = min(max(int(x / cell), 0), gw - 1)
        cy = min(max(int(y / cell), 0), gh - 1)
        rmax = max(gw, gh)
        ring = np.empty(8 * rmax + 1, np.int64)
        for r in range(rmax + 1):
            for t in range(ring_cells(cx, cy, r, gw, gh, ring)):
                c = ring[t]
                for s in range(start[c], start[c + 1]):
                    j = order[s]
                    if j == i:
                        continue
                    dx = xy[j, 0] - x
                    dy = xy[j, 1] - y
                    d = dx * dx + dy * dy
                    if d < best_d[k - 1] or (d == best_d[k - 1] and j < best_j[k - 1]):
                        m = k - 1
                        while m > 0 and (best_d[m - 1] > d or (best_d[m - 1] == d and best_j[m - 1] > j)):
                            best_d[m] = best_d[m - 1]
                            best_j[m] = best_j[m - 1]
                            m -= 1
                        best_d[m] = d
                        best_j[m] = j
            reach = r * cell
            if best_j[k - 1] >= 0 and best_d[k - 1] <= reach * reach:
                break
        for m in range(k):
            out[i, m] = best_j[m]


@jit
def nearest_neighbour_path(xy, first, cell, gw, gh, start, order, out):
    """Greedy path: from ``first``, always on to the nearest unvisited point.

    ``out`` int64 (N,) receives the visiting order. Visited points leave their grid
    cell (swap with the cell's last live entry), so a search only meets live points.
    """
    n = xy.shape[0]
    live = order.copy()
    cnt = np.empty(gw * gh, np.int64)
    slot = np.empty(n, np.int64)
    cell_of = np.empty(n, np.int64)
    for c in range(gw * gh):
        cnt[c] = start[c + 1] - start[c]
        for s in range(start[c], start[c + 1]):
            slot[order[s]] = s
            cell_of[order[s]] = c
    cur = first
    rmax = max(gw, gh)
    ring = np.empty(8 * rmax + 1, np.int64)
    for step_i in range(n):
        out[step_i] = cur
        # remove cur from its cell
        c = cell_of[cur]
        last = start[c] + cnt[c] - 1
        s = slot[cur]
        other = live[last]
        live[s] = other
        slot[other] = s
        live[last] = cur
        slot[cur] = last
        cnt[c] -= 1
        if step_i == n - 1:
            break
        x = xy[cur, 0]
        y = xy[cur, 1]
        cx = min(max(int(x / cell), 0), gw - 1)
        cy = min(max(int(y / cell), 0), gh - 1)
        best = -1
        best_d = np.inf
        for r in range(rmax + 1):
            for t in range(ring_cells(cx, cy, r, gw, gh, ring)):
                cc = ring[t]
                for q in range(start[cc], start[cc] + cnt[cc]):
                    j = live[q]
                    dx = xy[j, 0] - x
                    dy = xy[j, 1] - y
                    d = dx * dx + dy * dy
                    if d < best_d or (d == best_d and j < best):
                        best_d = d
                        best = j
            reach = r * cell
            if best >= 0 and best_d <= reach * reach:
                break
        cur = best


@jit
def _dist(xy, a, b):
    n = xy.shape[0]
    if a == n or b == n:  # the free node
        return 0.0
    dx = xy[a, 0] - xy[b, 0]
    dy = xy[a, 1] - xy[b, 1]
    return np.sqrt(dx * dx + dy * dy)


@jit
def _reverse(t, pos, i, j, log):
    """Reverse the cyclic run t[i..j] (forward from i to j), or its complement if shorter
    (the same cycle, read the other way).

    ``log`` int64 (L, 2): row 0 holds the count of logged reversals (-1: not logging),
    rows 1.. the (i, j) of each; replaying them backwards undoes them (each is its own
    inverse). A full log stops logging (count -2) so the caller knows it cannot undo.
    """
    c = log[0, 0]
    if c >= 0:
        if c + 1 < log.shape[0]:
            log[c + 1, 0] = i
            log[c + 1, 1] = j
            log[0, 0] = c + 1
        else:
            log[0, 0] = -2
    m = t.shape[0]
    length = (j - i) % m + 1
    if 2 * length > m:
        i, j = (j + 1) % m, (i - 1) % m
        length = m - length
    for _ in range(length // 2):
        a = t[i]
        b = t[j]
        t[i] = b
        pos[b] = i
        t[j] = a
        pos[a] = j
        i += 1  # wrap without a division: this loop is most of the search's time
        if i == m:
            i = 0
        j -= 1
        if j < 0:
            j = m - 1


@jit
def _succ(t, pos, a):
    i = pos[a] + 1
    return t[i if i < t.shape[0] else 0]


@jit
def _pred(t, pos, a):
    i = pos[a] - 1
    return t[i if i >= 0 else t.shape[0] - 1]


@jit
def _move2(t, pos, x1, x2, y1, y2, log):
    """2-opt: replace the edges (x1, x2), (y1, y2) by (x1, y1), (x2, y2).

    Valid when the cycle reads x1 -> x2 ... y1 -> y2 in one of its two directions.
    """
    if _succ(t, pos, x1) == x2:
        _reverse(t, pos, pos[x2], pos[y1], log)
    else:
        _reverse(t, pos, pos[y1], pos[x2], log)


@jit
def _insert(t, pos, p, s1, s2, nx, c, d, log):
    """Or-opt: move the run p -> s1 .. s2 -> nx between c and d (c -> d in the same
    reading; c, d outside the run), leaving c next to s2 and s1 next to d."""
    _move2(t, pos, p, s1, c, d, log)      # p - c, s1 - d: the run and p..c reversed
    if c != nx:
        _move2(t, pos, p, c, nx, s2, log)  # p - nx, c - s2


@jit
def _push(queue, inq, head_tail, a):
    if not inq[a]:
        m = queue.shape[0]
        queue[head_tail[1] % m] = a
        head_tail[1] += 1
        inq[a] = True


@jit
def _local_search(xy, nbr, t, pos, queue, inq, ht, log, max_moves):
    """2-opt and Or-opt moves until the queue of points to look at is empty.

    Returns (moves made, total length gained).
    """
    n = xy.shape[0]
    m = n + 1
    k = nbr.shape[1]
    moves = 0
    total = 0.0
    while ht[0] < ht[1] and (max_moves < 0 or moves < max_moves):
        a = queue[ht[0] % m]
        ht[0] += 1
        inq[a] = False
        if a == n:  # the free node has no neighbour list
            continue
        done = False
        # 2-opt: a new edge (a, b) replaces (a, a's next) in either reading
        for direction in range(2):
            an = _succ(t, pos, a) if direction == 0 else _pred(t, pos, a)
            d_a_an = _dist(xy, a, an)
            for q in range(k):
                b = nbr[a, q]
                if b < 0:
                    break
                g1 = d_a_an - _dist(xy, a, b)
                if g1 <= EPS:
                    break
                bn = _succ(t, pos, b) if direction == 0 else _pred(t, pos, b)
                if b == an or bn == a:
                    continue
                gain = g1 + _dist(xy, b, bn) - _dist(xy, an, bn)
                if gain > EPS:
                    _move2(t, pos, a, an, b, bn, log)
                    total += gain
                    _push(queue, inq, ht, a)
                    _push(queue, inq, ht, an)
                    _push(queue, inq, ht, b)
                    _push(queue, inq, ht, bn)
                    moves += 1
                    done = True
                    break
            if done:
                break
        if done:
            _push(queue, inq, ht, a)
            continue
        # Or-opt: the run of L points starting at a, read forwards or backwards
        for direction in range(2):
            for length in range(1, 4):
                s1 = a
                s2 = a
                ok = True
                for _ in range(length - 1):
                    s2 = _succ(t, pos, s2) if direction == 0 else _pred(t, pos, s2)
                    if s2 == n:
                        ok = False
                if not ok:
                    break
                p = _pred(t, pos, s1) if direction == 0 else _succ(t, pos, s1)
                nx = _succ(t, pos, s2) if direction == 0 else _pred(t, pos, s2)
                if p == nx:
                    break
                g0 = _dist(xy, p, s1) + _dist(xy, s2, nx) - _dist(xy, p, nx)
                if g0 <= EPS:
                    continue
                for end in range(2):
                    e = s1 if end == 0 else s2  # the run's end that meets c
                    f = s2 if end == 0 else s1
                    for q in range(k):
                        c = nbr[e, q]
                        if c < 0:
                            break
                        g1 = g0 - _dist(xy, c, e)
                        if g1 <= EPS:
                            break
                        # c must lie outside the run
                        inside = False
                        w = s1
                        for _ in range(length):
                            if w == c:
                                inside = True
                            w = _succ(t, pos, w) if direction == 0 else _pred(t, pos, w)
                        if inside:
                            continue
                        for side in range(2):
                            d = _succ(t, pos, c) if side == 0 else _pred(t, pos, c)
                            if d == s1 or d == s2:
                                continue
                            gain = g1 + _dist(xy, c, d) - _dist(xy, f, d)
                            if gain <= EPS:
                                continue
                            # _insert wants a reading p -> s1 .. s2 -> nx with c -> d
                            if (side == 0) == (direction == 0):  # c -> d in this reading
                                if d == p:  # backwards: nx -> s2 .. s1 -> p -> c
                                    _insert(t, pos, nx, s2, s1, p, p, c, log)
                                else:
                                    _insert(t, pos, p, s1, s2, nx, c, d, log)
                            else:  # d -> c: read backwards, the run is nx -> s2 .. s1 -> p
                                if d == nx:  # forwards: p -> s1 .. s2 -> nx -> c
                                    _insert(t, pos, p, s1, s2, nx, nx, c, log)
                                else:
                                    _insert(t, pos, nx, s2, s1, p, c, d, log)
                            # the run now sits between c and d; turn it so e meets c
                            y = _succ(t, pos, c)
                            if y != s1 and y != s2:
                                y = _pred(t, pos, c)
                            if y != e:
                                _move2(t, pos, c, y, e, d, log)
                            total += gain
                            for z in (p, nx, s1, s2, c, d):
                                _push(queue, inq, ht, z)
                            moves += 1
                            done = True
                            break
                        if done:
                            break
                    if done:
                        break
                if done:
                    break
            if done:
                break
    return moves, total


@jit
def _hash(seed, a):
    z = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(a) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@jit
def improve(xy, nbr, tour, kicks, seed, span):
    """Local search, then ``kicks`` rounds of perturbation (iterated local search).

    A kick swaps two short consecutive runs of the path (a local double bridge, the move
    2-opt and Or-opt cannot undo), the local search repairs around it, and the result is
    kept only if the path got shorter; otherwise the logged reversals are replayed
    backwards. Deterministic for a ``seed``.

    Parameters
    ----------
    xy : float64 (N, 2); nbr : int64 (N, k) nearest neighbours (-1 padded).
    tour : int64 (N,) a visiting order, improved in place.
    kicks : perturbation rounds (0: local search only); span : longest run a kick moves.

    Returns the number of kicks kept.
    """
    n = xy.shape[0]
    if n < 8:
        return 0
    m = n + 1
    t = np.empty(m, np.int64)
    t[:n] = tour
    t[n] = n  # the free node closes the path into a cycle
    pos = np.empty(m, np.int64)
    for i in range(m):
        pos[t[i]] = i
    queue = np.empty(m, np.int64)
    inq = np.zeros(m, np.bool_)
    ht = np.zeros(2, np.int64)  # head, tail (monotone counters)
    for i in range(n):
        _push(queue, inq, ht, tour[i])
    log = np.zeros((4096, 2), np.int64)
    log[0, 0] = -1
    _local_search(xy, nbr, t, pos, queue, inq, ht, log, -1)
    span = max(min(span, (m - 4) // 3), 1)
    kept = 0
    for kick in range(kicks):
        h = _hash(seed, kick)
        i = np.int64(h % np.uint64(m))
        l1 = 1 + np.int64((h >> np.uint64(20)) % np.uint64(span))
        l2 = 1 + np.int64((h >> np.uint64(40)) % np.uint64(span))
        a = t[i]
        b0 = t[(i + 1) % m]
        b1 = t[(i + l1) % m]
        c0 = t[(i + l1 + 1) % m]
        c1 = t[(i + l1 + l2) % m]
        d = t[(i + l1 + l2 + 1) % m]
        delta = (_dist(xy, a, c0) + _dist(xy, c1, b0) + _dist(xy, b1, d)
                 - _dist(xy, a, b0) - _dist(xy, b1, c0) - _dist(xy, c1, d))
        log[0, 0] = 0
        # a B C d -> a C B d: reverse B C, then each run back
        _reverse(t, pos, (i + 1) % m, (i + l1 + l2) % m, log)
        _reverse(t, pos, pos[c1], pos[c0], log) if _succ(t, pos, a) == c1 else \
            _reverse(t, pos, pos[c0], pos[c1], log)
        if _succ(t, pos, c1) == b1:
            _reverse(t, pos, pos[b1], pos[b0], log)
        else:
            _reverse(t, pos, pos[b0], pos[b1], log)
        for z in (a, b0, b1, c0, c1, d):
            _push(queue, inq, ht, z)
        moves, gain = _local_search(xy, nbr, t, pos, queue, inq, ht, log, 1000)
        while ht[0] < ht[1]:  # a capped search may leave points queued
            inq[queue[ht[0] % m]] = False
            ht[0] += 1
        count = log[0, 0]
        log[0, 0] = -1
        if gain - delta > EPS or count < 0:
            kept += 1
        else:  # undo: each reversal is its own inverse
            for q in range(count, 0, -1):
                _reverse(t, pos, log[q, 0], log[q, 1], log)
    tour[:] = _open(t, pos, n)
    return kept


@jit
def _open(t, pos, n):
    """The cycle cut at the free node: the path of the N points."""
    out = np.empty(n, np.int64)
    i = (pos[n] + 1) % (n + 1)
    for q in range(n):
        out[q] = t[i]
        i = (i + 1) % (n + 1)
    return out


@jit
def path_length(xy, tour):
    """Sum of the distances between consecutive points of ``tour``."""
    s = 0.0
    for q in range(tour.shape[0] - 1):
        dx = xy[tour[q + 1], 0] - xy[tour[q], 0]
        dy = xy[tour[q + 1], 1] - xy[tour[q], 1]
        s += np.sqrt(dx * dx + dy * dy)
    return s
