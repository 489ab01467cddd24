"""LBG on surfaces: known answers on spheres, tori and height fields; remesh topology."""
import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("trimesh")

from lbganim.surface import density as D  # noqa: E402
from lbganim.surface import mesh as M  # noqa: E402
from lbganim.surface.params import SurfaceParams  # noqa: E402
from lbganim.surface.pipeline import remesh  # noqa: E402
from lbganim.surface.quality import table1, triangle_quality  # noqa: E402
from lbganim.surface.remesh import degenerate  # noqa: E402


@pytest.fixture(scope="module")
def sphere_run():
    mesh = M.icosphere(4, radius=2.0)
    return mesh, remesh(mesh, SurfaceParams(points=400, density="curvature"))


def test_sphere_curvature_is_one_over_radius():
    mesh = M.icosphere(4, radius=2.0)
    H = D.mean_curvature(mesh)
    # the icosphere's own irregularity bounds the accuracy of the discrete operator
    assert np.median(H) == pytest.approx(0.5, rel=0.02)
    rho = D.curvature_density(mesh)
    assert rho.max() / rho.min() < 1.2  # uniform within the mesh's irregularity


def test_sphere_remesh_is_regular_and_closed(sphere_run):
    mesh, out = sphere_run
    assert len(out.V) == 400  # --points is exact
    r = out.report
    assert r["boundary_edges"] == 0 and r["nonmanifold_edges"] == 0 and r["unused_points"] == 0
    assert r["euler"] == mesh.euler() == 2
    assert not degenerate(out.V, out.F).any()
    q = table1(out.V, out.F, mesh, samples=20_000)
    assert q["pct_valence_567"] >= 95.0
    assert q["Q_avg"] >= 0.85
    assert q["hausdorff_pct"] < 2.0
    # consistently oriented outwards, like the input
    n = np.cross(out.V[out.F[:, 1]] - out.V[out.F[:, 0]], out.V[out.F[:, 2]] - out.V[out.F[:, 0]])
    assert np.all(np.einsum("ij,ij->i", n, out.V[out.F].mean(1)) > 0)


def test_cell_areas_sum_to_the_surface_and_masses_sit_in_the_band(sphere_run):
    mesh, out = sphere_run
    res = out.points
    assert res.cells.area.sum() == pytest.approx(mesh.area(), rel=1e-9)
    p = SurfaceParams()
    lo, hi = p.hysteresis(res.lbg_iterations - 1)
    ratio = res.mass_ratio_converged
    # converged: no cell was outside the band (cells moved to their centroids after the
    # decision, so a few points of slack)
    assert np.mean((ratio > lo) & (ratio < hi)) > 0.97
    assert ratio.min() > lo - 0.1 and ratio.max() < hi + 0.1


def test_torus_keeps_its_topology():
    mesh = M.torus(64, 24)
    out = remesh(mesh, SurfaceParams(points=300, density="uniform"))
    assert out.report["euler"] == mesh.euler() == 0
    assert out.report["boundary_edges"] == 0 and out.report["nonmanifold_edges"] == 0
    assert not degenerate(out.V, out.F).any()
    q, _ = triangle_quality(out.V, out.F)
    assert q.mean() > 0.8


def gaussian_bump(n=96, height=30.0, sigma=10.0):
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    g = np.exp(-((xx - n / 2) ** 2 + (yy - n / 2) ** 2) / (2 * sigma ** 2))
    return M.height_field(g, height)


def test_height_field_points_follow_the_curvature():
    mesh = gaussian_bump()
    p = SurfaceParams(points=None, edge_length=4.0, relax_iterations=4, initial_points=16)
    out = remesh(mesh, p)
    rho = out.rho
    # regions: the bump's core, its rim, and the flat outside
    r = np.hypot(mesh.V[:, 0] - 48, mesh.V[:, 1] - 48)
    rp = np.hypot(out.V[:, 0] - 48, out.V[:, 1] - 48)
    area = mesh.vertex_areas()
    share_mass, share_pts, share_area = [], [], []
    for lo, hi in ((0, 8), (8, 24), (24, 1e9)):
        sel = (r >= lo) & (r < hi)
        share_mass.append((rho * area)[sel].sum() / (rho * area).sum())
        share_area.append(area[sel].sum() / area.sum())
        share_pts.append(np.mean((rp >= lo) & (rp < hi)))
    np.testing.assert_allclose(share_pts, share_mass, atol=0.04)
    # and not the area: the curved core and rim hold more points than their area share
    assert share_pts[0] > 2 * share_area[0] and share_pts[2] < share_area[2]
    assert out.report["nonmanifold_edges"] == 0
    assert out.report["euler"] == 1  # a disk


def test_same_seed_same_points():
    mesh = M.icosphere(3)
    a = remesh(mesh, SurfaceParams(points=120, density="uniform", seed=3, relax_iterations=3))
    b = remesh(mesh, SurfaceParams(points=120, density="uniform", seed=3, relax_iterations=3))
    np.testing.assert_array_equal(a.V, b.V)
    np.testing.assert_array_equal(a.F, b.F)


