"""lbganim studio's server without a browser (Starlette's TestClient): the token, Host and
Origin checks, uploads that must fail with a message, the panel's table, a still run whose
points are the command's, and a render whose points files are the command's."""
from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx2")

from starlette.testclient import TestClient  # noqa: E402
from starlette.websockets import WebSocketDisconnect  # noqa: E402

from lbganim.cli import main  # noqa: E402
from lbganim.cli.studio import front_end  # noqa: E402
from lbganim.io.points import load_points  # noqa: E402
from lbganim.studio import engine as E  # noqa: E402
from lbganim.studio.server import Studio, create_app  # noqa: E402

HOST = "testserver"


@pytest.fixture
def studio(tmp_path):
    return Studio(tmp_path / "out", commands=front_end(), warm=False, max_upload=2_000_000,
                  max_pixels=4_000_000)


@pytest.fixture
def client(studio):
    with TestClient(create_app(studio, hosts=[HOST]), base_url=f"http://{HOST}") as c:
        yield c


def _png(path, w=48, h=40):
    import cv2

    y, x = np.mgrid[0:h, 0:w]
    img = (255 * (x + y) / (w + h)).astype(np.uint8)
    cv2.imwrite(str(path), img)
    return path


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _bomb() -> bytes:
    """A PNG whose header says 30000x30000 (900 megapixels) in a few hundred bytes."""
    ihdr = struct.pack(">IIBBBBB", 30000, 30000, 8, 0, 0, 0, 0)
    row = b"\0" + b"\0" * 30000
    idat = zlib.compress(row * 4, 9)  # the first rows only: the header is the point
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")


def test_token_is_needed_everywhere(client, studio):
    assert client.get("/").status_code == 403
    assert client.get("/api/params").status_code == 403
    assert client.get("/api/params?token=wrong").status_code == 403
    assert client.get("/static/app.js").status_code == 403
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/ws") as ws:
            ws.receive_text()
    r = client.get(f"/?token={studio.token}")
    assert r.status_code == 200 and "lbganim studio" in r.text
    # the page's cookie carries the token to its scripts
    assert client.get("/static/app.js").status_code == 200
    client.cookies.clear()
    assert client.get("/static/app.js").status_code == 403


def test_foreign_host_and_origin_are_refused(client, studio):
    t = studio.token
    assert client.get(f"/api/params?token={t}", headers={"host": "evil.example"}).status_code == 403
    assert client.get(f"/api/params?token={t}",
                      headers={"origin": "http://evil.example"}).status_code == 403
    assert client.get(f"/api/params?token={t}", headers={"origin": f"http://{HOST}"}).status_code == 200
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect(f"/ws?token={t}", headers={"origin": "http://evil.example"}) as ws:
            ws.receive_text()
    # a DNS name that points here is not this server's name (DNS rebinding)
    assert client.get(f"/api/params?token={t}", headers={"host": "127.0.0.1.nip.io:80"}).status_code == 403
    with client.websocket_connect(f"/ws?token={t}", headers={"origin": f"http://{HOST}"}) as ws:
        ws.send_text(json.dumps({"op": "hello"}))
        assert json.loads(ws.receive_text())["type"] == "hello"


@pytest.mark.parametrize("name,body,status,words", [
    ("broken.png", b"\x89PNG\r\n\x1a\n this is not a picture", 400, "cannot"),
    ("bomb.png", _bomb(), 400, "megapixels"),
    ("big.png", b"\0" * 2_100_000, 413, "MiB"),
    ("empty.png", b"", 400, "empty"),
])
def test_bad_uploads_give_a_message_and_the_server_stays_up(client, studio, name, body, status, words):
    t = studio.token
    r = client.post(f"/api/upload?name={name}&token={t}", content=body)
    assert r.status_code == status
    assert words in r.json()["error"]
    assert not any((studio.out / "inputs").iterdir())  # refused uploads are not kept
    assert client.get(f"/api/params?token={t}").status_code == 200


