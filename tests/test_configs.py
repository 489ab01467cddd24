"""The presets in configs/ load, and default.toml says what the defaults are."""
from pathlib import Path

import pytest

from lbganim import params as P

CONFIGS = sorted((Path(__file__).parent.parent / "configs").glob("*.toml"))


def test_there_are_presets():
    assert {"default", "fine", "coarse", "variable-size", "video"} <= {c.stem for c in CONFIGS}


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_preset_builds_every_group(path):
    data = P.read_toml(path)
    for section, values in data.items():
        P.build(P.GROUPS[section], values)


def test_default_preset_is_the_defaults():
    data = P.read_toml(next(c for c in CONFIGS if c.stem == "default"))
    for section, values in data.items():
        group = P.GROUPS[section]
        assert P.build(group, values) == group(), f"[{section}] differs from the built-in defaults"


def test_saved_config_reads_back():
    groups = [P.StippleParams(size=2.5, focus=(3.0, 4.0)), P.DensityParams(gamma=1.5)]
    text = P.to_toml(groups, header="test")
    import tomllib

    data = tomllib.loads(text)
    assert P.build(P.StippleParams, data["stipple"]) == groups[0]
    assert P.build(P.DensityParams, data["density"]) == groups[1]


def test_every_preset_reads_from_plain_python():
    """Every group is in the table once params is imported (it once needed animate and the CLI)."""
    import subprocess
    import sys

    code = ("import sys; from lbganim import params as P; "
            "[P.read_toml(p) for p in sys.argv[1:]]; "
            "assert 'lbganim.video.animate' not in sys.modules and 'lbganim.cli' not in sys.modules")
    r = subprocess.run([sys.executable, "-c", code, *map(str, CONFIGS)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_groups_importable_from_their_old_homes():
    from lbganim.video.animate import AnimateParams
    from lbganim.cli.mandelbrot import MandelbrotParams

    assert AnimateParams is P.AnimateParams and MandelbrotParams is P.MandelbrotParams


def test_line_px_bound_is_the_renderers():
    """One bound: a value the table accepts is one the Mandelbrot renderer accepts."""
    from lbganim.mandelbrot import render_density, zoom_view

    hi = next(f for f in P.dataclasses.fields(P.MandelbrotParams) if f.name == "line_px").metadata["hi"]
    view = zoom_view(0, zoom=1.02, out_w=16, out_h=9)
    assert render_density(view, line_px=hi).shape == (9, 16)
    with pytest.raises(P.LbganimError, match="line_px"):
        P.MandelbrotParams(line_px=hi + 1)
    with pytest.raises(P.LbganimError, match="line_px"):
        render_density(view, line_px=hi + 1)


@pytest.mark.parametrize("text", ["a\x01b", "tab\tquote\"back\\slash", "new\nline", "del\x7f", "é ü 字"])
def test_any_string_is_escaped_in_the_saved_config(text):
    import tomllib

    sp = P.StippleParams(size_model="map", size_map=text)
    back = tomllib.loads(P.to_toml([sp], header=f"lbganim image {text}"))
    assert P.build(P.StippleParams, back["stipple"]) == sp
