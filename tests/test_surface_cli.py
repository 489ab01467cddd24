"""``lbganim surface`` and ``lbganim meshq`` end to end, and their one-line errors."""
import os

import numpy as np
import pytest

pytest.importorskip("scipy")
trimesh = pytest.importorskip("trimesh")

from lbganim.cli import main  # noqa: E402
from lbganim.surface import mesh as M  # noqa: E402


def write_off(path, V, F):
    lines = ["OFF", f"{len(V)} {len(F)} 0"] + [f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in V]
    lines += [f"3 {a} {b} {c}" for a, b, c in F]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def sphere_off(tmp_path):
    m = M.icosphere(3)
    return write_off(tmp_path / "sphere.off", m.V, m.F)


def test_surface_writes_mesh_points_preview_and_config(tmp_path, sphere_off, capsys):
    out = tmp_path / "out" / "remesh.ply"
    rc = main(["surface", str(sphere_off), "-o", str(out), "-o", str(tmp_path / "p.npz"),
               "-o", str(tmp_path / "view.png"), "--points", "150", "--preview-size", "96"])
    assert rc == 0
    m = trimesh.load(out, process=False)
    assert len(m.vertices) == 150 and m.is_watertight and m.euler_number == 2
    d = np.load(tmp_path / "p.npz")
    np.testing.assert_allclose(d["xyz"], m.vertices, atol=1e-6)
    assert d["id"].dtype == np.int64 and len(np.unique(d["id"])) == 150
    assert np.abs(np.linalg.norm(d["xyz"], axis=1) - 1).max() < 0.02  # on the sphere
    import imageio.v3 as iio

    img = iio.imread(tmp_path / "view.png")
    assert img.shape == (96, 192, 3) and img.min() < 100  # something drawn on white
    cfg = (tmp_path / "out" / "remesh.config.toml").read_text()
    assert "points = 150" in cfg
    text = capsys.readouterr().out
    assert "150 points" in text and "Q_avg" in text
    # meshq reads it back and measures it against the input
    assert main(["meshq", str(out), "--reference", str(sphere_off), "--json", "--samples", "2000"]) == 0
    import json

    row = json.loads(capsys.readouterr().out)[str(out)]
    assert row["vertices"] == 150 and 0.8 < row["Q_avg"] <= 1.0 and row["hausdorff_pct"] < 3.0


def test_height_field_cli(tmp_path):
    import imageio.v3 as iio

    yy, xx = np.mgrid[0:48, 0:48] + 0.5
    g = np.exp(-((xx - 24) ** 2 + (yy - 24) ** 2) / 50.0)
    iio.imwrite(tmp_path / "h.png", (255 * g).astype(np.uint8))
    out = tmp_path / "h.obj"
    assert main(["surface", "--height-field", str(tmp_path / "h.png"), "--height", "12",
                 "--edge-length", "4", "-o", str(out), "-q"]) == 0
    m = trimesh.load(out, process=False)
    assert 50 < len(m.vertices) < 400
    assert m.bounds[1, 2] == pytest.approx(12.0 * 254 / 255, abs=1.0)


