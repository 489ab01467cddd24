"""LBG on a surface (paper section 5): split / keep / remove restricted Voronoi cells.

One iteration computes every cell on the mesh (:func:`kernels.rvd`), applies the 2-D
engine's per-cell rule (:func:`lbganim.stipple.lbg_update`) and puts the new points back
on the surface. The rule works on each cell in its own tangent plane: the cell's
centroid sits at the centre of a notional square domain, its second moments are taken
in an orthonormal frame (e1, e2) of its mean normal, so a split's two children land at
the centroid plus/minus half the cell's radius along the major axis of the tangent-plane
moments, as in 2-D; the tangent-plane offsets are then mapped back to 3-D and projected
onto the mesh (the Euclidean centroid's projection, the simple form of the paper's
tangent-plane iteration of Wang et al. 2015).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from ..errors import LbganimError
from ..kernels import voronoi as V2
from ..stipple import History, lbg_update
from . import kernels as K
from .grid import Grid
from .mesh import Mesh
from .params import SurfaceParams

#: the notional 2-D domain of the per-cell rule: [0, 2L]^2, each centroid at (L, L) (in
#: units of the mesh's bounding-box diagonal, so float64 keeps ~1e-13 of a cell)
_L = 1.0e3
#: point counts: at most POINTS_PER_FACE per input triangle (but MIN_POINTS_CAP on any
#: mesh), and never more than MAX_POINTS (the parameter table's bound)
POINTS_PER_FACE = 8
MIN_POINTS_CAP = 10_000
MAX_POINTS = 5_000_000
#: the fewest points of a closed remesh (a tetrahedron)
MIN_CLOSED_POINTS = 4
#: corners where three cells meet, at most, per cell (a cell has about 6)
TRIPLES_CAP = 32
#: step limit of a projection's walk over the faces (beyond it: the search around the nearest vertices)
WALK_STEPS = 200


@dataclass
class Cells:
    """The restricted Voronoi cells of a point set (float64 arrays, one row per point)."""

    stats: np.ndarray       # (N, N_SSTATS), moments about each point
    triples: np.ndarray     # (N, T, 2)
    n_triples: np.ndarray   # (N,)
    faces: np.ndarray       # (N, T + 1): the point's face, then each triple's face

    @property
    def mass(self):
        return self.stats[:, K.S_MASS]

    @property
    def area(self):
        return self.stats[:, K.S_AREA]


@dataclass
class SurfaceResult:
    """Final points on the surface and how they were reached."""

    xyz: np.ndarray         # float64 (N, 3)
    id: np.ndarray          # int64 (N,)
    face: np.ndarray        # int64 (N,) the face holding each point
    cells: Cells
    target: float           # target mass of one cell
    history: History
    lbg_iterations: int
    mass_ratio_converged: np.ndarray  # mass / target of each cell when LBG converged

    def __len__(self):
        return len(self.xyz)


class SurfaceSampler:
    """LBG sampling state on one mesh and density.

    Parameters
    ----------
    mesh : Mesh
    rho : float64 (NV,) per-vertex density (linear over faces), area-mean about 1.
    params : SurfaceParams
    """

    def __init__(self, mesh: Mesh, rho: np.ndarray, params: SurfaceParams = SurfaceParams()):
        self.mesh = mesh
        self.params = params
        self.rho = np.ascontiguousarray(rho, dtype=np.float64)
        if self.rho.shape != (len(mesh.V),):
            raise LbganimError("the density needs one value per vertex")
        # centroids weighted by rho^2: a CVT puts points at density w^(1/2) on a surface,
        # so the relaxation keeps the mass balance's density rho (see params)
        self.wgt = self.rho ** params.centroid_exponent
        self.scale = mesh.diagonal()
        self.total_mass = float(self.rho @ mesh.vertex_areas())
        self.mesh_area = mesh.area()
        self.target = self._target()
        self.xyz = np.zeros((0, 3))
        self.face = np.zeros(0, np.int64)
        self.ids = np.zeros(0, np.int64)
        self.next_id = 0
        self.counter = 0
        self.history = History()
        self.cells = None
        self.boundary = _boundary_edges(mesh)
        # the spacing of points at the mean density (hexagonal cells of area target / 1)
        self.spacing = math.sqrt(2.0 * self.target / math.sqrt(3.0))
        self.corners = mesh.corners if params.pin_corners else np.zeros(0, np.int64)

    def max_points(self) -> int:
        """The most points a run may ask for: far more points than input triangles add no
        detail to a piecewise-flat surface, only time (a few ms a point)."""
        return min(MAX_POINTS, max(MIN_POINTS_CAP, POINTS_PER_FACE * len(self.mesh.F)))

    def _target(self) -> float:
        p = self.params
        cap = self.max_points()
        why = f"at most {cap:,} for {len(self.mesh.F):,} input triangles"
        if p.initial_points > cap:
            raise LbganimError(f"--initial-points {p.initial_points} is too many ({why})")
        if p.points is not None:
            if p.points < MIN_CLOSED_POINTS and self.mesh.watertight:
                raise LbganimError(f"--points {p.points} is too few for a closed surface: the "
                                   f"smallest closed mesh, a tetrahedron, has {MIN_CLOSED_POINTS}")
            if p.points > cap:
                raise LbganimError(f"--points {p.points} is too many ({why}): "
                                   "a finer remesh than the input adds no detail")
            return self.total_mass / p.points
        # a hexagonal cell with edge length l has area sqrt(3)/2 l^2 (at the mean density)
        t = 0.5 * math.sqrt(3.0) * p.edge_length ** 2
        n = self.total_mass / t
        if n > cap:
            raise LbganimError(f"edge length {p.edge_length:g} needs about {n:.3g} points "
                               f"({why}): use a longer edge")
        return t

    # -- points ---------------------------------------------------------------------------
    def init_random(self, n: int):
        rng = np.random.default_rng(self.params.seed)
        a = self.mesh.face_areas()
        t = rng.choice(len(a), size=n, p=a / a.sum())
        # a cell never crosses into another connected part: each part needs a point
        comp = _face_components(self.mesh)
        missing = np.setdiff1d(np.unique(comp), comp[t])
        if len(missing):
            t = np.concatenate([t, [rng.choice(np.flatnonzero(comp == c)) for c in missing]])
            n = len(t)
        r = rng.random((n, 2))
        flip = r.sum(1) > 1
        r[flip] = 1 - r[flip]
        F, Vx = self.mesh.F, self.mesh.V
        p = Vx[F[t, 0]] + r[:, :1] * (Vx[F[t, 1]] - Vx[F[t, 0]]) + r[:, 1:] * (Vx[F[t, 2]] - Vx[F[t, 0]])
        self.set_points(p, np.arange(n, dtype=np.int64), faces=t)

    def set_points(self, xyz, ids=None, faces=None):
        """Put points on the mesh (``faces``: a face near each, optional, see :meth:`project`)."""
        xyz, face = self.project(np.asarray(xyz, np.float64), faces)
        self.xyz, self.face = xyz, face
        self.ids = np.arange(len(xyz), dtype=np.int64) if ids is None else np.asarray(ids, np.int64)
        self.next_id = max(self.next_id, int(self.ids.max()) + 1 if len(self.ids) else 0)
        self.cells = None

    def project(self, P, start=None):
        """Closest points on the mesh (float64 (M, 3)) and their faces; ``start`` (int64
        (M,), optional): a face near each point, where a walk over the faces begins (a
        point moved by less than a cell from its old face), else the faces around the
        nearest input vertices are searched."""
        P = np.ascontiguousarray(P, dtype=np.float64)
        out = np.empty_like(P)
        face = np.empty(len(P), np.int64)
        d2 = np.empty(len(P))
        m = self.mesh
        if start is not None:
            K.walk_closest(P, np.ascontiguousarray(start, dtype=np.int64), m.V, m.F, m.face_adj,
                           m.vf_start, m.vf_face, WALK_STEPS, out, face, d2)
            lost = np.flatnonzero(face < 0)
            if len(lost):
                out[lost], face[lost] = self.project(P[lost])
            return out, face
        _, cand = self.vgrid.query(P, min(6, len(m.V)))
        K.closest_points(P, cand, m.V, m.F, m.vf_start, m.vf_face, out, face, d2)
        return out, face

    @functools.cached_property
    def vgrid(self):
        """The input's vertices in a grid (for projections without a start face)."""
        from .density import mean_edge_length

        return Grid(self.mesh.V, mean_edge_length(self.mesh))

    def _snap_to_boundary(self, p3, s, old):
        """Relaxation on a mesh with boundary: a cell along the boundary moves its point to
        the boundary, to the centroid of its boundary pieces (a 1-D Lloyd step), so the
        remesh reaches the boundary instead of stopping half a cell short of it."""
        blen = s[:, K.S_BLEN]
        on = blen > self.params.boundary_snap * np.sqrt(np.maximum(s[:, K.S_AREA], 0.0))
        if not on.any():
            return p3
        out = p3.copy()
        rows = np.flatnonzero(on)
        # the boundary moments are about the cell's old point
        b = old[rows] + s[rows, K.S_BX:K.S_BZ + 1] / blen[rows, None]
        out[rows] = _closest_on_segments(b, *self.boundary)
        if len(self.corners):
            # a boundary corner pins the point of the cell that holds it (the nearest point),
            # or the remesh would cut the corner off
            d2, near = Grid(old[rows], self.spacing).query(self.mesh.V[self.corners], 1)
            d2, near = d2[:, 0], near[:, 0]
            for c in np.argsort(d2, kind="stable"):
                if near[c] >= 0 and d2[c] < self.spacing ** 2:
                    out[rows[near[c]]] = self.mesh.V[self.corners[c]]
                    near[near == near[c]] = -1  # one corner a point: the nearest
        return out

    # -- cells ----------------------------------------------------------------------------
    def compute_cells(self) -> Cells:
        n = len(self.xyz)
        if n == 0:
            raise LbganimError("no points left on the surface")
        m = self.mesh
        stats = np.empty((n, K.N_SSTATS))
        # a cell has about 6 corners where three cells meet
        triples = np.empty((n, TRIPLES_CAP, 2), np.int64)
        faces = np.empty((n, TRIPLES_CAP + 1), np.int64)
        faces[:, 0] = self.face
        nt = np.empty(n, np.int64)
        # cells of the grid about a point spacing wide
        tree = Grid(self.xyz, math.sqrt(2.0 * self.mesh_area / (math.sqrt(3.0) * n)))
        which = np.arange(n, dtype=np.int64)
        # 12 neighbours close all but ~1 % of the cells; those are done again with more
        k = 12
        while True:
            kk = min(k, n - 1)
            if kk > 0:
                _, nbr = tree.query(self.xyz if len(which) == n else self.xyz[which], kk + 1)
                # drop each point itself (not always column 0 when points coincide)
                nbr = _without_self(nbr, which)
            else:
                nbr = np.full((len(which), 1), -1, np.int64)
            chunks = int(min(len(which), 8 * numba.get_num_threads()))
            K.rvd(self.xyz, nbr, m.V, m.F, m.face_adj, self.rho, self.wgt, which, chunks,
                  stats, triples, faces, nt)
            which = which[stats[which, K.S_OPEN] > 0]
            if not len(which) or kk >= n - 1:
                break
            k *= 4
        self.cells = Cells(stats, triples, nt, faces)
        return self.cells

    # -- one iteration --------------------------------------------------------------------
    def step(self, lower, upper, *, split=True, remove=True, balance_to=None, fraction=1.0):
        """One LBG iteration; returns (splits, removals, error)."""
        c = self.compute_cells()
        s = c.stats
        n = len(s)
        mass, area, wsum = s[:, K.S_MASS], s[:, K.S_AREA], s[:, K.S_WGT]
        ok = (mass > 0) & (area > 0) & (wsum > 0)
        w = np.where(ok, wsum, 1.0)
        d = s[:, K.S_WX:K.S_WZ + 1] / w[:, None]  # centroid about the point
        centroid = self.xyz + d
        nrm = s[:, K.S_NX:K.S_NZ + 1]
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        e1, e2 = _frame(nrm)
        C = np.empty((n, 3, 3))
        idx = {(0, 0): K.S_XX, (0, 1): K.S_XY, (0, 2): K.S_XZ, (1, 1): K.S_YY, (1, 2): K.S_YZ,
               (2, 2): K.S_ZZ}
        for (a, b), col in idx.items():
            C[:, a, b] = C[:, b, a] = s[:, col] / w - d[:, a] * d[:, b]
        st2 = np.zeros((n, V2.N_STATS))
        st2[:, V2.MASS] = np.where(ok, mass, 0.0)
        st2[:, V2.AREA] = np.where(ok, area, 0.0)
        st2[:, V2.CX] = _L
        st2[:, V2.CY] = _L
        # lengths in units of the diagonal, so the notional domain's size is fixed
        inv = 1.0 / (self.scale * self.scale)
        st2[:, V2.IXX] = np.einsum("ni,nij,nj->n", e1, C, e1) * inv
        st2[:, V2.IXY] = np.einsum("ni,nij,nj->n", e1, C, e2) * inv
        st2[:, V2.IYY] = np.einsum("ni,nij,nj->n", e2, C, e2) * inv
        st2[:, V2.AREA] *= inv  # split offset: half of sqrt(area / pi)
        target = np.full(n, self.target)
        # the rule reads AREA only for > 0 and the split offset: mass stays in mass units
        uv, out_ids, decision, counts = lbg_update(
            st2, target, lower, upper, self.ids, self.next_id, 2 * _L, 2 * _L,
            self.params.seed, self.counter, split=split, remove=remove, balance_to=balance_to,
            fraction=fraction)
        from ..kernels import lbg as KL

        parent = np.repeat(np.arange(n), counts)
        uv = (uv - _L) * self.scale
        p3 = centroid[parent] + uv[:, :1] * e1[parent] + uv[:, 1:] * e2[parent]
        err = float(np.mean((mass / self.target - 1.0) ** 2))
        splits = int((decision == KL.SPLIT).sum())
        removals = int((decision == KL.REMOVE).sum())
        self.history.append(n, splits, removals, err, lower, upper)
        self.next_id += splits
        self.counter += 1
        if self.boundary is not None and not split and not remove:
            p3 = self._snap_to_boundary(p3, s[parent], self.xyz[parent])
        self.xyz, self.face = self.project(p3, self.face[parent])
        self.ids = out_ids
        self.cells = None
        return splits, removals, err

    def relax(self, omega=1.0):
        """One Lloyd iteration, over-relaxed: each point moves ``omega`` times the way to
        its cell's centroid (cells along an open mesh's boundary: onto the boundary), then
        onto the surface. Returns the mean squared mass error, as :meth:`step` does."""
        s = self.compute_cells().stats
        w = s[:, K.S_WGT]
        ok = (s[:, K.S_MASS] > 0) & (w > 0)
        d = s[:, K.S_WX:K.S_WZ + 1] / np.where(ok, w, 1.0)[:, None]
        d[~ok] = 0.0
        p3 = self.xyz + omega * d
        if self.boundary is not None:
            p3 = self._snap_to_boundary(p3, s, self.xyz)
        err = float(np.mean((s[:, K.S_MASS] / self.target - 1.0) ** 2))
        self.history.append(len(s), 0, 0, err, 0.0, math.inf)
        self.counter += 1
        self.xyz, self.face = self.project(p3, self.face)
        self.cells = None
        return err

    # -- the loop -------------------------------------------------------------------------
    def run(self, callback=None) -> SurfaceResult:
        """LBG with a widening hysteresis until nothing changes, refine iterations at a narrow
        band (the count made exact with ``points``), then Lloyd relaxation."""
        p = self.params
        if len(self.xyz) == 0:
            self.init_random(p.initial_points)
        lbg_its = 0
        for k in range(p.max_iterations):
            lower, upper = p.hysteresis(k)
            n = len(self.xyz)
            s, r, _ = self.step(lower, upper)
            lbg_its += 1
            if callback is not None:
                callback(self)
            if s + r <= p.tolerance * n:
                break
        converged = self.compute_cells().mass / self.target
        exact = p.points if (p.points is not None and p.exact) else None
        for k in range(p.refine_iterations):
            last = k == p.refine_iterations - 1
            self.step(p.refine_lower, p.refine_upper, balance_to=exact if last else None,
                      fraction=p.refine_fraction)
            if callback is not None:
                callback(self)
        if exact is not None and len(self.xyz) != exact:
            self.step(0.0, math.inf, split=False, remove=False, balance_to=exact)
        for _ in range(p.relax_iterations):
            self.relax(p.relax_step)
            if callback is not None:
                callback(self)
            if callback is not None:
                callback(self)
        cells = self.compute_cells()
        return SurfaceResult(self.xyz.copy(), self.ids.copy(), self.face.copy(), cells, self.target,
                             self.history, lbg_its, converged)


