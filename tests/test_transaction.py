"""A run's outputs as one transaction (lbganim.io.transaction): after any end of a run every
output is as it was or entirely from this run, and its config says what is there."""
from __future__ import annotations

import errno
import os
import signal
import tomllib
from pathlib import Path

import pytest

from helpers import one_line, ramp_frames, write_png
from helpers import ramp as grey
from helpers import run_cli as run
from lbganim.cli import main
from lbganim.io import transaction as T

FAST = ["--size", "4", "-q"]


@pytest.fixture
def png(tmp_path):
    p = tmp_path / "in.png"
    write_png(p, grey())
    return p


@pytest.fixture
def frames(tmp_path):
    return ramp_frames(tmp_path / "src")


def snapshot(*paths):
    return {str(p): (p.read_bytes() if p.exists() else None) for p in paths}


def no_part_files(d):
    left = [str(p) for p in d.rglob("*") if ".part" in p.name or ".probe" in p.name]
    assert not left, left


# -- single files: committed together --------------------------------------------------------

def image_outputs(d):
    return [d / "r.png", d / "r.svg", d / "r.npz", d / "r.config.toml"]


class Boom(BaseException):
    pass


@pytest.mark.parametrize("stop_at", range(5))  # every write of the run: 3 outputs, the config
def test_interrupted_image_rerender_leaves_the_old_run_whole(capsys, png, tmp_path, monkeypatch, stop_at):
    out = tmp_path / "o"
    argv = ["image", png, "-o", out / "r.png", "-o", out / "r.svg", "-o", out / "r.npz", *FAST]
    assert run(capsys, *argv)[0] == 0
    old = snapshot(*image_outputs(out))
    assert run(capsys, *argv, "--seed", "3")[0] == 0
    new = snapshot(*image_outputs(out))
    assert all(old[k] != new[k] for k in old)  # a different render, file by file
    for k, v in old.items():
        Path(k).write_bytes(v)
    real = T.Transaction.stage
    count = []

    def stage(self, path, tmp):
        count.append(path)
        if len(count) > stop_at:
            raise Boom  # a stop anywhere among the writes (after the last one: at the commit)
        real(self, path, tmp)

    monkeypatch.setattr(T.Transaction, "stage", stage)
    if stop_at < 4:
        with pytest.raises(Boom):
            main([str(a) for a in argv + ["--seed", "3"]])
        assert snapshot(*image_outputs(out)) == old
    else:
        assert run(capsys, *argv, "--seed", "3")[0] == 0
        assert snapshot(*image_outputs(out)) == new
    no_part_files(tmp_path)


def test_a_signal_during_the_commit_waits_for_its_end(capsys, png, tmp_path, monkeypatch):
    """SIGINT between two renames: all renames happen, then the stop (exit 130)."""
    out = tmp_path / "o"
    argv = ["image", png, "-o", out / "r.png", "-o", out / "r.svg", *FAST]
    assert run(capsys, *argv)[0] == 0
    real = os.replace
    calls = []

    def replace(a, b):
        calls.append(b)
        if len(calls) == 1:
            signal.raise_signal(signal.SIGINT)
        real(a, b)

    monkeypatch.setattr(T.os, "replace", replace)
    rc, err = run(capsys, *argv, "--seed", "5")
    assert rc == 128 + signal.SIGINT
    assert len(calls) == 3  # both outputs and the config, after the signal
    cfg = tomllib.loads((out / "r.config.toml").read_text())
    assert cfg["stipple"]["seed"] == 5
    no_part_files(tmp_path)


def test_signals_held_raises_after_the_block():
    got = []
    with pytest.raises(KeyboardInterrupt):
        with T.signals_held():
            signal.raise_signal(signal.SIGINT)
            got.append("after the signal")
    assert got == ["after the signal"]


def test_stopped_surface_leaves_nothing_half(capsys, tmp_path, monkeypatch):
    pytest.importorskip("trimesh")
    from lbganim.surface import mesh as M

    hf = tmp_path / "h.png"
    write_png(hf, grey(24, 24))
    out = tmp_path / "o"

    def fail(path, V, F):
        raise Boom

    monkeypatch.setattr(M, "write_mesh", fail)
    with pytest.raises(Boom):
        main(["surface", "--height-field", str(hf), "--height", "4", "-o", str(out / "m.npz"),
              "-o", str(out / "m.ply"), "-o", str(out / "m.png"), "-q", "--points", "40"])
    assert not out.exists() or not [p for p in out.iterdir()]


