"""The benchmark report (docs/benchmarks.md): a well-formed file from given sections, the
commit's dirty mark, and `lbganim bench --report` collecting what a part prints. No timing."""
import subprocess

import pytest

from lbganim.bench import report as R
from lbganim.cli import main


def _report(**kw):
    m = R.Machine(cpu="Test CPU @ 1 GHz", cores=4, usable=2, load_before=(0.1, 0.2, 0.3),
                  load_after=(0.4, 0.5, 0.6))
    base = dict(date="2026-01-02 03:04:05 UTC", machine=m, commit="abc123+dirty",
                command="lbganim bench --quick --report docs/benchmarks.md",
                sections=[("Still images", "1. one iteration\n   a  b\n   1  2\n"),
                          ("Video", "clip  fps\nroad  1.0\n")])
    base.update(kw)
    return R.Report(**base)


def test_render_is_well_formed():
    text = R.render(_report(notes=["Generated under load."]))
    lines = text.splitlines()
    assert lines[0] == "# Benchmarks"
    assert "> Generated under load." in lines[:4]
    for needle in ("- date: 2026-01-02 03:04:05 UTC", "Test CPU @ 1 GHz, 4 cores (2 usable)",
                   "0.10 / 0.20 / 0.30 before, 0.40 / 0.50 / 0.60 after",
                   "- commit: `abc123+dirty`", "`lbganim bench --quick --report docs/benchmarks.md`"):
        assert needle in text
    assert [x for x in lines if x.startswith("## ")] == ["## Still images", "## Video"]
    assert text.count("```text") == 2 and text.count("```") == 4  # every block closed
    block = text.split("## Video\n\n```text\n")[1].split("\n```")[0]
    assert block == "clip  fps\nroad  1.0"


def test_backticks_in_a_section_do_not_close_its_block():
    text = R.render(_report(sections=[("X", "a ``` b")]))
    assert "````text\na ``` b\n````" in text


def test_notes_for_load_and_quick():
    busy = R.Machine(cpu="c", cores=2, usable=2, load_before=(3.0, 2.0, 1.0))
    quiet = R.Machine(cpu="c", cores=2, usable=2, load_before=(0.2, 0.2, 0.2))
    assert any("under load" in n for n in R.notes_for(busy, False))
    assert R.notes_for(quiet, False) == []
    assert any("--quick" in n for n in R.notes_for(quiet, True))


def test_write_is_atomic_and_complete(tmp_path):
    path = tmp_path / "docs" / "benchmarks.md"
    R.write(path, _report())
    assert path.read_text() == R.render(_report())
    assert sorted(p.name for p in path.parent.iterdir()) == ["benchmarks.md"]  # no .part left


def _git(root, *args):
    subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True)


def test_commit_marks_a_dirty_tree_but_not_the_report(tmp_path):
    assert R.commit(tmp_path).startswith("unknown")
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "benchmarks.md").write_text("old\n")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    report = tmp_path / "benchmarks.md"
    assert R.commit(tmp_path, exclude=[report]) == head
    report.write_text("new\n")  # the report itself does not make the tree dirty
    assert R.commit(tmp_path, exclude=[report]) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert R.commit(tmp_path, exclude=[report]) == head + "+dirty"


def test_bench_report_collects_each_part(tmp_path, monkeypatch, capsys):
    from lbganim.bench import mandelbrot

    monkeypatch.setattr(mandelbrot, "run", lambda quick=False: print(f"zoom table quick={quick}"))
    path = tmp_path / "bench.md"
    assert main(["bench", "--quick", "--only", "mandelbrot", "--report", str(path)]) == 0
    assert "zoom table quick=True" in capsys.readouterr().out  # still printed
    text = path.read_text()
    assert "## Mandelbrot zoom\n\n```text\nzoom table quick=True\n```" in text
    assert "`lbganim bench --quick --only mandelbrot --report " in text


def test_bench_report_not_written_when_a_part_fails(tmp_path, monkeypatch):
    from lbganim.bench import mandelbrot

    def fail(quick=False):
        print("half a table")
        raise RuntimeError("boom")

    monkeypatch.setattr(mandelbrot, "run", fail)
    path = tmp_path / "bench.md"
    path.write_text("previous\n")
    with pytest.raises(RuntimeError):
        main(["bench", "--only", "mandelbrot", "--report", str(path)])
    assert path.read_text() == "previous\n"


def test_bench_report_needs_markdown(tmp_path, capsys):
    assert main(["bench", "--only", "mandelbrot", "--report", str(tmp_path / "b.txt")]) == 2
    assert "--report must name a .md file" in capsys.readouterr().err
