"""Helpers shared by several test modules: synthetic pictures and clips, and writers and readers
of test files that are independent of lbganim's own. Fixtures stay in conftest.py, the slow
obvious references of the kernels in naive.py."""
from __future__ import annotations

import math
import subprocess

import numpy as np

from lbganim.density import darkness
from lbganim.flow import FlowProvider
from lbganim.params import DensityParams, StippleParams

DP = DensityParams()


# --------------------------------------------------------------------------------------------------
# pictures
# --------------------------------------------------------------------------------------------------

def smooth_noise(rng, h, w, scale=8.0):
    """A photograph-like test density: smoothed noise plus a gradient, in [0.02, 1]."""
    import cv2

    a = rng.random((h, w)).astype(np.float32)
    a = cv2.GaussianBlur(a, (0, 0), scale)
    a = (a - a.min()) / (np.ptp(a) + 1e-9)
    g = np.linspace(0.0, 1.0, w, dtype=np.float32)[None, :]
    return np.clip(0.6 * a + 0.4 * g, 0.02, 1.0).astype(np.float32)


def texture(x, y, seed=1, k=24):
    """A continuous grey texture in [0, 1] at (x, y): a sum of ``k`` seeded sine waves
    (wavelengths 10-40 px), for synthetic clips whose motion is known."""
    rng = np.random.default_rng(seed)
    lam = rng.uniform(10.0, 40.0, k)
    th, ph = rng.uniform(0.0, 2 * np.pi, (2, k))
    v = np.zeros_like(x)
    for i in range(k):
        v += np.sin(2 * np.pi / lam[i] * (np.cos(th[i]) * x + np.sin(th[i]) * y) + ph[i])
    return np.clip(0.5 + 0.22 * v / math.sqrt(k / 2), 0.0, 1.0)


# --------------------------------------------------------------------------------------------------
# files, written and read without lbganim
# --------------------------------------------------------------------------------------------------

def write_mp4(path, frames, fps=25.0, faststart=False, crf=12):
    """A synthetic H.264 clip written with imageio-ffmpeg directly (independent of lbganim's sink)."""
    import imageio_ffmpeg

    h, w = frames[0].shape[:2]
    out = ["-crf", str(crf), "-preset", "ultrafast"] + (["-movflags", "+faststart"] if faststart else [])
    gen = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps, codec="libx264", quality=None,
                                      macro_block_size=1, output_params=out, ffmpeg_log_level="error")
    gen.send(None)
    for f in frames:
        gen.send(np.ascontiguousarray(f))
    gen.close()


def write_png(path, img):
    """An RGB, RGBA or grey uint8/uint16 array as a PNG (OpenCV, independent of lbganim's reader)."""
    import cv2

    a = img
    if a.ndim == 3 and a.shape[2] == 3:
        a = cv2.cvtColor(a, cv2.COLOR_RGB2BGR)
    elif a.ndim == 3 and a.shape[2] == 4:
        a = cv2.cvtColor(a, cv2.COLOR_RGBA2BGRA)
    assert cv2.imwrite(str(path), a)


