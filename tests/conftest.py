import math

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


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