def _face_components(mesh):
    """Connected component of each face (through shared edges)."""
    comp = np.empty(len(mesh.F), np.int64)
    K.face_components(mesh.face_adj, comp)
    return comp


def _boundary_edges(mesh):
    """(A, B, grid of their midpoints) of the mesh's boundary edges, or None for a closed mesh."""
    t, k = np.nonzero(mesh.face_adj < 0)
    if not len(t):
        return None
    A = mesh.V[mesh.F[t, k]]
    B = mesh.V[mesh.F[t, (k + 1) % 3]]
    return A, B, Grid(0.5 * (A + B), 2.0 * float(np.linalg.norm(B - A, axis=1).mean()))


def _closest_on_segments(P, A, B, tree, k=8):
    """Closest points on the segments AB (among the k with nearest midpoints)."""
    k = min(k, len(A))
    _, idx = tree.query(P, k)
    a, b = A[idx], B[idx]
    ab = b - a
    t = np.einsum("nkj,nkj->nk", P[:, None, :] - a, ab) / np.maximum(np.einsum("nkj,nkj->nk", ab, ab), 1e-300)
    q = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    d = np.einsum("nkj,nkj->nk", q - P[:, None, :], q - P[:, None, :])
    return q[np.arange(len(P)), np.argmin(d, axis=1)]


def _without_self(nbr, which):
    """Drop each row's own index (or, where coincident points hid it, the last column)."""
    me = nbr == which[:, None]
    drop = me & (np.cumsum(me, axis=1) == 1)
    missing = ~drop.any(axis=1)
    drop[missing, -1] = True
    return np.ascontiguousarray(nbr[~drop].reshape(len(which), nbr.shape[1] - 1), dtype=np.int64)


def _frame(n):
    """Orthonormal tangent vectors (e1, e2) of unit normals n (N, 3)."""
    a = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = np.cross(n, a)
    e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-300)
    return e1, np.cross(n, e1)
