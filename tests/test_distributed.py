"""Shot-parallel rendering on Dask (lbganim.video.distributed) through ``lbganim video``.

The inputs are tiny H.264 clips generated here, each shot an unrelated moving texture (hard
cuts). Every parallel render is compared with a sequential render of the same input: the points
files (every array, bit for bit), the PNG and SVG frames (byte for byte) and the MP4 (frame
count, and each decoded frame is the picture of its own points file). Clusters are real: a
LocalCluster started by ``--workers``, and ``dask scheduler`` / ``dask worker`` processes on
127.0.0.1 with ephemeral ports, stopped at the end.
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest

from lbganim.cli import main
from lbganim.io.points import load_points
from lbganim.render import raster

from helpers import read_video, texture

W, H, FPS = 64, 48, 12
SHOTS_A = (5, 4, 6, 5)  # three hard cuts
SHOTS_B = (3, 4)
LONG = 36  # frames per shot of the clip whose worker is killed mid-shot
FAST = ["--size", "3", "-q"]


def write_clip(path, lengths, w=W, h=H, seed=1):
    """An H.264 clip: shot s shows texture seed+s moving by (1.2, 0.5) px per frame."""
    gx, gy = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    gen = imageio_ffmpeg.write_frames(str(path), (w, h), fps=FPS, codec="libx264", quality=None,
                                      macro_block_size=1, output_params=["-crf", "10", "-preset", "ultrafast"],
                                      ffmpeg_log_level="error")
    gen.send(None)
    for s, n in enumerate(lengths):
        for t in range(n):
            g = (texture(gx - 1.2 * t, gy - 0.5 * t, seed + s) * 255 + 0.5).astype(np.uint8)
            gen.send(np.ascontiguousarray(np.repeat(g[:, :, None], 3, axis=2)))
    gen.close()
    return path


def outputs(d: Path, name="{name}"):
    return ["-o", f"{d}/{name}.mp4", "-o", f"{d}/{name}_png/%06d.png", "-o", f"{d}/{name}_svg/%06d.svg",
            "-o", f"{d}/{name}.gif"]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    return write_clip(d / "a.mp4", SHOTS_A), write_clip(d / "b.mp4", SHOTS_B, seed=7)


@pytest.fixture(scope="module")
def reference(inputs, tmp_path_factory):
    """Sequential renders of each input: folder with NAME.mp4, NAME_png/, NAME_svg/, pts/NAME/."""
    d = tmp_path_factory.mktemp("sequential")
    for inp in inputs:
        name = inp.stem
        assert main(["video", str(inp), *outputs(d, name), "--points-dir", str(d / "pts" / name), *FAST]) == 0
    return d


def assert_same_points(ref: Path, got: Path, n: int):
    names = sorted(p.name for p in ref.glob("frame_*.npz"))
    assert len(names) == n and names == sorted(p.name for p in got.glob("frame_*.npz"))
    for name in names:
        with np.load(ref / name) as a, np.load(got / name) as b:
            assert sorted(a.files) == sorted(b.files)
            for k in a.files:
                assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), (name, k)


def assert_same_files(ref: Path, got: Path, n: int):
    # the frames, and beside them the folder's run marker (.lbganim-run.toml), the same too
    files = sorted(p.name for p in ref.iterdir())
    assert len(files) == n + 1 and files == sorted(p.name for p in got.iterdir())
    for f in files:
        assert (ref / f).read_bytes() == (got / f).read_bytes(), f


def check_mp4(path: Path, pts: Path, n: int):
    """n frames, and decoded frame k looks like the dots of points file k more than any other's."""
    frames, fps = read_video(path)
    assert fps == FPS
    video = frames.astype(np.float64).mean(axis=3)
    assert video.shape == (n, H, W)
    drawn = []
    for k in range(n):
        p = load_points(pts / f"frame_{k:06d}.npz")
        drawn.append(raster(p["xy"], p["diameter"], W, H).astype(np.float64))
    err = np.array([[np.abs(v - d).mean() for d in drawn] for v in video])
    assert (err.argmin(axis=1) == np.arange(n)).all()
    assert err.diagonal().max() < 0.5 * np.sort(err, axis=1)[:, 1].min()


