"""A consistent winding for a mesh whose neighbouring triangles disagree: a walk over the
faces (breadth first, from the lowest face of each connected part) flips each face that
crosses the edge it shares with the face it was reached from in the same direction.

numpy and scipy's graph search only (trimesh's repair needs networkx)."""
from __future__ import annotations

import numpy as np

from ..errors import LbganimError


def orient(F) -> np.ndarray:
    """F (int64 (NF, 3)) with faces flipped so that every interior edge is crossed in
    opposite directions by its two faces; each connected part keeps the winding of its
    lowest-numbered face. Edges must have at most two faces. Raises LbganimError where no
    such winding exists (a Moebius strip)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    F = np.ascontiguousarray(F, np.int64)
    nf = len(F)
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    n = int(F.max()) + 1 if nf else 1
    key = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    pair = np.flatnonzero(ks[1:] == ks[:-1])
    h1, h2 = order[pair], order[pair + 1]
    f1, f2 = h1 // 3, h2 // 3
    same = (a[h1] == a[h2]).astype(np.int8)  # 1: the two faces cross the edge the same way
    # edge weights 1 + same, so that a same-way edge is told apart from a missing one
    g = coo_matrix((np.r_[same, same] + 1, (np.r_[f1, f2], np.r_[f2, f1])), shape=(nf, nf)).tocsr()
    flip = np.zeros(nf, np.int8)
    n_parts, part = connected_components(g, directed=False)
    starts = np.full(n_parts, nf)
    np.minimum.at(starts, part, np.arange(nf))
    for s in starts:
        seq, pred = breadth_first_order(g, int(s), directed=False, return_predecessors=True)
        rel = np.asarray(g[pred[seq[1:]], seq[1:]]).ravel() - 1
        for node, p, r in zip(seq[1:].tolist(), pred[seq[1:]].tolist(), rel.tolist()):
            flip[node] = flip[p] ^ r  # in breadth-first order the predecessor is settled
    # every shared edge, not only the walk's, must now be crossed in opposite directions
    if np.any((same ^ flip[f1] ^ flip[f2]) != 0):
        raise LbganimError("the mesh cannot be oriented consistently (a Moebius strip or "
                           "non-manifold vertices)")
    out = F.copy()
    out[flip == 1] = out[flip == 1][:, [0, 2, 1]]
    return out
