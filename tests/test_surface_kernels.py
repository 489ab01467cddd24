"""Restricted Voronoi cells and closest points against brute-force references."""
import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("trimesh")

from lbganim.surface import kernels as K  # noqa: E402
from lbganim.surface import mesh as M  # noqa: E402
from lbganim.surface.params import SurfaceParams  # noqa: E402
from lbganim.surface.remesh import restricted_delaunay  # noqa: E402
from lbganim.surface.sampler import SurfaceSampler  # noqa: E402


def plane(n=12, size=1.0):
    """An n x n grid of squares over [0, size]^2 at z = 0, two triangles each."""
    g = np.linspace(0.0, size, n + 1)
    xx, yy = np.meshgrid(g, g)
    V = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return M.build(V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([b, d, c])]))


def cells_of(mesh, pts, rho=None):
    st = SurfaceSampler(mesh, np.ones(len(mesh.V)) if rho is None else rho)
    st.set_points(pts)
    return st, st.compute_cells()


def bruteforce_cells(mesh, seeds, rho, sub=40):
    """Area, mass and mass centroid of each seed's restricted cell from sub^2/2 barycentric
    samples per triangle, each labelled with its nearest seed."""
    i, j = np.meshgrid(np.arange(sub), np.arange(sub), indexing="ij")
    up, down = i + j <= sub - 1, i + j <= sub - 2
    # the centroids of the sub^2 equal sub-triangles (upward and downward)
    u = np.r_[i[up] + 1.0 / 3.0, i[down] + 2.0 / 3.0] / sub
    v = np.r_[j[up] + 1.0 / 3.0, j[down] + 2.0 / 3.0] / sub
    V, F = mesh.V, mesh.F
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    P = a[:, None] + u[None, :, None] * (b - a)[:, None] + v[None, :, None] * (c - a)[:, None]
    r0, r1, r2 = rho[F[:, 0]][:, None], rho[F[:, 1]][:, None], rho[F[:, 2]][:, None]
    r = (r0 + u * (r1 - r0) + v * (r2 - r0)).ravel()
    w = np.repeat(mesh.face_areas() / len(u), len(u))
    P = P.reshape(-1, 3)
    # nearest seed, in blocks of samples (the same labels; the whole at once is a 0.5 GB temporary)
    lab = np.concatenate([np.argmin(((P[k:k + 16384, None, :] - seeds[None]) ** 2).sum(-1), axis=1)
                          for k in range(0, len(P), 16384)])
    n = len(seeds)
    area = np.bincount(lab, w, n)
    mass = np.bincount(lab, w * r, n)
    mx = np.stack([np.bincount(lab, w * r * P[:, k], n) for k in range(3)], axis=1)
    return area, mass, mx / mass[:, None]


def surface_points(mesh, n, rng):
    st = SurfaceSampler(mesh, np.ones(len(mesh.V)), SurfaceParams(seed=int(rng.integers(1000))))
    st.init_random(n)
    return st.xyz


def test_cells_match_bruteforce_on_a_sphere(rng):
    mesh = M.icosphere(2)
    rho = 0.5 + rng.random(len(mesh.V))
    # centroids weight rho^2 by default; the reference weights rho
    st = SurfaceSampler(mesh, rho, SurfaceParams(centroid_exponent=1.0))
    st.set_points(surface_points(mesh, 40, rng))
    c = st.compute_cells()
    area, mass, cen = bruteforce_cells(mesh, st.xyz, rho)
    # the sampling converges as 1/sub^2: 2e-3 of a mean cell at sub=40 (1e-2 at sub=20)
    tol = 2e-3 * mesh.area() / 40
    np.testing.assert_allclose(c.area, area, rtol=0, atol=tol)
    np.testing.assert_allclose(c.mass, mass, rtol=0, atol=tol)
    got = st.xyz + c.stats[:, K.S_WX:K.S_WZ + 1] / c.stats[:, [K.S_WGT]]
    assert np.abs(got - cen).max() < 2e-3


def test_coincident_points_share_nothing(rng):
    mesh = M.icosphere(2)
    pts = surface_points(mesh, 30, rng)
    pts = np.vstack([pts, pts[:3]])
    st, c = cells_of(mesh, pts)
    assert np.all(c.area[30:] == 0) and np.all(c.area[:30] > 0)
    assert c.area.sum() == pytest.approx(mesh.area(), rel=1e-9)


def test_cell_integrals_add_up_to_the_surface(rng):
    mesh = M.torus(32, 16)
    rho = 0.2 + rng.random(len(mesh.V))
    st, c = cells_of(mesh, mesh.V[rng.choice(len(mesh.V), 120, replace=False)], rho)
    assert c.area.sum() == pytest.approx(mesh.area(), rel=1e-9)
    # rho is linear on each face: its integral is area times the corner mean
    exact = float((mesh.face_areas() * rho[mesh.F].mean(1)).sum())
    assert c.mass.sum() == pytest.approx(exact, rel=1e-9)