def bad(tmp_path, capsys, *args):
    rc = main(["surface", *args, "-o", str(tmp_path / "o.ply"), "-q"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and err.count("\n") == 1 and err.startswith("lbganim surface: error:")
    return err


def test_bad_inputs_get_one_line(tmp_path, capsys, sphere_off):
    (tmp_path / "junk.ply").write_bytes(b"ply\nformat nonsense\n\x00\x01")
    assert "cannot read mesh" in bad(tmp_path, capsys, str(tmp_path / "junk.ply"))
    assert "not found" in bad(tmp_path, capsys, str(tmp_path / "missing.off"))
    write_off(tmp_path / "nofaces.off", np.eye(3), np.zeros((0, 3), int))
    assert "no triangles" in bad(tmp_path, capsys, str(tmp_path / "nofaces.off"))
    # three triangles on one edge
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
    write_off(tmp_path / "fin.off", V, np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    assert "not manifold" in bad(tmp_path, capsys, str(tmp_path / "fin.off"))
    # only degenerate triangles: nothing left after the repair
    write_off(tmp_path / "flat.off", V, np.array([[0, 1, 1], [0, 0, 2]]))
    assert "triangles" in bad(tmp_path, capsys, str(tmp_path / "flat.off"))
    assert "surface.points" in bad(tmp_path, capsys, str(sphere_off), "--points", "0")
    assert "tetrahedron" in bad(tmp_path, capsys, str(sphere_off), "--points", "3")
    assert "not found" in bad(tmp_path, capsys, "--height-field", str(tmp_path / "nope.png"), "--height", "5")
    assert "--height" in bad(tmp_path, capsys, "--height-field", str(tmp_path / "junk.ply"))
    assert "mesh file" in bad(tmp_path, capsys)
    assert "unknown output type" in bad(tmp_path, capsys, str(sphere_off), "-o", str(tmp_path / "x.gif"))
    assert "not both" in bad(tmp_path, capsys, str(sphere_off), "--points", "10", "--edge-length", "0.1")


def test_meshq_bad_input(tmp_path, capsys):
    (tmp_path / "junk.stl").write_bytes(b"\x00" * 10)
    assert main(["meshq", str(tmp_path / "junk.stl")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lbganim meshq: error:") and err.count("\n") == 1


def test_density_file_follows_the_vertices(tmp_path):
    m = M.icosphere(3)
    # the file repeats vertex 0: the repair merges it, its value must follow
    V = np.vstack([m.V, m.V[:1]])
    F = m.F.copy()
    r, c = np.argwhere(F == 0)[0]
    F[r, c] = len(m.V)
    write_off(tmp_path / "s.off", V, F)
    vals = np.where(V[:, 2] > 0.5, 10.0, 1.0)
    np.save(tmp_path / "rho.npy", vals)
    assert main(["surface", str(tmp_path / "s.off"), "--density", str(tmp_path / "rho.npy"),
                 "--points", "200", "-o", str(tmp_path / "p.npz"), "-q"]) == 0
    z = np.load(tmp_path / "p.npz")["xyz"][:, 2]
    cap = m.vertex_areas()[m.V[:, 2] > 0.5].sum() / m.area()  # about 1/4 of the sphere
    mass = 10 * cap / (10 * cap + (1 - cap))
    assert abs(np.mean(z > 0.5) - mass) < 0.08 and np.mean(z > 0.5) > 2 * cap
    np.save(tmp_path / "short.npy", vals[:10])
    assert main(["surface", str(tmp_path / "s.off"), "--density", str(tmp_path / "short.npy"),
                 "-o", str(tmp_path / "q.npz"), "-q"]) == 2


def test_outputs_never_replace_inputs(tmp_path, capsys, sphere_off):
    """An output (or the parameters' sidecar) that resolves to a file the run reads is
    refused before any work, and that file is left as it was."""
    import cv2

    cv2.imwrite(str(tmp_path / "bump.png"), np.full((8, 8), 128, np.uint8))
    cfg = tmp_path / "old.config.toml"
    cfg.write_text("# my notes\n[surface]\npoints = 40\n")
    rho = tmp_path / "rho.npy"
    np.save(rho, np.ones(len(M.icosphere(3).V)))
    os.link(rho, tmp_path / "rho_link.npz")  # the density file under another name
    before = {p: p.read_bytes() for p in (sphere_off, tmp_path / "bump.png", cfg, rho)}
    for args in (
        [str(sphere_off), "-o", str(sphere_off)],
        [str(sphere_off), "-o", str(tmp_path / "x.ply"), "-o", str(tmp_path / "." / "sphere.off")],
        ["--height-field", str(tmp_path / "bump.png"), "--height", "4", "-o", str(tmp_path / "bump.png")],
        [str(sphere_off), "--config", str(cfg), "-o", str(tmp_path / "old.npz")],  # its sidecar
        [str(sphere_off), "--density", str(rho), "-o", str(tmp_path / "rho_link.npz")],
    ):
        rc = main(["surface", *args, "-q"])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and "would overwrite the input" in err and len(err.splitlines()) == 1, err
    assert {p: p.read_bytes() for p in before} == before
    assert not (tmp_path / "x.ply").exists() and not (tmp_path / "x.config.toml").exists()


def test_extreme_values_get_one_line(tmp_path, capsys, sphere_off):
    import cv2

    cv2.imwrite(str(tmp_path / "bump.png"), np.full((8, 8), 128, np.uint8))
    hf = ["--height-field", str(tmp_path / "bump.png")]
    # too few points for any triangle: one line, not a reduction over nothing
    assert "too few" in bad(tmp_path, capsys, str(sphere_off), "--points", "2")
    assert "too few" in bad(tmp_path, capsys, str(sphere_off), "--edge-length", "1e9")
    assert "--view" in bad(tmp_path, capsys, str(sphere_off), "--view", "nan", "0")
    assert "too steep" in bad(tmp_path, capsys, *hf, "--height", "inf")
    assert "too steep" in bad(tmp_path, capsys, *hf, "--height", "1e300")
    (tmp_path / "dir.off").mkdir()
    assert "is a directory" in bad(tmp_path, capsys, str(tmp_path / "dir.off"))
    assert "is a directory" in bad(tmp_path, capsys, str(sphere_off), "--density", str(tmp_path))
    np.save(tmp_path / "words.npy", np.array(["a", "b"]))
    assert "cannot read density file" in bad(tmp_path, capsys, str(sphere_off),
                                             "--density", str(tmp_path / "words.npy"))


def test_point_counts_are_bounded_by_the_input(tmp_path, capsys, sphere_off):
    """Counts far beyond the input's triangles are refused at once, not run for hours."""
    assert "1,280 input triangles" in bad(tmp_path, capsys, str(sphere_off), "--points", "5000000")
    assert "--initial-points" in bad(tmp_path, capsys, str(sphere_off), "--initial-points", "20000")
    assert "use a longer edge" in bad(tmp_path, capsys, str(sphere_off), "--edge-length", "0.001")
    assert main(["meshq", str(sphere_off), "--reference", str(sphere_off), "--samples", str(10**12)]) == 2
    assert "--samples must be in" in capsys.readouterr().err
