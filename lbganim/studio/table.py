"""The studio's panel, from the one parameter table (:mod:`lbganim.params`): the same
names, groups, bounds, defaults and help as the CLI flags and the TOML files, and values
checked by the same code, so a bad value gets the message the command would give."""
from __future__ import annotations

from dataclasses import fields

from .. import params as P
from ..errors import LbganimError


def groups() -> list[type[P.ParamGroup]]:
    """The groups of ``lbganim image`` (in its order), then the animation's."""
    from ..colour import ColourParams
    from ..plotter import PlotterParams

    return [P.StippleParams, P.DensityParams, P.RenderParams, ColourParams, PlotterParams,
            P.AnimateParams]


#: the values shown first in each group (the rest are folded away); only an order, the
#: parameters themselves are the table's
COMMON = {
    "stipple": ("size", "size_model", "size_min", "size_max", "points", "focus", "size_map", "seed"),
    "density": ("gamma", "invert"),
    "render": ("dot_scale",),
    "colour": ("colors", "palette"),
    "plotter": ("plotter", "page", "margin", "pen_width"),
    "animate": ("frame_iterations", "flow"),
}


def _flag(f) -> str:
    return "--" + (f.metadata.get("flag") or f.name).replace("_", "-")


def describe() -> list[dict]:
    """The table as JSON for the page: one entry per group, one per field."""
    out = []
    for g in groups():
        common = COMMON.get(g.section, ())
        items = []
        for f in fields(g):
            m = f.metadata
            default = f.default
            items.append(dict(name=f.name, key=f"{g.section}.{f.name}", flag=_flag(f), kind=P._kind(f),
                              default=list(default) if isinstance(default, tuple) else default,
                              lo=m["lo"], hi=m["hi"], gt=m["gt"], choices=m["choices"],
                              nargs=m["nargs"], help=m["help"], common=f.name in common))
        items.sort(key=lambda i: (not i["common"], common.index(i["name"]) if i["common"] else 0))
        out.append(dict(section=g.section, doc=(g.__doc__ or "").strip().split("\n")[0], fields=items))
    return out


def _field(section: str, name: str):
    for g in groups():
        if g.section == section:
            for f in fields(g):
                if f.name == name:
                    return g, f
    raise LbganimError(f"unknown parameter {section}.{name}")


def parse(section: str, name: str, value):
    """A value from the page as the CLI would read it: text through the flag's type
    (argparse's message on a bad one), ``None`` or "" for the default."""
    g, f = _field(section, name)
    kind = P._kind(f)
    if value is None or value == "" or value == []:
        return None
    if kind == "bool":
        if isinstance(value, bool):
            return value
        raise LbganimError(f"argument {_flag(f)}: expected on or off (got {value!r})")
    if kind == "tuple":
        parts = value if isinstance(value, list) else str(value).replace(",", " ").split()
        try:
            vals = [float(v) for v in parts]
        except (TypeError, ValueError):
            bad = next(v for v in parts if not _is_float(v))
            raise LbganimError(f"argument {_flag(f)}: invalid float value: {bad!r}") from None
        n = f.metadata.get("nargs")
        if n and len(vals) != n:
            raise LbganimError(f"argument {_flag(f)}: expected {n} arguments")
        return vals
    typ = {"int": int, "float": float, "str": str}[kind]
    try:
        v = typ(value) if not isinstance(value, str) or kind == "str" else typ(value.strip())
    except (TypeError, ValueError):
        raise LbganimError(f"argument {_flag(f)}: invalid {kind} value: {str(value)!r}") from None
    if kind == "int" and isinstance(value, float) and value != v:
        raise LbganimError(f"argument {_flag(f)}: invalid int value: {str(value)!r}")
    choices = f.metadata.get("choices")
    if choices and v not in choices:
        raise LbganimError(f"argument {_flag(f)}: invalid choice: {v!r} "
                           f"(choose from {', '.join(repr(c) for c in choices)})")
    return v


def _is_float(v) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def build(values: dict[str, dict]) -> dict[str, P.ParamGroup]:
    """Every group from the page's values (defaults < values), checked by the table."""
    return {g.section: P.build(g, values.get(g.section)) for g in groups()}


def to_toml(built: dict[str, P.ParamGroup], sections, header: str) -> str:
    """The config file of ``sections`` (the command's own writer)."""
    return P.to_toml([built[s] for s in sections], header=header)


#: the sections ``lbganim image`` saves, and ``lbganim video`` (black ink; the colour
#: group only when inks are set, as the command writes it)
IMAGE_SECTIONS = ("stipple", "density", "render", "colour", "plotter")
VIDEO_SECTIONS = ("animate", "stipple", "density", "render")
