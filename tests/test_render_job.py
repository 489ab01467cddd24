"""The render job (lbganim.video.job): arguments -> one checked record -> its run, the same
for the command line and any other front end."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import ramp_frames, write_png
from helpers import ramp as grey
from lbganim.cli import main
from lbganim.cli.video import job_from_args
from lbganim.errors import LbganimError
from lbganim.io.points import load_points
from lbganim.video import job as J

FAST = ["--size", "4", "-q"]


@pytest.fixture
def frames(tmp_path):
    return ramp_frames(tmp_path / "src")


def test_job_record_has_named_groups_and_settings(frames, tmp_path):
    (job,) = job_from_args([frames, "-o", tmp_path / "v.mp4", "--points-dir", tmp_path / "p",
                            "--size", "3.5", "--flow", "dis-fast", "--frames", "3", "--workers", "2"])
    assert job.groups.stipple.size == 3.5 and job.groups.animate.flow == "dis-fast"
    assert job.groups.colour is None and job.groups.layers == 1
    assert [o.kind for o in job.outputs] == ["video"] and job.points_dir == str(tmp_path / "p")
    assert job.frames == 3 and job.parallel.workers == 2 and job.parallel.enabled
    with pytest.raises(Exception):
        job.frames = 4  # frozen: checked once, not changed on the way


def test_several_inputs_become_one_job_each(frames, tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    write_png(other / "a.png", grey())
    jobs = job_from_args([frames, other, "-o", f"{tmp_path}/out/", *FAST])
    assert [j.name for j in jobs] == ["src", "other"]
    assert [j.outputs[0].path for j in jobs] == [f"{tmp_path}/out/src.mp4", f"{tmp_path}/out/other.mp4"]


@pytest.mark.parametrize("argv, needle", [
    (["--frames", "0"], "--frames"),
    (["--workers", "0"], "--workers"),
    (["--resume", "--replace"], "not both"),
    (["--colors", "cmyk", "--invert"], "--invert"),
])
def test_bad_jobs_refused_in_one_place(frames, tmp_path, argv, needle):
    with pytest.raises(LbganimError, match=needle):
        job_from_args([frames, "-o", tmp_path / "v.mp4", *argv])


def test_run_job_equals_the_command_line(frames, tmp_path):
    """The same points files, bit for bit; on_frame sees every frame."""
    assert main(["video", str(frames), "--points-dir", str(tmp_path / "cli"), *FAST]) == 0
    (job,) = job_from_args([frames, "--points-dir", tmp_path / "api", *FAST])
    seen = []
    stats = J.run_job(job, on_frame=seen.append)
    assert seen == [0, 1, 2, 3] and stats.frames == 4
    for k in range(4):
        a = load_points(tmp_path / "cli" / f"frame_{k:06d}.npz")
        b = load_points(tmp_path / "api" / f"frame_{k:06d}.npz")
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert (tmp_path / "cli" / "config.toml").read_text() == (tmp_path / "api" / "config.toml").read_text()


def test_cancel_stops_between_frames_and_leaves_the_old_video(frames, tmp_path):
    from lbganim.io.transaction import read_marker
    from lbganim.video.pipeline import Cancelled

    video = tmp_path / "v.mp4"
    video.write_bytes(b"an earlier render")
    (job,) = job_from_args([frames, "-o", video, "--points-dir", tmp_path / "p", *FAST])
    seen = []
    with pytest.raises(Cancelled):
        J.run_job(job, on_frame=seen.append, cancel=lambda: len(seen) >= 2)
    assert seen == [0, 1]
    assert video.read_bytes() == b"an earlier render"
    assert not (tmp_path / "v.config.toml").exists()
    assert sorted(p.name for p in (tmp_path / "p").glob("frame_*.npz")) == \
        ["frame_000000.npz", "frame_000001.npz"]
    assert read_marker(tmp_path / "p")["finished"] is False
    (job,) = job_from_args([frames, "-o", video, "--points-dir", tmp_path / "p", "--resume", *FAST])
    stats = J.run_job(job)
    assert (stats.resumed, stats.frames) == (2, 2)
    assert video.read_bytes() != b"an earlier render"


def test_shot_jobs_take_groups_by_name():
    from lbganim.params import AnimateParams, DensityParams, RenderParams, StippleParams
    from lbganim.video.distributed import Job

    job = Job(name="a", input="a.mp4", start=0, frames=None, resize=None, fps=24.0, size=(8, 8),
              outputs=(), points_dir="p", keep_points=False, work="w", config_text="",
              params=(AnimateParams(), StippleParams(size=2.0), DensityParams(), RenderParams()))
    assert job.params.stipple.size == 2.0 and job.params.colour is None