# -- errors before any work ------------------------------------------------------------------

def test_colliding_image_outputs_refused(capsys, png, tmp_path):
    rc, err = run(capsys, "image", png, "-o", tmp_path / "r.png", "-o", f"{tmp_path}/./r.png", *FAST)
    assert rc == 2
    one_line(err, "would both write")
    assert not (tmp_path / "r.png").exists()


def test_folder_name_is_not_a_file(capsys, png, tmp_path):
    rc, err = run(capsys, "image", png, "-o", f"{tmp_path}/x.npz/", *FAST)
    assert rc == 2
    one_line(err, "names a folder")
    assert not (tmp_path / "x.npz").exists()


def test_unwritable_output_found_before_any_work(capsys, png, tmp_path, monkeypatch):
    """A path under a regular file (root writes through modes, not through that), a folder
    whose file system refuses new files (mkstemp raising EROFS), /proc: refused first."""
    from lbganim import stipple

    def no_work(*a, **k):
        raise AssertionError("the stippler ran")

    monkeypatch.setattr(stipple.Stippler, "run", no_work)
    afile = tmp_path / "afile"
    afile.write_text("x")
    for bad in (afile / "r.png", "/proc/lbganim-test.png"):
        rc, err = run(capsys, "image", png, "-o", tmp_path / "ok.png", "-o", bad, *FAST)
        assert rc == 2
        one_line(err, str(bad))
    ro = tmp_path / "ro"
    ro.mkdir()
    import tempfile

    real = tempfile.mkstemp

    def mkstemp(*a, dir=None, **k):
        if dir is not None and os.path.realpath(dir) == os.path.realpath(ro):
            raise OSError(errno.EROFS, "Read-only file system")
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    rc, err = run(capsys, "image", png, "-o", tmp_path / "ok.png", "-o", ro / "r.svg", *FAST)
    assert rc == 2
    one_line(err, "Read-only file system", str(ro / "r.svg"))
    assert not (tmp_path / "ok.png").exists()


@pytest.mark.parametrize("n", [200, 225, 240, 251])
def test_every_accepted_name_length_works(capsys, png, tmp_path, n):
    name = "a" * n + ".png"  # up to 255 bytes
    rc, err = run(capsys, "image", png, "-o", tmp_path / name, "--no-config-file", *FAST)
    assert rc == 0, err
    assert (tmp_path / name).exists()
    no_part_files(tmp_path)


def test_too_long_names_refused(capsys, png, tmp_path):
    rc, err = run(capsys, "image", png, "-o", tmp_path / ("a" * 252 + ".png"), *FAST)
    assert rc == 2
    one_line(err, "bytes long")
    rc, err = run(capsys, "image", png, "-o", tmp_path / ("a" * 250 + ".png"), *FAST)
    assert rc == 2  # its NAME.config.toml would not fit
    one_line(err, "--no-config-file")


def test_full_disk_names_the_users_path(capsys, png, tmp_path, monkeypatch):
    from lbganim.io import points

    def full(path, data):
        from lbganim.io.atomic import atomic_path

        with atomic_path(path) as tmp:
            tmp.write_bytes(data[:10])
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp))

    monkeypatch.setattr(points, "write_bytes", full)
    out = tmp_path / "o"
    rc, err = run(capsys, "image", png, "-o", out / "a.png", "-o", out / "a.npz", *FAST)
    assert rc == 2
    one_line(err, "No space left on device", str(out / "a.npz"))
    assert ".part" not in err
    assert not (out / "a.png").exists()  # the PNG written first is not committed alone
    no_part_files(tmp_path)


# -- animations: single files at the end, folders of frames claimed --------------------------

