"""2-opt on a closed tour, from a queue of points (the line style's repair).

The tour is ``t`` (int64 (N,), a cycle) with ``pos[t[i]] == i``; a move replaces the
edges (a, a') and (b, b') by (a, b) and (a', b'), b among a's nearest neighbours,
reversing the shorter side of the cycle. Only points queued (and the ends of the edges
a move changes) are looked at, so a repair stays local.
"""
import numpy as np

from ._jit import jit

EPS = 1e-9


@jit
def _d(xy, a, b):
    dx = xy[a, 0] - xy[b, 0]
    dy = xy[a, 1] - xy[b, 1]
    return np.sqrt(dx * dx + dy * dy)


@jit
def _rev(t, pos, i, j):
    """Reverse the cyclic run t[i..j], or its complement if shorter (the same cycle)."""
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
        i = i + 1 if i + 1 < m else 0
        j = j - 1 if j > 0 else m - 1


@jit
def two_opt(xy, nbr, t, pos, queue, max_moves):
    """2-opt moves from the points in ``queue`` (int64, any length) until none gains.

    ``nbr`` int64 (N, k) nearest neighbours (-1 padded). ``t``, ``pos`` updated in
    place. Returns the number of moves (at most ``max_moves``, < 0: no cap).
    """
    m = t.shape[0]
    if m < 4:
        return 0
    inq = np.zeros(m, np.bool_)
    cap = 4 * m + queue.shape[0] + 16
    q = np.empty(cap, np.int64)
    head = 0
    tail = 0
    for a in queue:
        if not inq[a]:
            q[tail % cap] = a
            tail += 1
            inq[a] = True
    moves = 0
    k = nbr.shape[1]
    while head < tail:
        a = q[head % cap]
        head += 1
        inq[a] = False
        improved = True
        while improved:
            improved = False
            for direction in range(2):
                pa = pos[a]
                an = t[(pa + 1) % m] if direction == 0 else t[(pa - 1) % m]
                daan = _d(xy, a, an)
                for s in range(k):
                    b = nbr[a, s]
                    if b < 0:
                        break
                    g1 = daan - _d(xy, a, b)
                    if g1 <= EPS:
                        break  # neighbours nearest first: no farther b can gain
                    pb = pos[b]
                    bn = t[(pb + 1) % m] if direction == 0 else t[(pb - 1) % m]
                    if b == an or bn == a:
                        continue
                    gain = g1 + _d(xy, b, bn) - _d(xy, an, bn)
                    if gain > EPS:
                        # forward: a -> an ... b -> bn becomes a -> b ... an -> bn
                        if direction == 0:
                            _rev(t, pos, pos[an], pos[b])
                        else:
                            _rev(t, pos, pos[b], pos[an])
                        moves += 1
                        for z in (a, an, b, bn):
                            if not inq[z] and tail - head < cap:
                                q[tail % cap] = z
                                tail += 1
                                inq[z] = True
                        improved = True
                        break
                if improved:
                    break
            if max_moves >= 0 and moves >= max_moves:
                return moves
    return moves


@jit
def cheapest_insertion(xy, cand, nxt, prv, alive, p):
    """Insert point ``p`` into the linked cycle (``nxt``/``prv``) beside one of its
    candidate neighbours ``cand`` (int64, -1 padded) where the added length is least.
    ``alive`` marks the points in the cycle; returns False if no candidate is."""
    best = np.inf
    ba = -1
    bb = -1
    for s in range(cand.shape[0]):
        a = cand[s]
        if a < 0:
            break
        if not alive[a]:
            continue
        for side in range(2):
            b = nxt[a] if side == 0 else prv[a]
            x, y = (a, b) if side == 0 else (b, a)
            c = _d(xy, x, p) + _d(xy, p, y) - _d(xy, x, y)
            if c < best:
                best = c
                ba = x
                bb = y
    if ba < 0:
        return False
    nxt[ba] = p
    prv[p] = ba
    nxt[p] = bb
    prv[bb] = p
    alive[p] = True
    return True