def read_video(path):
    """(frames (n, H, W, 3), fps) of a video, read with imageio-ffmpeg (not lbganim's reader).

    The header is parsed by imageio-ffmpeg's parser, the frame count checked against its own
    counter. (imageio's FFMPEG plugin and imageio_ffmpeg.read_frames leave ffmpeg's pipes unclosed
    when ffmpeg exits first, which filterwarnings=error turns into failures, so plain runs here.)
    """
    import imageio_ffmpeg
    from imageio_ffmpeg._parsing import parse_ffmpeg_header

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    probe = subprocess.run([exe, "-hide_banner", "-i", str(path)], capture_output=True, text=True)
    meta = parse_ffmpeg_header(probe.stderr)
    w, h = meta["size"]
    raw = subprocess.run([exe, "-v", "error", "-i", str(path), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=True).stdout
    frames = np.frombuffer(raw, np.uint8).reshape(-1, h, w, 3)
    assert len(frames) == imageio_ffmpeg.count_frames_and_secs(str(path))[0]
    return frames, float(meta["fps"])


# --------------------------------------------------------------------------------------------------
# clips with a known rigid/affine motion (test_animate, test_shots, test_prefetch)
# --------------------------------------------------------------------------------------------------

CLIP_W, CLIP_H = 160, 120
CLIP_CENTER = np.array([CLIP_W / 2.0, CLIP_H / 2.0])
CLIP_DOT = 3.0  # about 1.3k dots on these textures
CLIP_SP = StippleParams(size=CLIP_DOT)


def motion_texture(seed=1, k=32):
    """Continuous grey texture g(x, y) in [0, 1]: mean 0.5, std about 0.22, wavelengths 12-48 px."""
    rng = np.random.default_rng(seed)
    lam = rng.uniform(12.0, 48.0, k)
    th = rng.uniform(0.0, 2 * np.pi, k)
    ph = rng.uniform(0.0, 2 * np.pi, k)
    amp = rng.uniform(0.5, 1.0, k)
    kx, ky = 2 * np.pi / lam * np.cos(th), 2 * np.pi / lam * np.sin(th)
    gain = 0.22 / math.sqrt(float((amp ** 2).sum()) / 2.0)

    def g(x, y):
        v = np.zeros_like(x)
        for i in range(k):
            v += amp[i] * np.sin(kx[i] * x + ky[i] * y + ph[i])
        return np.clip(0.5 + gain * v, 0.0, 1.0)

    return g


class Motion:
    """A rigid/affine motion per frame: ``fwd`` maps content at p in frame t to frame t+1."""

    def __init__(self, name, A=np.eye(2), b=(0.0, 0.0), c=CLIP_CENTER):
        self.name = name
        self.A = np.asarray(A, np.float64)  # p' = c + A (p - c) + b
        self.b = np.asarray(b, np.float64)
        self.c = np.asarray(c, np.float64)

    def fwd(self, p):
        return self.c + (np.asarray(p, np.float64) - self.c) @ self.A.T + self.b

    def inv_t(self, p, t):
        """Where the content shown at p in frame t was in frame 0 (t steps back)."""
        Ainv = np.linalg.inv(self.A)
        q = np.asarray(p, np.float64)
        for _ in range(t):
            q = self.c + (q - self.b - self.c) @ Ainv.T
        return q

    def dense(self):
        """Exact forward flow on the pixel-centre grid (OpenCV layout), float32 (H, W, 2)."""
        p = pixel_centres()
        return (self.fwd(p) - p).astype(np.float32).reshape(CLIP_H, CLIP_W, 2)


def translate(dx, dy):
    return Motion(f"translate({dx},{dy})", b=(dx, dy))


def zoom(s):
    return Motion(f"zoom({s})", A=s * np.eye(2))


def rotate(deg):
    a = math.radians(deg)
    return Motion(f"rotate({deg})", A=[[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def pixel_centres(ss=1):
    """(H*W*ss*ss, 2) sample points, ``ss`` x ``ss`` per pixel, row-major."""
    offs = (np.arange(ss) + 0.5) / ss
    xs = (np.arange(CLIP_W)[:, None] + offs[None, :]).ravel()
    ys = (np.arange(CLIP_H)[:, None] + offs[None, :]).ravel()
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def make_clip(motion, n, seed=1, cut_at=None, cut_seed=2):
    """n grey uint8 frames (H, W); from ``cut_at`` on the texture is an unrelated one."""
    p = pixel_centres()
    frames = []
    for t in range(n):
        g = motion_texture(cut_seed if cut_at is not None and t >= cut_at else seed)
        q = motion.inv_t(p, t)
        frames.append((g(q[:, 0], q[:, 1]).reshape(CLIP_H, CLIP_W) * 255.0 + 0.5).astype(np.uint8))
    return frames


# --------------------------------------------------------------------------------------------------
# small clips of a few hundred dots, scored against stills (test_video_tone, test_frame_speed)
# --------------------------------------------------------------------------------------------------

TONE_W, TONE_H = 96, 72
TONE_SP = StippleParams(size=4.5)  # about 150 dots on a mid-grey picture


class ExactFlow(FlowProvider):
    """Hands the animator a known dense flow per frame pair (frame_index -> flow)."""

    name = "exact"

    def __init__(self, flows):
        self.flows = flows

    def __call__(self, prev, next, frame_index=0):
        return self.flows[frame_index]


def rho_of(u8):
    return darkness(u8.astype(np.float32) / 255.0, DP)


def run(frames, flow, ap=None, sp=TONE_SP):
    """An Animator run frame by frame: the FrameResults."""
    from lbganim.video.animate import AnimateParams, Animator

    anim = Animator(sp, DP, ap or AnimateParams(), flow)
    return [anim.frame(t, f) for t, f in enumerate(frames)]


def points(res):
    return dict(xy=res.xy, diameter=res.diameter, id=res.id, width=res.width, height=res.height)


def ratio_to_still(res, rho, sp=TONE_SP, seeds=3):
    """(tone error of a frame / that of a still of it, the first still's points).

    With a few hundred dots one still's own tone error swings by 25-50 % with the seed,
    so the reference is the mean over ``seeds`` stills of the frame. The stills start from
    one point, as a video's first frame does (the reference these checks were set against;
    the dither start's stills of these small pictures have less tone error still).
    """
    from lbganim import stipple_image
    from lbganim.metrics import coherence as M

    stills = [points(stipple_image(None, sp.replace(seed=sp.seed + k, start_set="point"), density=rho))
              for k in range(seeds)]
    sigma = max(2.0 * M.spacing(stills[0]["xy"]), 1.0)
    ref = np.mean([M.tone_error(st, rho, sigma=sigma) for st in stills])
    return M.tone_error(points(res), rho, sigma=sigma) / ref, stills[0]


def smooth(seed, h=TONE_H, w=TONE_W, lo=0.2, hi=0.8, scale=6.0):
    g = smooth_noise(np.random.default_rng(seed), h, w, scale)
    return lo + (hi - lo) * g


def u8(grey):
    return (np.clip(grey, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def half_moving_clip(n=8, speed=1.5):
    """Left half an exactly static picture, right half a picture panning right; the exact
    flow (0 on the left, (speed, 0) on the right)."""
    W, H = TONE_W, TONE_H
    left = smooth(3, w=W)
    big = smooth(4, w=W + int(speed * n) + 8)
    frames, flows = [], []
    for t in range(n):
        g = left.copy()
        x = np.arange(W // 2, W) + 0.5 - speed * t + 8  # the right half samples the panned picture
        cols = np.stack([np.interp(x, np.arange(big.shape[1]) + 0.5, big[r]) for r in range(H)])
        g[:, W // 2:] = cols
        frames.append(u8(g))
        f = np.zeros((H, W, 2), np.float32)
        f[:, W // 2:, 0] = speed
        flows.append(f)
    return frames, ExactFlow(flows)


def noisy_floor_clip(n, w=160, h=120, *, noise=0.012, seed=0, lo=0.6, hi=0.95, patch=None):
    """n grey uint8 frames of a static camera over a light smooth floor with sensor noise
    (``noise`` grey, Gaussian, new each frame). ``patch``: None, or a function t -> x
    offset in pixels of a dark textured 40x30 patch (left edge at 40 + offset, top 45)."""
    import cv2

    rng = np.random.default_rng(seed)
    floor = smooth(11, h=h, w=w, lo=lo, hi=hi, scale=5.0).astype(np.float32)
    tex = (0.1 + 0.3 * smooth(12, h=30, w=40, lo=0.0, hi=1.0, scale=2.0)).astype(np.float32)
    out = []
    for t in range(n):
        g = floor.copy()
        if patch is not None:
            # the patch at a sub-pixel offset: warped onto the floor with its mask
            m = np.float32([[1, 0, 40 + patch(t)], [0, 1, 45]])
            big = cv2.warpAffine(tex, m, (w, h), flags=cv2.INTER_LINEAR)
            cover = cv2.warpAffine(np.ones_like(tex), m, (w, h), flags=cv2.INTER_LINEAR)
            g = g * (1 - cover) + big
        out.append(u8(g + rng.normal(0, noise, g.shape)))
    return out


def run_cli(capsys, *argv):
    """(exit status, stderr) of ``lbganim ARGV`` run in this process; a raised exception
    would be a traceback (argparse's exit is a status)."""
    from lbganim.cli import main

    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse
        rc = e.code
    return rc, capsys.readouterr().err


def one_line(err, *needles):
    """``err`` is one line, no traceback, holding every needle; returns it."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def ramp(h=40, w=56, shift=0):
    """uint8 (h, w): a horizontal grey ramp (wrapping at ``shift`` px) with a vertical ripple,
    the small test picture of the CLI tests."""
    yy, xx = np.mgrid[0:h, 0:w]
    return np.clip(60 + 150 * ((xx + shift) % w) / (w - 1) + 30 * np.sin(yy / 5.0), 0, 255).astype(np.uint8)


def ramp_frames(folder, n=4):
    """``folder`` (created) holding ``n`` PNG frames f0.png ... of the ramp, shifted 2 px a
    frame: the small image-sequence clip of the CLI tests. Returns the folder."""
    folder.mkdir()
    for k in range(n):
        write_png(folder / f"f{k}.png", ramp(shift=2 * k))
    return folder


def at_thread_counts(run, counts=(1, 2)):
    """``run()``'s results with numba at each of ``counts`` threads (skips the test where
    numba has fewer threads than the largest)."""
    import numba
    import pytest

    if numba.config.NUMBA_NUM_THREADS < max(counts):
        pytest.skip("numba has a single thread")
    n0 = numba.get_num_threads()
    out = []
    try:
        for t in counts:
            numba.set_num_threads(t)
            out.append(run())
    finally:
        numba.set_num_threads(n0)
    return out


def flicker_run(frames, anim):
    """``frames`` through the animator ``anim`` as ``lbganim.bench.tone`` runs them: (tone
    flicker over the input's, summed over the frames; lowest id survival; each frame's
    points), both metrics compensated with each frame's own flow."""
    from lbganim.metrics import coherence as M
    from lbganim.video.animate import prepare_frames

    num = den = 0.0
    prev, surv, out = None, [], []
    for index, prep in prepare_frames(enumerate(frames), anim):
        pts = points(anim.frame(index, prepared=prep).result)
        if prev is not None:
            f = M.flicker(prev[0], pts, prev[1], prep.rho, prep.flow)
            num += f["flicker_tone_abs"]
            den += f["flicker_tone_input"]
            surv.append(M.pair(prev[0], pts, prep.flow)["survival"])
        prev = (pts, prep.rho)
        out.append(pts)
    return num / den, min(surv), out