@pytest.mark.parametrize("stop_at", [0, 2, 3, "close", "config"])
def test_stopped_video_keeps_the_old_video_and_config(capsys, frames, tmp_path, monkeypatch, stop_at):
    """A stop at a frame, while the video is finished, or while the config is written: the
    video and its config stay the old run's; the replaced sequence holds only new frames."""
    out = tmp_path / "o"
    argv = ["video", frames, "-o", out / "k.mp4", "-o", f"{out}/seq/%04d.png", *FAST]
    assert run(capsys, *argv)[0] == 0
    old = snapshot(out / "k.mp4", out / "k.config.toml")
    from lbganim.io import atomic
    from lbganim.video import pipeline

    if stop_at == "close":
        monkeypatch.setattr(pipeline.FrameWriter, "close", lambda self: (_ for _ in ()).throw(Boom))
    elif stop_at == "config":
        real_write = atomic.write_text
        monkeypatch.setattr(pipeline, "write_text", lambda p, t: (_ for _ in ()).throw(Boom)
                            if str(p).endswith("k.config.toml") else real_write(p, t))
    else:
        real = pipeline._FrameLoop.frame

        def frame(self, n, *a):
            if n == stop_at:
                raise Boom
            return real(self, n, *a)

        monkeypatch.setattr(pipeline._FrameLoop, "frame", frame)
    with pytest.raises(Boom):
        main([str(a) for a in argv + ["--seed", "3", "--replace"]])
    assert snapshot(out / "k.mp4", out / "k.config.toml") == old
    # the sequence was replaced: the old frames went first, the new finished ones stay,
    # marked unfinished
    n = 4 if isinstance(stop_at, str) else stop_at
    assert sorted(p.name for p in (out / "seq").iterdir() if not p.name.startswith(".")) == \
        [f"{k:04d}.png" for k in range(n)]
    assert T.read_marker(out / "seq")["finished"] is False
    no_part_files(tmp_path)