def test_panel_is_the_parameter_table(client, studio):
    from dataclasses import fields

    from lbganim import params as P

    groups = {g["section"]: g for g in client.get(f"/api/params?token={studio.token}").json()["groups"]}
    for g in (P.StippleParams, P.DensityParams, P.RenderParams, P.AnimateParams):
        got = {f["name"]: f for f in groups[g.section]["fields"]}
        assert set(got) == {f.name for f in fields(g)}
        for f in fields(g):
            d = f.default
            assert got[f.name]["default"] == (list(d) if isinstance(d, tuple) else d)
            assert got[f.name]["help"] == f.metadata["help"]
            assert got[f.name]["hi"] == f.metadata["hi"]
    assert groups["stipple"]["fields"][0]["name"] == "size"  # the common ones first


def _until_exact(ws, limit=400):
    msgs = []
    for _ in range(limit):
        m = ws.receive()
        if m.get("bytes") is not None:
            u = E.decode(m["bytes"])
            msgs.append(u)
            if u["kind"] == E.EXACT:
                return msgs
        elif m.get("text") is not None:
            j = json.loads(m["text"])
            assert j["type"] != "error", j
    raise AssertionError("no final update")


def test_still_run_streams_and_ends_on_the_commands_points(client, studio, tmp_path):
    pic = _png(tmp_path / "grad.png")
    t = studio.token
    info = client.post(f"/api/upload?name=grad.png&token={t}", content=pic.read_bytes()).json()
    with client.websocket_connect(f"/ws?token={t}") as ws:
        ws.send_text(json.dumps({"op": "set", "key": "stipple.size", "value": "-2"}))
        err = json.loads(ws.receive_text())
        assert err == {"type": "error", "key": "stipple.size", "message": "stipple.size must be > 0.0 (got -2.0)"}
        ws.send_text(json.dumps({"op": "set", "key": "stipple.points", "value": "1.5"}))
        err = json.loads(ws.receive_text())
        assert err["message"] == "argument --points: invalid int value: '1.5'"
        ws.send_text(json.dumps({"op": "open", "file": info["id"]}))
        assert json.loads(ws.receive_text())["type"] == "opened"
        first = _until_exact(ws)
        # streamed from the first iteration on: the dither start holds about the final count
        # already (from one point, --start-set point, the first frame held 2 dots)
        assert first[0]["kind"] == E.LIVE and abs(first[0]["n"] - first[-1]["n"]) <= 0.15 * first[-1]["n"]
        ws.send_text(json.dumps({"op": "set", "key": "stipple.size", "value": "3"}))
        warm = _until_exact(ws)
        assert warm[0]["kind"] == E.LIVE and warm[0]["generation"] > first[-1]["generation"]
        ws.send_text(json.dumps({"op": "export", "what": "toml"}))
        cfg = _file(ws, studio)
        ws.send_text(json.dumps({"op": "export", "what": "npz"}))
        npz = _file(ws, studio)
    final = warm[-1]
    out = tmp_path / "cli.npz"
    assert main(["image", str(pic), "--config", str(cfg), "-o", str(out), "-q"]) == 0
    cli, exported = load_points(out), load_points(npz)
    assert len(cli["xy"]) == final["n"]
    for k in ("xy", "diameter", "id"):
        np.testing.assert_array_equal(cli[k], exported[k])
    np.testing.assert_array_equal(cli["xy"].astype(np.float32), final["xy"])
    assert "size = 3.0" in cfg.read_text()


def _file(ws, studio):
    for _ in range(100):
        m = ws.receive()
        if m.get("text"):
            j = json.loads(m["text"])
            assert j["type"] != "error", j
            if j["type"] == "file":
                p = studio.out / "exports" / j["name"]
                assert p.is_file()
                return p
    raise AssertionError("no file")