def assert_render_equal(reference: Path, got: Path, got_pts: Path, name: str, n: int):
    assert_same_points(reference / "pts" / name, got_pts, n)
    assert_same_files(reference / f"{name}_png", got / f"{name}_png", n)
    assert_same_files(reference / f"{name}_svg", got / f"{name}_svg", n)
    check_mp4(got / f"{name}.mp4", got_pts, n)
    # a GIF cannot be joined from segments: it is encoded from the points, as sequentially
    assert (got / f"{name}.gif").read_bytes() == (reference / f"{name}.gif").read_bytes()
    assert (got / f"{name}.config.toml").read_text() == (reference / f"{name}.config.toml").read_text()


# --------------------------------------------------------------------------------------------------
# --workers: a LocalCluster, a batch of two inputs in one task pool
# --------------------------------------------------------------------------------------------------

def test_workers_batch_equals_sequential(inputs, reference, tmp_path, capsys):
    out, pts = tmp_path / "out", tmp_path / "pts"
    rc = main(["video", *map(str, inputs), "-o", f"{out}/", "-o", f"{out}/{{name}}_png/%06d.png",
               "-o", f"{out}/{{name}}_svg/%06d.svg", "-o", f"{out}/{{name}}.gif", "--points-dir", str(pts),
               "--workers", "2", "--size", "3"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert_render_equal(reference, out, pts / "a", "a", sum(SHOTS_A))
    assert_render_equal(reference, out, pts / "b", "b", sum(SHOTS_B))
    assert (pts / "a" / "config.toml").read_text() == (reference / "pts" / "a" / "config.toml").read_text()
    assert "in 4 shot(s)" in captured.out and "in 2 shot(s)" in captured.out
    assert "joined without re-encoding, encoded from the points" in captured.out
    assert not list(out.glob(".*")) and not list(pts.glob("*/.work")), "work folders left behind"


def test_sequential_batch_equals_single_renders(inputs, reference, tmp_path):
    out, pts = tmp_path / "out", tmp_path / "pts"
    assert main(["video", *map(str, inputs), *outputs(out), "--points-dir", str(pts), *FAST]) == 0
    assert_render_equal(reference, out, pts / "a", "a", sum(SHOTS_A))
    assert_render_equal(reference, out, pts / "b", "b", sum(SHOTS_B))


def test_workers_line_style_equals_sequential(inputs, tmp_path):
    """--style line: the sequential render starts a fresh line at each cut (the new shot's
    dots have ids no earlier dot had), as each shot of a parallel render does, so the
    lines are the same: every frame's SVG and PNG."""
    from lbganim.render import svg
    from lbganim.styles import Style

    runs = {}
    for how, extra in (("seq", []), ("par", ["--workers", "2"])):
        out = tmp_path / how
        assert main(["video", str(inputs[0]), "-o", f"{out}/svg/%06d.svg", "-o", f"{out}/png/%06d.png",
                     "--points-dir", str(out / "pts"), "--style", "line", *FAST, *extra]) == 0
        runs[how] = out
    n = sum(SHOTS_A)
    assert_same_points(runs["seq"] / "pts", runs["par"] / "pts", n)
    assert_same_files(runs["seq"] / "svg", runs["par"] / "svg", n)
    assert_same_files(runs["seq"] / "png", runs["par"] / "png", n)
    # the frame after a cut is the line drawn from nothing; the frame after it is repaired
    k = SHOTS_A[0]
    for f, fresh in ((k, True), (k + 1, False)):
        p = load_points(runs["seq"] / "pts" / f"frame_{f:06d}.npz")
        body = svg(p["xy"], p["diameter"], W, H, style=Style("line"), ids=p["id"], title=f"lbganim frame {f}")
        line = re.search(r'<path fill-rule="nonzero" d="[^"]+"/>', body).group(0)
        assert (line in (runs["seq"] / "svg" / f"{f:06d}.svg").read_text()) == fresh


def _worker_settings():
    import signal

    import dask

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), dask.config.get("distributed.worker.profile.enabled"),
            signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []))


def test_local_workers_run_like_a_plain_process():
    """--workers' processes: no MALLOC_TRIM_THRESHOLD_ (Dask's nanny sets it; with it every
    frame-sized array is a fresh mmap, 1.6x the CPU time), no 10 ms stack sampler, and
    SIGINT blocked (Ctrl-C is the command's to handle)."""
    from lbganim.video.distributed import connect

    with connect(workers=1) as client:
        assert list(client.run(_worker_settings).values()) == [(None, False, True)]