def test_repair_merges_duplicates_and_drops_degenerate_faces():
    mesh = M.icosphere(1)
    V = np.vstack([mesh.V, mesh.V[:2]])  # two duplicate vertices
    F = np.vstack([mesh.F, [[0, 0, 1]], [[0, 1, len(mesh.V)]], mesh.F[:1]])
    V2, F2, _, fixed = M.clean(V, F)
    assert len(V2) == len(mesh.V) and len(F2) == len(mesh.F)
    assert M.build(V2, F2).euler() == 2
    assert set(fixed) == {"merged duplicate vertices", "removed degenerate or duplicate triangles"}


def test_every_connected_part_gets_points():
    a, b = M.icosphere(2), M.icosphere(2, radius=0.3)
    V = np.vstack([a.V, b.V + [3.0, 0, 0]])
    F = np.vstack([a.F, b.F + len(a.V)])
    mesh = M.build(V, F)
    # one initial point: the small sphere would be missed without a point per part
    out = remesh(mesh, SurfaceParams(points=80, density="uniform", initial_points=1, relax_iterations=2))
    small = out.V[:, 0] > 2.0
    share = b.area() / (a.area() + b.area())
    assert abs(small.mean() - share) < 0.05
    assert out.report["euler"] == 4 and out.report["boundary_edges"] == 0


def test_height_field_keeps_its_corners():
    mesh = gaussian_bump()
    out = remesh(mesh, SurfaceParams(points=None, edge_length=6.0))
    corners = mesh.V[mesh.corners]
    assert len(corners) == 4 and set(corners[:, 0]) == {0.5, 95.5} and set(corners[:, 1]) == {0.5, 95.5}
    d = np.linalg.norm(out.V[None] - corners[:, None], axis=2).min(axis=1)
    np.testing.assert_array_equal(d, 0.0)  # a remesh vertex on each corner
    assert out.report["euler"] == 1
    cut = remesh(mesh, SurfaceParams(points=None, edge_length=6.0, pin_corners=False))
    assert np.linalg.norm(cut.V[None] - corners[:, None], axis=2).min(axis=1).min() > 0.1

    def plan_area(o):  # the remesh's area seen from above: the square's 95 x 95 if all covered
        a = o.V[o.F[:, 1], :2] - o.V[o.F[:, 0], :2]
        b = o.V[o.F[:, 2], :2] - o.V[o.F[:, 0], :2]
        return 0.5 * float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum())

    assert plan_area(out) == pytest.approx(95.0 ** 2, rel=2e-3)
    assert plan_area(out) > plan_area(cut) + 4 * 0.5  # four corner triangles of >= 0.5 px^2


def test_closed_surface_needs_four_points():
    from lbganim.errors import LbganimError

    mesh = M.icosphere(3)
    with pytest.raises(LbganimError, match="tetrahedron"):
        remesh(mesh, SurfaceParams(points=3))
    out = remesh(mesh, SurfaceParams(points=4, density="uniform"))
    assert len(out.V) == 4 and len(out.F) == 4
    assert out.report == {"boundary_edges": 0, "nonmanifold_edges": 0, "euler": 2, "unused_points": 0}
    # an open surface takes three: one triangle
    assert len(remesh(gaussian_bump(), SurfaceParams(points=3)).F) == 1


def test_ply_triangles_read_and_written_like_trimesh(tmp_path):
    import trimesh

    rng = np.random.default_rng(0)
    m = M.icosphere(2)
    t = trimesh.Trimesh(m.V.astype(np.float32).astype(float), m.F, process=False)
    for enc in ("ascii", "binary"):
        p = tmp_path / f"s_{enc}.ply"
        p.write_bytes(t.export(file_type="ply", encoding=enc))
        V, F = M.read_ply_triangles(p)
        np.testing.assert_array_equal(V, t.vertices)
        np.testing.assert_array_equal(F, t.faces)
    # extra vertex properties (a scan's confidence) are skipped
    lines = ["ply", "format ascii 1.0", "element vertex 3", "property float x", "property float y",
             "property float z", "property float confidence", "element face 1",
             "property list uchar int vertex_indices", "end_header",
             "0 0 0 0.5", "1 0 0 0.5", "0 1 0 0.5", "3 0 1 2"]
    (tmp_path / "c.ply").write_text("\n".join(lines) + "\n")
    V, F = M.read_ply_triangles(tmp_path / "c.ply")
    np.testing.assert_array_equal(F, [[0, 1, 2]])
    assert V.shape == (3, 3)
    # a quad: left to trimesh, which splits it
    (tmp_path / "q.ply").write_text("\n".join(lines[:-1]).replace("vertex 3", "vertex 4")
                                    + "\n1 1 0 0.5\n4 0 1 3 2\n")
    assert M.read_ply_triangles(tmp_path / "q.ply") is None
    assert len(M.read_mesh(tmp_path / "q.ply")[0].F) == 2
    # written: binary little-endian, what trimesh reads back
    V = rng.random((5, 3))
    F = np.array([[0, 1, 2], [2, 3, 4]])
    M.write_mesh(tmp_path / "w.ply", V, F)
    back = trimesh.load(tmp_path / "w.ply", process=False)
    np.testing.assert_allclose(back.vertices, V, rtol=1e-6)
    np.testing.assert_array_equal(back.faces, F)