def test_stopped_new_video_leaves_no_config(capsys, frames, tmp_path, monkeypatch):
    from lbganim.video import pipeline

    real = pipeline._FrameLoop.frame
    monkeypatch.setattr(pipeline._FrameLoop, "frame",
                        lambda self, n, *a: (_ for _ in ()).throw(Boom) if n == 1 else real(self, n, *a))
    with pytest.raises(Boom):
        main(["video", str(frames), "-o", str(tmp_path / "k.mp4"), *FAST])
    with pytest.raises(Boom):
        main(["mandelbrot", "-o", str(tmp_path / "z.mp4"), "--frames", "3", "-q"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["src"]


def test_sequence_of_another_run_refused_then_replaced(capsys, frames, tmp_path):
    seq = tmp_path / "seq"
    argv = ["video", frames, "-o", f"{seq}/%04d.png", *FAST]
    assert run(capsys, *argv)[0] == 0
    assert T.read_marker(seq)["finished"] is True
    before = snapshot(*sorted(seq.glob("*.png")))
    rc, err = run(capsys, *argv, "--seed", "3")
    assert rc == 2
    one_line(err, "another render's frames", "--replace")
    assert snapshot(*sorted(seq.glob("*.png"))) == before
    (seq / "9999.png").write_bytes(b"an old frame beyond this render")
    rc, err = run(capsys, *argv, "--seed", "3", "--replace")
    assert rc == 0, err
    assert sorted(p.name for p in seq.glob("*.png")) == [f"{k:04d}.png" for k in range(4)]


def test_points_dir_with_foreign_files_refused(capsys, frames, tmp_path):
    pdir = tmp_path / "mine"
    pdir.mkdir()
    mine = pdir / "frame_000001.npz"
    mine.write_bytes(b"the user's own file")
    (pdir / "notes.txt").write_text("kept")
    rc, err = run(capsys, "video", frames, "--points-dir", pdir, *FAST)
    assert rc == 2
    one_line(err, "no render of lbganim marked", "--replace")
    assert mine.read_bytes() == b"the user's own file"
    rc, err = run(capsys, "video", frames, "--points-dir", pdir, "--replace", *FAST)
    assert rc == 0, err
    assert (pdir / "notes.txt").read_text() == "kept"  # only the names it writes go
    assert sorted(p.name for p in pdir.glob("frame_*.npz")) == [f"frame_{k:06d}.npz" for k in range(4)]


def test_unfinished_render_says_resume(capsys, frames, tmp_path, monkeypatch):
    from lbganim.video import pipeline

    pdir = tmp_path / "p"
    real = pipeline._FrameLoop.frame
    with monkeypatch.context() as m:
        m.setattr(pipeline._FrameLoop, "frame",
                  lambda self, n, *a: (_ for _ in ()).throw(Boom) if n == 2 else real(self, n, *a))
        with pytest.raises(Boom):
            main(["video", str(frames), "--points-dir", str(pdir), *FAST])
    assert T.read_marker(pdir)["finished"] is False
    rc, err = run(capsys, "video", frames, "--points-dir", pdir, *FAST)
    assert rc == 2
    one_line(err, "unfinished", "--resume")
    rc, err = run(capsys, "video", frames, "--points-dir", pdir, "--resume", *FAST)
    assert rc == 0, err
    assert T.read_marker(pdir)["finished"] is True


@pytest.mark.parametrize("outs", [
    ["-o", "{d}/y/", "--density-out", "{d}/y/"],
    ["-o", "{d}/a/%d.png", "-o", "{d}/a/{{frame:02d}}.png"],
    ["-o", "{d}/a/%04d.png", "--density-out", "{d}/a/{{frame:04d}}.png"],
    ["-o", "{d}/v.mp4", "-o", "{d}/./v.mp4"],
])
def test_colliding_animation_outputs_refused_before_any_work(capsys, tmp_path, outs):
    argv = [o.format(d=tmp_path) for o in outs]
    rc, err = run(capsys, "mandelbrot", *argv, "--frames", "12", "-q")
    assert rc == 2
    one_line(err, "would both write")
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == []


def test_sequence_under_a_file_refused(capsys, frames, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    rc, err = run(capsys, "video", frames, "-o", tmp_path / "v.mp4", "-o", f"{afile}/%04d.png", *FAST)
    assert rc == 2
    one_line(err, "not a directory")
    assert not (tmp_path / "v.mp4").exists()


def test_transaction_unit(tmp_path):
    """Staged writes appear at the end, the config last; an error removes them."""
    from lbganim.io.atomic import write_text

    a, b, cfg = tmp_path / "a.txt", tmp_path / "b.txt", tmp_path / "a.config.toml"
    a.write_text("old a")
    with T.Transaction([a, b], config=cfg):
        write_text(a, "new a")
        write_text(b, "new b")
        write_text(cfg, "config")
        assert a.read_text() == "old a" and not b.exists() and not cfg.exists()
    assert (a.read_text(), b.read_text(), cfg.read_text()) == ("new a", "new b", "config")
    with pytest.raises(ValueError):
        with T.Transaction([a, b]):
            write_text(a, "newer a")
            raise ValueError
    assert a.read_text() == "new a"
    no_part_files(tmp_path)


def test_sigterm_at_any_moment_never_mixes_an_image_rerender(capsys, tmp_path):
    """The real signal, at several moments of a re-render with three outputs: each time the
    outputs and the config are all the old run's or all the new one's."""
    import subprocess
    import sys
    import time

    src = tmp_path / "in.png"
    write_png(src, grey(160, 220))
    out = tmp_path / "o"
    outs = [out / "r.png", out / "r.svg", out / "r.npz"]
    argv = ["image", src, *sum((["-o", o] for o in outs), []), "--size", "2", "-q"]
    assert run(capsys, *argv)[0] == 0
    old = snapshot(*image_outputs(out))
    assert run(capsys, *argv, "--seed", "3")[0] == 0
    new = snapshot(*image_outputs(out))
    seen = set()
    for delay in (0.3, 1.0, 1.6, 2.2, 2.8, 3.5):
        for k, v in old.items():
            Path(k).write_bytes(v)
        proc = subprocess.Popen([sys.executable, "-m", "lbganim", *map(str, argv), "--seed", "3"],
                                stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        proc.send_signal(signal.SIGTERM)
        err = proc.communicate(timeout=120)[1]
        assert proc.returncode in (0, 143, -signal.SIGTERM), err  # -15: before its handlers
        now = snapshot(*image_outputs(out))
        assert now in (old, new), [k for k in now if now[k] not in (old[k], new[k])]
        seen.add("new" if now == new else "old")
        no_part_files(tmp_path)
    assert "old" in seen  # at least one stop came before the commit


def test_resume_refuses_a_sequence_of_other_parameters(capsys, frames, tmp_path):
    seq = tmp_path / "seq"
    assert run(capsys, "video", frames, "-o", f"{seq}/%04d.png", *FAST)[0] == 0
    before = snapshot(*sorted(seq.glob("*.png")))
    rc, err = run(capsys, "video", frames, "-o", f"{seq}/%04d.png", "--points-dir", tmp_path / "p",
                  "--resume", "--seed", "3", *FAST)
    assert rc == 2
    one_line(err, "other parameters")
    assert snapshot(*sorted(seq.glob("*.png"))) == before