def test_prestarted_workers_run_like_a_plain_process():
    """The same when the workers' forkserver was started before Dask was imported (as
    ``--workers`` does, to overlap its imports with the planning): in a fresh process,
    since a process has one forkserver."""
    import inspect

    code = ("from lbganim.video.distributed import prestart_local_workers, connect\n"
            "import os, sys\n"
            + inspect.getsource(_worker_settings) +
            "prestart_local_workers()\n"
            "assert 'distributed' not in sys.modules\n"
            "with connect(workers=1) as client:\n"
            "    print(list(client.run(_worker_settings).values()))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip().splitlines()[-1] == "[(None, False, True)]"


def test_sequential_path_imports_no_dask(inputs, tmp_path):
    code = ("import sys; from lbganim.cli import main; "
            f"rc = main(['video', {str(inputs[1])!r}, '--points-dir', {str(tmp_path / 'p')!r}, '-q', '--size', '4', "
            "'--frames', '4']); "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')); "
            "print(rc, bad)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.stdout.strip() == "0 []", p.stdout + p.stderr


# --------------------------------------------------------------------------------------------------
# --scheduler: a real `dask scheduler` and `dask worker`s on 127.0.0.1
# --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(address, {pid: Popen} of the workers); everything stopped afterwards."""
    d = tmp_path_factory.mktemp("cluster")
    info = d / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                      "--scheduler-file", str(info)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    workers = {}
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            p = subprocess.Popen(dask + ["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                         "--host", "127.0.0.1", "--death-timeout", "60"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs.append(p)
            workers[p.pid] = p
        from distributed import Client

        with Client(address, timeout=30, set_as_default=False) as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_scheduler_equals_sequential_and_resume(inputs, reference, cluster, tmp_path, capsys):
    address, _ = cluster
    out, pts = tmp_path / "out", tmp_path / "pts"
    args = ["video", str(inputs[0]), *outputs(out, "a"), "--points-dir", str(pts), "--scheduler", address, *FAST]
    assert main(args) == 0
    n = sum(SHOTS_A)
    assert_render_equal(reference, out, pts, "a", n)
    from distributed import Client

    from lbganim.video.distributed import PROGRESS_TOPIC

    with Client(address, timeout=30, set_as_default=False) as c:  # the progress the workers reported
        assert {tuple(msg) for _, msg in c.get_events(PROGRESS_TOPIC)} >= {("a", k) for k in range(n)}
    # interrupted inside the third shot (frames 9-14): its last two frames and the video are lost
    for k in (13, 14):
        (pts / f"frame_{k:06d}.npz").unlink()
    (out / "a.mp4").unlink()
    (out / "a.gif").unlink()
    kept = {p.name: p.stat().st_mtime_ns for p in pts.glob("frame_*.npz")}
    capsys.readouterr()
    assert main(args[:-1] + ["--resume"]) == 0
    said = capsys.readouterr().out
    # the finished frames are not stippled again (nor touched); only the two deleted ones
    # are. The count said is that of the shot run whose result Dask took: under load it
    # may run a shot twice at once, and a run that starts after the other wrote frame 13
    # stipples only frame 14 (the files are the same either way, checked below)
    m = re.search(r"(\d+) frames stippled in \d+ shot\(s\), (\d+) resumed", said)
    assert m and int(m[1]) in (1, 2) and int(m[1]) + int(m[2]) == n, said
    assert {p.name: p.stat().st_mtime_ns for p in pts.glob("frame_*.npz") if p.name in kept} == kept
    assert_render_equal(reference, out, pts, "a", n)


def test_stale_shot_task_writes_nothing_after_its_render(inputs, reference, cluster, tmp_path, monkeypatch):
    """Dask may run a shot twice at once (it re-runs the shot of a worker it took for lost):
    a run still going when its render has ended must not write, e.g. over frames deleted
    to render them again with --resume (the resume then found them rewritten)."""
    import lbganim.video.distributed as D
    from lbganim.video.shots import Shot

    address, _ = cluster
    seen = []
    real = D.assemble
    monkeypatch.setattr(D, "assemble", lambda job, *a: seen.append(job) or real(job, *a))
    out, pts = tmp_path / "out", tmp_path / "pts"
    args = ["video", str(inputs[0]), *outputs(out, "a"), "--points-dir", str(pts), "--scheduler", address, *FAST]
    assert main(args) == 0
    (job,) = seen
    assert job.token and not job.lease.exists()
    for k in (13, 14):
        (pts / f"frame_{k:06d}.npz").unlink()
    with pytest.raises(D.Superseded):  # the third shot, run again by a straggling task
        D.render_shot(job, Shot(9, 6))
    assert not (pts / "frame_000013.npz").exists() and not (pts / "frame_000014.npz").exists()
    assert not Path(job.work).exists()
    # while the lease is held, the same call renders just the missing frames
    monkeypatch.setattr(D, "check_lease", lambda job, n=None: None)
    D.render_shot(job, Shot(9, 6))
    assert_same_points(reference / "pts" / "a", pts, sum(SHOTS_A))


def test_killed_worker_loses_only_its_shot(cluster, tmp_path):
    """SIGKILL the worker in the middle of a shot: the shot is re-run elsewhere from its last
    finished frame, the render completes and equals a clean sequential one."""
    from distributed import Client

    address, workers = cluster
    inp = write_clip(tmp_path / "long.mp4", (LONG, LONG), w=112, h=84, seed=3)
    ref, pts = tmp_path / "ref", tmp_path / "pts"
    assert main(["video", str(inp), "--points-dir", str(ref), *FAST]) == 0
    rc = []
    run = threading.Thread(target=lambda: rc.append(main(
        ["video", str(inp), "-o", str(tmp_path / "long.mp4.out.mp4"), "--points-dir", str(pts),
         "--scheduler", address, *FAST])))
    killed, before = None, {}
    with Client(address, timeout=30, set_as_default=False) as client:
        pid_of = client.run(os.getpid)
        run.start()
        deadline = time.monotonic() + 120
        while killed is None and run.is_alive() and time.monotonic() < deadline:
            for worker, keys in client.processing().items():
                for key in keys:
                    if not str(key).startswith("lbganim-shot-"):
                        continue
                    first = int(str(key).rsplit("-", 2)[1])
                    done = [k for k in range(first, first + LONG) if (pts / f"frame_{k:06d}.npz").exists()]
                    if 2 <= len(done) <= LONG - 5 and pid_of.get(worker) in workers:
                        before = {p.name: p.stat().st_mtime_ns for p in pts.glob("frame_*.npz")}
                        p = workers.pop(pid_of[worker])
                        p.kill()
                        p.wait()
                        killed = (first, len(done))
                        break
                if killed:
                    break
            time.sleep(0.01)
    run.join(timeout=180)
    assert killed is not None, "no worker was caught in the middle of a shot"
    assert rc == [0]
    assert_same_points(ref, pts, 2 * LONG)
    # the frames finished before the kill were not rendered again
    after = {p.name: p.stat().st_mtime_ns for p in pts.glob("frame_*.npz")}
    assert {k: after[k] for k in before} == before
    assert imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "long.mp4.out.mp4"))[0] == 2 * LONG


# --------------------------------------------------------------------------------------------------
# bad input: one line, exit status 2
# --------------------------------------------------------------------------------------------------

def one_line_error(capsys, args, *needles):
    rc = main(["video", *map(str, args)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def test_unreachable_scheduler(inputs, tmp_path, capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    one_line_error(capsys, [inputs[1], "--points-dir", tmp_path / "p", "-q",
                            "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"],
                   "cannot reach the Dask scheduler", f"127.0.0.1:{port}")
    assert time.monotonic() - t0 < 30


@pytest.mark.parametrize("extra, needle", [
    (["--workers", "0"], "--workers must be in 1..1024"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
    (["--workers", "2", "--worker-threads", "0"], "--worker-threads"),
])
def test_bad_parallel_options(inputs, tmp_path, capsys, extra, needle):
    one_line_error(capsys, [inputs[1], "--points-dir", tmp_path / "p", "-q", *extra], needle)


def test_batch_needs_named_outputs(inputs, tmp_path, capsys):
    one_line_error(capsys, [*inputs, "-o", tmp_path / "one.mp4", "-q"], "{name}")


def test_missing_extra(inputs, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # what an install without the extra gives
    one_line_error(capsys, [inputs[1], "--points-dir", tmp_path / "p", "-q", "--workers", "2"],
                   "pip install 'lbganim[distributed]'")
    assert not (tmp_path / "p").exists(), "work started before the check"


def test_parallel_output_never_replaces_an_input(inputs, tmp_path, capsys):
    """With --workers the checks of a sequential render hold too, before any cluster starts."""
    import shutil

    a = shutil.copy(inputs[0], tmp_path / "a.mp4")
    before = Path(a).read_bytes()
    one_line_error(capsys, [a, "-o", a, "--workers", "2", "-q"], "would overwrite the input")
    assert Path(a).read_bytes() == before
    assert not list(tmp_path.glob(".lbganim-*")), "work started before the check"


@pytest.mark.parametrize("parallel", [[], ["--workers", "2"]])
def test_batch_output_never_replaces_another_input(inputs, tmp_path, capsys, parallel):
    """In a batch, one input's output must not replace another input (a_s.mp4 is both)."""
    import shutil

    a = shutil.copy(inputs[0], tmp_path / "a.mp4")
    a_s = shutil.copy(inputs[1], tmp_path / "a_s.mp4")
    before = Path(a_s).read_bytes()
    one_line_error(capsys, [a, a_s, "-o", f"{tmp_path}/{{name}}_s.mp4", "-q", *parallel],
                   "would overwrite the input", "a_s.mp4")
    assert Path(a_s).read_bytes() == before
    assert not (tmp_path / "a.config.toml").exists() and not list(tmp_path.glob(".lbganim-*"))


def test_batch_checks_every_input_before_writing(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    one_line_error(capsys, [inputs[0], tmp_path / "missing.mp4", "-o", f"{out}/", "-q",
                            "--workers", "2"], "missing.mp4")
    assert not out.exists(), "the first input's configs or work folder were written"


@pytest.mark.parametrize("address, needle", [
    ("garbage://", "unknown address scheme"), ("tcp://", "port"), ("", "empty"),
])
def test_malformed_scheduler_address(inputs, tmp_path, capsys, address, needle):
    import gc

    one_line_error(capsys, [inputs[1], "--points-dir", tmp_path / "p", "-q", "--scheduler", address,
                            "--connect-timeout", "1"], needle)
    gc.collect()
    assert capsys.readouterr().err == ""


def test_malformed_scheduler_address_prints_one_line(inputs, tmp_path):
    """A Client that fails in its constructor prints a traceback when the process collects
    it: the address is refused before one is built."""
    p = subprocess.run([sys.executable, "-m", "lbganim", "video", str(inputs[1]), "--points-dir",
                        str(tmp_path / "p"), "-q", "--scheduler", "garbage://", "--connect-timeout", "1"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr


@pytest.mark.parametrize("sig, group", [(2, True), (15, False)])  # Ctrl-C reaches every process
def test_stopped_parallel_render_leaves_no_work_files(tmp_path, sig, group):
    clip = write_clip(tmp_path / "a.mp4", (LONG, LONG))
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "video", str(clip), "-o", str(out / "a.mp4"),
                             "--workers", "2", *FAST], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 180
    while not list(out.glob(".lbganim-a.work/points/frame_*.npz")):  # shots under way
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    err = proc.communicate(timeout=90)[1]
    assert proc.returncode == 128 + sig, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    # a stopped render of a new video leaves no video and no config
    assert sorted(p.name for p in out.iterdir()) == [], list(out.rglob("*"))


def test_ctrl_c_while_the_cluster_starts(tmp_path):
    """Ctrl-C (SIGINT to the whole process group) while the local cluster's worker processes
    are starting: the command stops with its one line, every process of the group is gone,
    no work files are left (it used to be ignored until the cluster was up, then lost)."""
    import psutil

    clip = write_clip(tmp_path / "a.mp4", SHOTS_B)
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "video", str(clip), "-o", str(out / "a.mp4"),
                             "--workers", "2", *FAST], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    me, deadline = psutil.Process(proc.pid), time.monotonic() + 180

    def starting():  # a worker forked from the forkserver (or spawned), no task run yet
        with contextlib.suppress(psutil.Error):
            for c in me.children(recursive=True):
                line = " ".join(c.cmdline())
                if "spawn_main" in line or ("forkserver" in line and c.ppid() != me.pid):
                    return True
        return False

    while not starting():
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.005)
    assert not list(out.glob(".lbganim-a.work/points/frame_*.npz"))
    os.killpg(proc.pid, 2)
    err = proc.communicate(timeout=90)[1]
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    deadline = time.monotonic() + 30
    while True:  # the workers are killed; the kernel may take a moment to reap them
        left = [p for p in psutil.process_iter(["pid"]) if _group_of(p) == proc.pid and p.status() != "zombie"]
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert left == []
    # a stopped render of a new video leaves no video and no config
    assert sorted(p.name for p in out.iterdir()) == [], list(out.rglob("*"))


def _group_of(p):
    try:
        return os.getpgid(p.pid)
    except OSError:
        return None


def test_batch_frames_never_feed_a_later_folder_input(tmp_path, capsys):
    """A folder or glob input is listed when its render starts: frames an earlier input
    writes there would be stippled as its input. Refused before any work."""
    import cv2

    seq = tmp_path / "seq"
    seq.mkdir()
    for k in range(3):
        cv2.imwrite(str(seq / f"f{k}.png"), np.full((24, 32), 40 * k + 60, np.uint8))
    one_line_error(capsys, [f"{seq}/*.png", seq, "-o", f"{seq}/{{name}}%d.png", "-q"], "would become frames")
    one_line_error(capsys, [seq, f"{seq}/f*.png", "-o", f"{seq}/{{name}}%d.png", "-q"], "would become frames")
    # shot tasks list the folder when they start: even an input's own frames would feed it
    one_line_error(capsys, [seq, "-o", f"{seq}/out%d.png", "-q", "--workers", "2"], "would become frames")
    assert sorted(p.name for p in seq.iterdir()) == ["f0.png", "f1.png", "f2.png"]


def test_concat_segments_joins_exactly_the_frames_expected(tmp_path):
    """Segments joined without re-encoding give the sum of their frames; an expected count
    the join does not give is refused and the output left untouched."""
    from lbganim.video.distributed import concat_segments, count_frames

    segments = []
    for k, n in enumerate((5, 7)):
        path = tmp_path / f"s{k}.mp4"
        gen = imageio_ffmpeg.write_frames(str(path), (W, H), fps=FPS, codec="libx264", macro_block_size=1,
                                          pix_fmt_out="yuv420p", ffmpeg_log_level="error")
        gen.send(None)
        for t in range(n):
            gen.send(np.full((H, W, 3), 20 * t + 100 * k, np.uint8))
        gen.close()
        segments.append(path)
    out = tmp_path / "joined.mp4"
    assert concat_segments(segments, out, 12)
    assert count_frames(out) == 12
    out.unlink()
    assert not concat_segments(segments, out, 13)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s0.mp4", "s1.mp4"]


def test_shots_are_taken_by_their_work_not_their_length():
    """A short dark shot (many dots a frame) goes before a longer light one; of equally dark
    shots the longer goes first; a frame's dots are its ink over one dot's ink."""
    from lbganim.video.distributed import Job, shot_cost, shot_order
    from lbganim.params import AnimateParams, DensityParams, RenderParams, StippleParams
    from lbganim.video.shots import Shot

    sp = StippleParams(size=2.0)
    job = Job(name="a", input="a.mp4", start=0, frames=None, resize=None, fps=FPS, size=(W, H), outputs=(),
              points_dir="p", keep_points=False, work="w", config_text="",
              params=(AnimateParams(), sp, DensityParams(), RenderParams()))
    dot = np.pi  # ink of a 2 px dot
    dark, light = 400 * dot, 100 * dot  # 400 and 100 dots a frame
    ink = [light] * 10 + [dark] * 5 + [light] * 6
    long_light, short_dark, shorter_light = Shot(0, 10), Shot(10, 5), Shot(15, 6)
    order = [s for s, _ in shot_order(job, [long_light, short_dark, shorter_light], ink)]
    assert order == [short_dark, long_light, shorter_light]
    # more dots, more work; the first frame's convergence counts extra
    assert shot_cost(job, short_dark, ink) > 4 * 5 * 100
    one = shot_cost(job, Shot(0, 1), ink)
    assert shot_cost(job, Shot(0, 2), ink) - one < one
