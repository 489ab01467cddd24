"""``lbganim studio`` as a process: the address is the first line of standard output, a
host other than 127.0.0.1 is warned about, Ctrl-C ends it with status 130 and one line,
and its temporary folder is gone."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

ROOT = Path(__file__).resolve().parents[1]


def test_studio_process_prints_its_address_and_stops_clean(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(tmp))
    proc = subprocess.Popen([sys.executable, "-m", "lbganim", "studio", "--no-browser", "--port", "0",
                             "--host", "0.0.0.0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=ROOT)
    try:
        line = proc.stdout.readline()
        assert line.startswith("studio: http://127.0.0.1:") and "/?token=" in line, line
        url = line.split(" ", 1)[1].strip()
        base, token = url.split("/?token=")
        assert len(list(tmp.iterdir())) == 1  # its folder
        with urllib.request.urlopen(url) as r:
            assert r.status == 200
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(base + "/api/params")
        assert e.value.code == 403
        e.value.close()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    lines = err.strip().splitlines()
    assert lines[-1] == "lbganim studio: stopped"
    assert len(lines) == 2 and "warning" in lines[0] and "0.0.0.0" in lines[0]
    assert list(tmp.iterdir()) == []  # nothing left behind