def _clip(path, n=6, w=48, h=32):
    import imageio.v3 as iio

    frames = []
    for k in range(n):
        y, x = np.mgrid[0:h, 0:w]
        frames.append(np.repeat(((x + 2 * k) % w * 255 // w).astype(np.uint8)[..., None], 3, 2))
    iio.imwrite(path, np.stack(frames), fps=10, codec="libx264", macro_block_size=1)
    return path


def test_render_is_the_video_command(client, studio, tmp_path):
    clip = _clip(tmp_path / "clip.mp4")
    t = studio.token
    info = client.post(f"/api/upload?name=clip.mp4&token={t}", content=clip.read_bytes()).json()
    assert info["kind"] == "video" and info["frames"] == 6
    with client.websocket_connect(f"/ws?token={t}") as ws:
        ws.send_text(json.dumps({"op": "set", "key": "stipple.size", "value": "3"}))
        assert json.loads(ws.receive_text())["type"] == "ok"
        ws.send_text(json.dumps({"op": "open", "file": info["id"]}))
        _until_exact(ws)  # the first frame, stippled as a still
        ws.send_text(json.dumps({"op": "render"}))
        for _ in range(200):
            m = ws.receive()
            j = json.loads(m["text"]) if m.get("text") else {}
            assert j.get("type") != "error", j
            if j.get("type") == "render":
                cfg = studio.out / "renders" / j["config"]
                break
        # a second render while one runs: told plainly
        ws.send_text(json.dumps({"op": "render"}))
        for _ in range(200):
            m = ws.receive()
            if m.get("text") and json.loads(m["text"])["type"] == "error":
                assert "busy" in json.loads(m["text"])["message"]
                break
    # the tab is closed: the render goes on
    job = studio.jobs.job
    assert job.wait(120) == "done", job.message
    assert client.get(f"/api/render?token={t}").json()["state"] == "done"
    name = [o for o in job.status()["outputs"] if o.endswith(".mp4")][0]
    assert client.get(f"/api/render/files/{name}?token={t}").content[:12].find(b"ftyp") >= 0
    cli_dir = tmp_path / "cli_points"
    assert main(["video", str(clip), "--config", str(cfg), "--points-dir", str(cli_dir), "-q"]) == 0
    ours = sorted(job.points_dir.glob("frame_*.npz"))
    assert len(ours) == 6
    for p in ours:
        assert p.read_bytes() == (cli_dir / p.name).read_bytes(), p.name


def test_two_tabs_at_once(client, studio, tmp_path):
    pic = _png(tmp_path / "grad.png")
    t = studio.token
    info = client.post(f"/api/upload?name=grad.png&token={t}", content=pic.read_bytes()).json()
    with client.websocket_connect(f"/ws?token={t}") as a, client.websocket_connect(f"/ws?token={t}") as b:
        a.send_text(json.dumps({"op": "set", "key": "stipple.size", "value": "3"}))
        assert json.loads(a.receive_text())["type"] == "ok"
        for ws in (a, b):
            ws.send_text(json.dumps({"op": "open", "file": info["id"]}))
        ends = [_until_exact(ws)[-1]["n"] for ws in (a, b)]
    assert ends[0] > ends[1] > 0  # each tab its own values and run


def test_every_address_takes_ip_literals_only(studio):
    app = create_app(studio, hosts=["127.0.0.1:8765", "localhost:8765"], port=8765, any_ip=True)
    t = studio.token
    with TestClient(app, base_url="http://192.168.1.20:8765") as c:
        assert c.get(f"/api/params?token={t}").status_code == 200
        assert c.get(f"/api/params?token={t}", headers={"host": "192.168.1.20:9999"}).status_code == 403
        assert c.get(f"/api/params?token={t}", headers={"host": "evil.example:8765"}).status_code == 403
        assert c.get(f"/api/params?token={t}", headers={"origin": "http://10.0.0.1:8765"}).status_code == 403


def test_update_encoding_round_trips_each_dots_ink():
    rng = np.random.default_rng(3)
    xy, d = rng.random((7, 2)) * 50, rng.random(7) * 3
    ink = np.array([0, 0, 1, 3, 2, 2, 3], np.uint8)
    u = E.decode(E.encode(E.LIVE, 4, 9, xy, d, 0.25, 50, 40, ink=ink, inks=4))
    assert (u["kind"], u["generation"], u["iteration"], u["n"], u["inks"], u["width"], u["height"]) == \
        (E.LIVE, 4, 9, 7, 4, 50, 40)
    np.testing.assert_array_equal(u["xy"], xy.astype(np.float32))
    np.testing.assert_array_equal(u["diameter"], d.astype(np.float32))
    np.testing.assert_array_equal(u["ink"], ink)
    mono = E.encode(E.LIVE, 1, 1, xy, d, 0.0, 50, 40)
    assert len(mono) == E.HEADER.size + 12 * 7 and E.decode(mono)["inks"] == 0


def test_colour_run_and_size_map_upload(client, studio, tmp_path):
    import cv2

    t = studio.token
    rgb = np.zeros((30, 40, 3), np.uint8)
    rgb[:, :20] = (230, 200, 40)  # BGR: a cyan half and a red half
    rgb[:, 20:] = (40, 40, 220)
    cv2.imwrite(str(tmp_path / "two.png"), rgb)
    pic = client.post(f"/api/upload?name=two.png&token={t}", content=(tmp_path / "two.png").read_bytes()).json()
    smap = client.post(f"/api/upload?name=map.png&use=map&token={t}",
                       content=_png(tmp_path / "map.png").read_bytes()).json()
    assert smap["kind"] == "map"
    r = client.post(f"/api/upload?name=x.png&use=other&token={t}", content=b"x")
    assert r.status_code == 400 and "unknown upload use" in r.json()["error"]
    with client.websocket_connect(f"/ws?token={t}") as ws:
        ws.send_text(json.dumps({"op": "open", "file": smap["id"]}))  # a size map is not an input
        assert json.loads(ws.receive_text())["message"] == "unknown file: open it again"
        ws.send_text(json.dumps({"op": "set", "key": "colour.colors", "value": "cmyk"}))
        assert json.loads(ws.receive_text())["type"] == "ok"
        ws.send_text(json.dumps({"op": "open", "file": pic["id"]}))
        assert json.loads(ws.receive_text())["type"] == "opened"
        inks = json.loads(ws.receive_text())
        assert inks == {"type": "inks", "names": ["cyan", "magenta", "yellow", "black"],
                        "colours": ["#00ffff", "#ff00ff", "#ffff00", "#000000"]}
        last = _until_exact(ws)[-1]
        assert last["inks"] == 4
        cli = tmp_path / "two.npz"
        assert main(["image", str(tmp_path / "two.png"), "--colors", "cmyk", "-o", str(cli), "-q",
                     "--no-config-file"]) == 0
        want = load_points(cli)
        np.testing.assert_array_equal(last["ink"], want["ink"])  # each dot's ink, the command's
        np.testing.assert_allclose(last["xy"], want["xy"].astype(np.float32))
        assert json.loads(ws.receive_text())["type"] == "done"
        ws.send_text(json.dumps({"op": "export", "what": "npz"}))  # the colour still's writers
        got = load_points(_file(ws, studio))
        for k in ("xy", "diameter", "id", "ink", "inks"):
            np.testing.assert_array_equal(got[k], want[k])
        ws.send_text(json.dumps({"op": "export", "what": "svg"}))
        assert _file(ws, studio).read_text().count('inkscape:groupmode="layer"') == 4
        ws.send_text(json.dumps({"op": "size_map", "file": pic["id"]}))  # an input is not a size map
        assert "unknown size map" in json.loads(ws.receive_text())["message"]
        ws.send_text(json.dumps({"op": "size_map", "file": smap["id"]}))
        msgs = [json.loads(ws.receive_text()) for _ in range(2)]
        assert msgs[0] == {"type": "ok", "key": "stipple.size_map"}
        assert msgs[1] == {"type": "size_map", "name": "map.png", "width": 48, "height": 40}
        warm = _until_exact(ws)
        ws.send_text(json.dumps({"op": "export", "what": "toml"}))
        cfg = _file(ws, studio).read_text()
    assert 'size_model = "map"' in cfg and "map.png" in cfg
    assert warm[-1]["inks"] == 4