def test_cells_do_not_depend_on_the_work_split(rng):
    from scipy.spatial import cKDTree

    mesh = M.icosphere(3)
    st, c = cells_of(mesh, surface_points(mesh, 200, rng))
    n = len(st.xyz)
    _, nbr = cKDTree(st.xyz).query(st.xyz, k=25)
    nbr = np.ascontiguousarray(nbr[:, 1:])
    runs = []
    for chunks in (1, 7):
        out = (np.zeros_like(c.stats), np.zeros_like(c.triples), c.faces.copy(), np.zeros_like(c.n_triples))
        K.rvd(st.xyz, nbr, mesh.V, mesh.F, mesh.face_adj, st.rho, st.wgt,
              np.arange(n, dtype=np.int64), chunks, *out)
        runs.append(out)
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)
    # cells the security radius closed within 24 neighbours equal those with more
    done = runs[0][0][:, K.S_OPEN] == 0
    assert done.mean() > 0.8
    np.testing.assert_allclose(runs[0][0][done, K.S_AREA], c.area[done], rtol=1e-12)


def test_dual_of_planar_cells_is_the_delaunay_triangulation(rng):
    from scipy.spatial import Delaunay

    mesh = plane(10)
    pts = np.column_stack([0.05 + 0.9 * rng.random((60, 2)), np.zeros(60)])
    st, c = cells_of(mesh, pts)
    T = restricted_delaunay(st.xyz, c, mesh)
    got = {tuple(sorted(t)) for t in T}
    tri = Delaunay(st.xyz[:, :2]).simplices
    # restricted to the square, only Delaunay triangles whose circumcentre lies inside remain
    A, B, C = (st.xyz[tri[:, k], :2] for k in range(3))
    d = 2 * (A[:, 0] * (B[:, 1] - C[:, 1]) + B[:, 0] * (C[:, 1] - A[:, 1]) + C[:, 0] * (A[:, 1] - B[:, 1]))
    a2, b2, c2 = (np.sum(X * X, 1) for X in (A, B, C))
    ux = (a2 * (B[:, 1] - C[:, 1]) + b2 * (C[:, 1] - A[:, 1]) + c2 * (A[:, 1] - B[:, 1])) / d
    uy = (a2 * (C[:, 0] - B[:, 0]) + b2 * (A[:, 0] - C[:, 0]) + c2 * (B[:, 0] - A[:, 0])) / d
    inside = (ux > 0) & (ux < 1) & (uy > 0) & (uy < 1)
    want = {tuple(sorted(t)) for t in tri[inside]}
    assert got == want
    # counter-clockwise seen from +z, like the input
    n = np.cross(st.xyz[T[:, 1]] - st.xyz[T[:, 0]], st.xyz[T[:, 2]] - st.xyz[T[:, 0]])
    assert np.all(n[:, 2] > 0)


