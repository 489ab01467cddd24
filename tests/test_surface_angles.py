"""The remesh's last pass: no angle under 20 degrees, no Q under 0.4, topology kept."""
import numpy as np
import pytest

pytest.importorskip("scipy")
trimesh = pytest.importorskip("trimesh")

from lbganim.surface import mesh as M  # noqa: E402
from lbganim.surface import pipeline as SP  # noqa: E402
from lbganim.surface.angles import lift_small_angles, scores  # noqa: E402
from lbganim.surface.params import SurfaceParams  # noqa: E402
from lbganim.surface.quality import table1, triangle_quality  # noqa: E402
from lbganim.surface.remesh import mesh_report  # noqa: E402

from naive import triangle_angles_bruteforce  # noqa: E402


def test_quality_angles_match_the_bruteforce(rng):
    V = rng.normal(size=(60, 3))
    F = rng.integers(0, 60, size=(200, 3))
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])]
    # and a sliver, a right triangle and an equilateral one, whose answers are known
    V = np.vstack([V, [[0, 0, 0], [1, 0, 0], [0.5, 1e-3, 0], [0, 1, 0], [0.5, np.sqrt(3) / 2, 0]]])
    n = len(V)
    F = np.vstack([F, [[n - 5, n - 4, n - 3], [n - 5, n - 4, n - 2], [n - 5, n - 4, n - 1]]])
    q, ang = triangle_quality(V, F)
    ang_ref, q_ref = triangle_angles_bruteforce(V, F)
    np.testing.assert_allclose(ang, ang_ref, atol=1e-6)
    np.testing.assert_allclose(q, q_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ang[-1], 60.0, atol=1e-9)
    np.testing.assert_allclose(sorted(ang[-2]), [45.0, 45.0, 90.0], atol=1e-9)
    assert q[-1] == pytest.approx(1.0)
    # the pass's score: min(smallest angle, 50 Q)
    np.testing.assert_allclose(scores(V, F), np.minimum(ang_ref.min(1), 50.0 * q_ref), atol=1e-6)
    row = table1(V, F)
    assert row["theta_min"] == pytest.approx(ang_ref.min(), abs=1e-6)
    assert row["Q_min"] == pytest.approx(q_ref.min(), rel=1e-9)


def test_a_squeezed_vertex_is_lifted_on_a_sphere():
    mesh = M.icosphere(3)
    V = mesh.V.copy()
    # one vertex pushed most of the way towards a neighbour: slivers around it
    v, w = mesh.F[0, 0], mesh.F[0, 1]
    V[v] = V[v] + 0.7 * (V[w] - V[v])
    V[v] /= np.linalg.norm(V[v])
    assert triangle_quality(V, mesh.F)[1].min() < 15.0

    def onto_sphere(P, v):
        return P / np.linalg.norm(P, axis=1)[:, None]

    V2, F2 = lift_small_angles(V, mesh.F, onto_sphere)
    q, ang = triangle_quality(V2, F2)
    assert ang.min() >= 20.0 and q.min() >= 0.4
    assert len(V2) == len(V)
    np.testing.assert_allclose(np.linalg.norm(V2, axis=1), 1.0, atol=1e-12)  # on the surface
    rep = mesh_report(F2, len(V2))
    assert rep == {"boundary_edges": 0, "nonmanifold_edges": 0, "euler": 2, "unused_points": 0}
    # consistently oriented outwards, like the input
    n = np.cross(V2[F2[:, 1]] - V2[F2[:, 0]], V2[F2[:, 2]] - V2[F2[:, 0]])
    assert np.all(np.einsum("ij,ij->i", n, V2[F2].mean(1)) > 0)


def capsule(count=48):
    c = trimesh.creation.capsule(height=4.0, radius=0.5, count=[count, count]).subdivide()
    V = c.vertices + np.random.default_rng(1).normal(0, 0.003, c.vertices.shape)
    return M.build(V, np.asarray(c.faces, np.int64))


def bump(n=96):
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    g = np.exp(-((xx - n / 2) ** 2 + (yy - n / 2) ** 2) / (2 * (n / 10) ** 2)) \
        + 0.5 * np.exp(-((xx - n / 4) ** 2 + (yy - n / 3) ** 2) / (2 * (n / 26) ** 2))
    return M.height_field(g, n / 3)


@pytest.mark.parametrize("make, points", [(capsule, 1000), (capsule, 2000), (bump, 1500)],
                         ids=["capsule-1000", "capsule-2000", "height-field-1500"])
def test_remesh_has_no_angle_under_20_degrees(monkeypatch, make, points):
    mesh = make()
    p = SurfaceParams(points=points)
    out = SP.remesh(mesh, p)
    with monkeypatch.context() as m:  # the same remesh without the last pass
        m.setattr(SP, "lift_small_angles", lambda V, F, project, **k: (V, F))
        before = SP.remesh(mesh, p)
    b = table1(before.V, before.F)
    a = table1(out.V, out.F, mesh, samples=20_000)
    assert b["theta_min"] < 20.0  # these meshes provoke small angles
    assert a["theta_min"] >= 20.0 and a["Q_min"] >= 0.4
    assert len(out.V) == len(before.V) == points
    assert out.report == before.report  # closed (or with its boundary), manifold, same Euler number
    assert out.report["nonmanifold_edges"] == 0 and out.report["euler"] == mesh.euler()
    # the other columns stay ahead of the paper's bunny row
    assert a["theta_max"] < 129.24 and a["Q_avg"] > 0.799 and a["theta_min_avg"] > 43.93
    # lifting a sliver can push a neighbour from above 30 degrees to just under: a few
    assert a["pct_theta_lt_30"] <= b["pct_theta_lt_30"] + 0.25
    assert a["pct_valence_567"] >= min(95.1, b["pct_valence_567"])  # a boundary lowers both
    assert a["hausdorff_pct"] < 0.47
    # the moved vertices lie on the input
    from lbganim.surface.quality import distances_to
    assert distances_to(out.V, mesh, k=64).max() < 1e-9 * mesh.diagonal()
