"""lbganim studio in a real browser (Playwright driving the system's Chromium): the page
draws the converging stipple, a change of the dot size ends on the command's dot count, the
exports reproduce with the CLI; a clip is scrubbed, previewed, rendered and cancelled; the
server stops on Ctrl-C with status 130."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette")
sync_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not os.path.exists(CHROMIUM):
    pytest.skip("no chromium (apt-get install chromium)", allow_module_level=True)

from lbganim.cli import main  # noqa: E402
from lbganim.io.points import load_points  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    out = tmp_path_factory.mktemp("studio")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "studio", "--no-browser", "--port", "0",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=ROOT)
    line = proc.stdout.readline()
    assert line.startswith("studio: http://127.0.0.1:"), line
    yield line.split(" ", 1)[1].strip(), out
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["lbganim studio: stopped"], err


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        args = ["--no-sandbox"] if os.geteuid() == 0 else []
        b = p.chromium.launch(executable_path=CHROMIUM, args=args)
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    url, _ = server
    pg = browser.new_page(viewport={"width": 1200, "height": 900})
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(url)
    pg.wait_for_function("window.studio && window.studio.ready", timeout=30_000)
    yield pg
    print("page log:", pg.evaluate("window.studio.log"), pg.inner_text("#message"), pg.evaluate("window.studio.errors"))
    pg.close()
    assert not errors


def _dark_pixels(pg) -> int:
    # after the next animation frame, when the page draws the latest update
    return pg.evaluate("""async () => {
        await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
        const c = document.getElementById('canvas');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i] < 128) n++; return n; }""")


def _wait_exact(pg, after_gen: int):
    pg.wait_for_function(f"window.studio.exact && window.studio.lastGen > {after_gen}", timeout=120_000)
    return pg.evaluate("[window.studio.dots, window.studio.lastGen]")


def _download(server, path: str, dest: Path) -> Path:
    url, _ = server
    base, token = url.split("/?token=")
    token = token.split("&")[0]
    with urllib.request.urlopen(f"{base}{path}?token={token}") as r:
        dest.write_bytes(r.read())
    return dest


def _picture(path, w=96, h=72):
    import cv2

    y, x = np.mgrid[0:h, 0:w]
    cv2.imwrite(str(path), (255 * np.hypot(x - w / 2, y - h / 2) / np.hypot(w / 2, h / 2)).clip(0, 255).astype(np.uint8))
    return path


def test_still_live_change_and_exports(page, server, tmp_path):
    page.click("#sample")
    page.wait_for_function("window.studio.updates > 0", timeout=60_000)
    assert _dark_pixels(page) > 0  # the canvas shows dots
    pic = _picture(tmp_path / "radial.png")
    gen0 = page.evaluate("window.studio.lastGen")
    page.set_input_files("#file", str(pic))
    dots, gen = _wait_exact(page, gen0)
    assert _dark_pixels(page) > 0
    page.fill('[name="stipple.size"]', "-1")
    page.press('[name="stipple.size"]', "Tab")
    page.wait_for_selector('.field[data-key="stipple.size"].bad')
    assert page.inner_text('.field[data-key="stipple.size"] .err') == "stipple.size must be > 0.0 (got -1.0)"
    page.fill('[name="stipple.size"]', "2.5")
    page.press('[name="stipple.size"]', "Tab")
    dots2, gen2 = _wait_exact(page, gen)
    cli = tmp_path / "cli.npz"
    assert main(["image", str(pic), "--size", "2.5", "-o", str(cli), "-q", "--no-config-file"]) == 0
    assert dots2 == len(load_points(cli)["xy"]) != dots
    for what in ("svg", "toml", "npz"):
        page.click(f'[data-export="{what}"]')
        page.wait_for_function(f"window.studio.files['{what}']", timeout=60_000)
    files = page.evaluate("window.studio.files")
    svg = _download(server, files["svg"], tmp_path / "x.svg").read_text()
    assert svg.count("<circle") == dots2
    cfg = _download(server, files["toml"], tmp_path / "x.toml")
    npz = _download(server, files["npz"], tmp_path / "x.npz")
    again = tmp_path / "again.npz"
    assert main(["image", str(pic), "--config", str(cfg), "-o", str(again), "-q", "--no-config-file"]) == 0
    a, b = load_points(again), load_points(npz)
    for k in ("xy", "diameter", "id"):
        np.testing.assert_array_equal(a[k], b[k])
    page.click("#plotterbox summary")
    page.click("#plotbtn")
    page.wait_for_function("window.studio.plot", timeout=60_000)
    plot = page.evaluate("window.studio.plot")
    assert plot.startswith(f"{dots2} strokes on 297x210 mm") and plot.endswith("to plot")
    timing = page.evaluate("window.studio.timing")
    assert timing["firstUpdate"] is not None and timing["changeLatency"] is not None


def _clip(path, n=30, w=48, h=32):
    import imageio.v3 as iio

    y, x = np.mgrid[0:h, 0:w]
    frames = [np.repeat(((x + k) % w * 255 // w).astype(np.uint8)[..., None], 3, 2) for k in range(n)]
    iio.imwrite(path, np.stack(frames), fps=10, codec="libx264", macro_block_size=1)
    return path


def test_clip_scrub_preview_render_cancel(page, server, tmp_path):
    _, out = server
    page.set_input_files("#file", str(_clip(tmp_path / "clip.mp4")))
    page.wait_for_selector("#video:not([hidden])")
    _, gen = _wait_exact(page, -1)
    page.evaluate("s => { s.value = 12; s.dispatchEvent(new Event('change')); }",
                  page.query_selector("#scrub"))
    _wait_exact(page, gen)
    assert _dark_pixels(page) > 0
    page.fill("#span", "0.4")
    page.click("#preview")
    page.wait_for_function("window.studio.previewPlayed >= 4", timeout=120_000)
    page.wait_for_function("window.studio.render && window.studio.render.state === 'done'", timeout=60_000)
    page.click("#render")
    page.wait_for_function("window.studio.render && window.studio.render.kind === 'render' "
                           "&& window.studio.render.state === 'running'", timeout=60_000)
    page.click("#cancel")
    page.wait_for_function("window.studio.render.state === 'cancelled'", timeout=60_000)
    assert not list((out / "renders").glob("*/*.mp4"))  # a cancelled render leaves no video


def _count(pg, test: str) -> int:
    """Canvas pixels whose r, g, b satisfy the JS expression ``test``."""
    # after the next animation frame, when the page draws the latest update
    return pg.evaluate("""async () => {
        await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
        const c = document.getElementById('canvas');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;
        for (let i = 0; i < d.length; i += 4) { const r = d[i], g = d[i + 1], b = d[i + 2]; if (%s) n++; }
        return n; }""" % test)


CYAN = "r < 90 && g > 170 && b > 170"
MAGENTA = "g < 90 && r > 170 && b > 170"


def test_colour_inks_live_and_hidden_layers(page, tmp_path):
    from helpers import write_png

    # bands of cyan, magenta, yellow and grey: every CMYK ink has something to print
    h, w = 60, 96
    rgb = np.full((h, w, 3), 255, np.uint8)
    rgb[:, :24] = (40, 200, 220)
    rgb[:, 24:48] = (220, 60, 200)
    rgb[:, 48:72] = (240, 230, 40)
    rgb[:, 72:] = (90, 90, 90)
    pic = tmp_path / "bands.png"
    write_png(pic, rgb)
    page.select_option('[name="colour.colors"]', "cmyk")
    page.set_input_files("#file", str(pic))
    dots, _ = _wait_exact(page, -1)
    cli = tmp_path / "cmyk.npz"
    assert main(["image", str(pic), "--colors", "cmyk", "-o", str(cli), "-q", "--no-config-file"]) == 0
    assert dots == len(load_points(cli)["xy"])  # the live view ends on the command's colour dots
    assert page.evaluate("window.studio.inks.map(i => i.name)") == ["cyan", "magenta", "yellow", "black"]
    cyan, magenta = _count(page, CYAN), _count(page, MAGENTA)
    assert cyan > 20 and magenta > 20  # each ink in its own colour
    page.uncheck('[name="ink-cyan"]')
    assert _count(page, CYAN) == 0  # the hidden ink's pixels are gone
    assert _count(page, MAGENTA) >= magenta  # the others stay (where cyan overlapped them, purer)
    page.check('[name="ink-cyan"]')
    assert _count(page, CYAN) == cyan
    page.uncheck('[name="ink-magenta"]')
    page.click("#plotterbox summary")
    page.click("#plotbtn")
    page.wait_for_function("window.studio.plot", timeout=60_000)
    # the plotter preview has a pen per ink and leaves the hidden one out
    assert page.evaluate("""() => { const c = document.getElementById('plot');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let m = 0, y = 0;
        for (let i = 0; i < d.length; i += 4) { if (d[i] > 170 && d[i + 1] < 90 && d[i + 2] > 170) m++;
          if (d[i] > 170 && d[i + 1] > 170 && d[i + 2] < 90) y++; }
        return [m, y > 0]; }""") == [0, True]


def test_size_map_from_the_page_and_focus_picked_on_the_picture(page, tmp_path):
    from helpers import ramp, write_png

    pic = _picture(tmp_path / "radial.png")
    page.set_input_files("#file", str(pic))
    _, gen = _wait_exact(page, -1)
    # a bad file through the size map's picker: the field says why, the run goes on
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a picture at all")
    page.set_input_files("#sizemap", str(bad))
    page.wait_for_function("window.studio.errors['stipple.size_map']", timeout=30_000)
    assert "bad.png" in page.inner_text('.field[data-key="stipple.size_map"] .err')
    smap = tmp_path / "map.png"
    write_png(smap, ramp(36, 48))  # another size than the picture's: resized as the command does
    page.set_input_files("#sizemap", str(smap))
    page.wait_for_function("window.studio.sizeMap", timeout=30_000)
    assert page.input_value('[name="stipple.size_model"]') == "map"
    assert page.input_value('[name="stipple.size_map"]') == "map.png"
    dots, gen = _wait_exact(page, gen)
    cli = tmp_path / "map.npz"
    assert main(["image", str(pic), "--size-model", "map", "--size-map", str(smap), "-o", str(cli), "-q",
                 "--no-config-file"]) == 0
    assert dots == len(load_points(cli)["xy"])
    # the focus point of the radial model, clicked on the picture
    page.select_option('[name="stipple.size_model"]', "radial")
    dots, gen = _wait_exact(page, gen)
    page.click('.field[data-key="stipple.focus"] button')
    page.click("#canvas", position={"x": 20, "y": 50})
    fx, fy = map(float, page.input_value('[name="stipple.focus"]').split())
    assert abs(fx - 20) < 1 and abs(fy - 50) < 1  # picture pixels (the canvas may be drawn scaled)
    dots2, _ = _wait_exact(page, gen)
    cli = tmp_path / "focus.npz"
    assert main(["image", str(pic), "--size-model", "radial", "--focus", str(fx), str(fy), "-o", str(cli), "-q",
                 "--no-config-file"]) == 0
    assert dots2 == len(load_points(cli)["xy"]) != dots  # the point moved the small dots