def test_closest_points_match_all_faces(rng):
    mesh = M.icosphere(2)
    P = rng.normal(size=(300, 3))
    P *= (0.7 + 0.6 * rng.random((300, 1))) / np.linalg.norm(P, axis=1, keepdims=True)
    st = SurfaceSampler(mesh, np.ones(len(mesh.V)))
    q, face = st.project(P)
    # brute force: every face, densely sampled, is at least as far as the found point
    d = np.linalg.norm(q - P, axis=1)
    allfaces = np.tile(np.arange(len(mesh.F)), (len(P), 1))
    out = np.empty_like(P)
    f2 = np.empty(len(P), np.int64)
    d2 = np.empty(len(P))
    cand = mesh.F[allfaces[:, ::1]].reshape(len(P), -1)
    K.closest_points(P, np.ascontiguousarray(cand), mesh.V, mesh.F, mesh.vf_start, mesh.vf_face, out, f2, d2)
    np.testing.assert_allclose(d, np.sqrt(d2), atol=1e-12)
    # the found point lies on its face
    a, b, c = (mesh.V[mesh.F[face, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    assert np.abs(np.einsum("ij,ij->i", q - a, n)).max() < 1e-9


def test_delaunay_flip_replaces_a_flat_pair():
    from lbganim.surface.remesh import delaunay_flips

    V = np.array([[0, 0, 0], [2, 0, 0], [1, 0.2, 0], [1, -0.2, 0]], float)
    F = np.array([[0, 1, 2], [1, 0, 3]])  # both 157-degree angles face the shared edge
    F2 = delaunay_flips(V, F)
    assert {tuple(sorted(t)) for t in F2} == {(0, 2, 3), (1, 2, 3)}
    n = np.cross(V[F2[:, 1]] - V[F2[:, 0]], V[F2[:, 2]] - V[F2[:, 0]])
    assert np.all(n[:, 2] > 0)
    # a crease is left alone: the same pair folded by 90 degrees
    V[3] = [1, 0, -0.2]
    np.testing.assert_array_equal(delaunay_flips(V, F), F)


def test_smooth_obtuse_opens_a_squeezed_vertex():
    from lbganim.surface.remesh import smooth_obtuse

    t = np.arange(6) * np.pi / 3
    ring = np.column_stack([np.cos(t), np.sin(t), np.zeros(6)])
    V = np.vstack([[0.0, 0.8, 0.0], ring])  # the centre pushed towards the top edges
    F = np.array([[0, 1 + k, 1 + (k + 1) % 6] for k in range(6)])
    flat = lambda P, rows: P * [1, 1, 0]  # noqa: E731  (projection onto the plane z = 0)
    V2 = smooth_obtuse(V, F, flat)
    np.testing.assert_allclose(V2[0], 0.0, atol=1e-12)  # the one-ring mean
    np.testing.assert_array_equal(V2[1:], V[1:])  # boundary vertices stay


def test_walk_projection_matches_the_search(rng):
    mesh = M.icosphere(4)
    st = SurfaceSampler(mesh, np.ones(len(mesh.V)))
    st.init_random(300)
    # moves of up to about a cell (0.2 of the radius)
    P = st.xyz + 0.07 * rng.normal(size=st.xyz.shape)
    q_walk, f_walk = st.project(P, st.face)
    q_search, _ = st.project(P)
    d_walk = np.linalg.norm(q_walk - P, axis=1)
    d_search = np.linalg.norm(q_search - P, axis=1)
    # outside a convex surface the distance has one local minimum: the walk finds it
    out = np.linalg.norm(P, axis=1) > 1.0
    np.testing.assert_allclose(d_walk[out], d_search[out], rtol=0, atol=1e-12)
    # inside, each face under the point is a local minimum: the walk stops at one of
    # nearly the same distance (the faces are 0.06 of the radius wide)
    assert np.all(d_walk <= d_search + 1e-3)
    np.testing.assert_allclose(np.linalg.norm(q_walk, axis=1), 1.0, atol=0.01)  # on the sphere
    # each answer lies on its face
    a, b, c = (mesh.V[mesh.F[f_walk, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    np.testing.assert_allclose(np.einsum("ij,ij->i", q_walk - a, n), 0.0, atol=1e-12)


def test_walk_projection_falls_back_when_its_steps_run_out(rng, monkeypatch):
    import lbganim.surface.sampler as S

    mesh = M.icosphere(4)
    st = SurfaceSampler(mesh, np.ones(len(mesh.V)))
    P = np.array([[0.0, 0.0, 1.2], [0.0, 0.0, -1.2]])
    monkeypatch.setattr(S, "WALK_STEPS", 1)
    q, _ = st.project(P, np.zeros(2, np.int64))  # face 0 is far from both
    np.testing.assert_allclose(q, [[0, 0, 1], [0, 0, -1]], atol=0.01)


def test_grid_neighbours_match_bruteforce(rng):
    from lbganim.surface.grid import Grid

    P = rng.random((400, 3)) * [1.0, 1.0, 0.05]  # a thin slab, like points on a surface
    P[10] = P[11]  # coincident points
    Q = np.vstack([P[:50], rng.normal(size=(30, 3))])  # some queries far outside the points
    for h, k in ((0.05, 13), (0.3, 1), (0.02, 49)):
        d2, idx = Grid(P, h).query(Q, k)
        D = ((Q[:, None] - P[None]) ** 2).sum(-1)
        np.testing.assert_allclose(d2, np.sort(D, axis=1)[:, :k], rtol=1e-12)
        np.testing.assert_allclose(np.take_along_axis(D, idx, 1), d2, rtol=1e-12)
    d2, idx = Grid(P[:3], 0.1).query(Q[:2], 5)  # fewer points than asked for
    assert (idx[:, 3:] == -1).all() and np.isinf(d2[:, 3:]).all()
    assert sorted(idx[0, :3]) == [0, 1, 2]


def test_face_components_label_separate_parts():
    a, b = M.icosphere(1), M.icosphere(2)
    m = M.build(np.vstack([a.V, b.V + 3.0]), np.vstack([a.F, b.F + len(a.V)]))
    comp = np.empty(len(m.F), np.int64)
    assert K.face_components(m.face_adj, comp) == 2
    np.testing.assert_array_equal(comp, np.r_[np.zeros(len(a.F)), np.ones(len(b.F))])
