"""Parameter groups: one table of defaults, bounds and help for the config files and CLI.

Every group is a frozen dataclass whose fields carry their bounds and help text in the
field metadata (:func:`option`). The same table drives the checks on construction, the
TOML loader (``configs/*.toml``, one ``[section]`` per group) and the CLI flags, so a
default or a bound is written once. Precedence: CLI > config file > defaults.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .errors import LbganimError


def option(default, *, lo=None, hi=None, gt=None, choices=None, help="", flag=None, nargs=None,
           decimal=False):
    """A dataclass field with its bounds (``lo <= v <= hi``, ``v > gt``) and CLI help.

    ``decimal``: a number that may also be given as a decimal string of any length and
    exponent (kept as the exact text; numbers stay floats)."""
    meta = dict(lo=lo, hi=hi, gt=gt, choices=choices, help=help, flag=flag, nargs=nargs,
                decimal=decimal)
    return field(default=default, metadata=meta)


def _check(group: str, f: dataclasses.Field, value):
    m = f.metadata
    name = f"{group}.{f.name}"
    if value is None:
        return
    if isinstance(value, tuple):
        for v in value:
            _check_scalar(name, m, v)
        return
    _check_scalar(name, m, value)


def _check_scalar(name, m, value):
    if isinstance(value, str) and m.get("decimal"):
        from .mandelbrot.deep import parse_decimal

        value = parse_decimal(value, name)  # compared exactly below
    if isinstance(value, float) and not math.isfinite(value):
        raise LbganimError(f"{name} must be a finite number (got {value})")
    if m["choices"] is not None and value not in m["choices"]:
        raise LbganimError(f"unknown {name} {value!r} (choose from {', '.join(map(str, m['choices']))})")
    if m["gt"] is not None and not value > m["gt"]:
        raise LbganimError(f"{name} must be > {m['gt']} (got {value})")
    if m["lo"] is not None and value < m["lo"]:
        raise LbganimError(f"{name} must be >= {m['lo']} (got {value})")
    if m["hi"] is not None and value > m["hi"]:
        raise LbganimError(f"{name} must be <= {m['hi']} (got {value})")


def _kind(f: dataclasses.Field) -> str:
    """The field's base type from its annotation: bool, int, float, tuple or str."""
    t = str(f.type)
    for kind in ("bool", "int", "float", "tuple", "str"):
        if t.startswith(kind):
            return kind
    raise TypeError(f"unsupported parameter type {t}")


def _coerce(group: str, f: dataclasses.Field, value):
    """Convert a TOML/CLI value to the field's type, with a message naming the key."""
    if value is None:
        return None
    kind = _kind(f)
    ok = True
    if kind == "bool":
        ok = isinstance(value, bool)
    elif kind == "int":
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind == "float":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
        if not ok and f.metadata.get("decimal") and isinstance(value, str):
            ok, value = True, _decimal_text(group, f, value)
    elif kind == "tuple":
        n = f.metadata.get("nargs")
        dec = f.metadata.get("decimal")
        ok = (isinstance(value, (tuple, list)) and (n is None or len(value) == n)
              and all((isinstance(v, (int, float)) and not isinstance(v, bool))
                      or (dec and isinstance(v, str)) for v in value))
        value = tuple(_decimal_text(group, f, v) if isinstance(v, str) else float(v)
                      for v in value) if ok else value
    else:
        ok = isinstance(value, str)
    if not ok:
        raise LbganimError(f"{group}.{f.name} has the wrong type (got {value!r})")
    return value


def _decimal_text(group, f, text):
    """The exact text of a decimal given as a string (checked: a finite number)."""
    from .mandelbrot.deep import parse_decimal

    parse_decimal(text, f"{group}.{f.name}")
    return text.strip()


class ParamGroup:
    """Mixin: validation from field metadata, and conversion to/from plain dicts."""

    section: str = ""

    def __post_init__(self):
        for f in fields(self):
            v = _coerce(self.section, f, getattr(self, f.name))
            object.__setattr__(self, f.name, v)
            _check(self.section, f, v)
        self._check_together()

    def _check_together(self):
        pass

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)


SIZE_MODELS = ("constant", "greyscale", "variance", "radial", "map")


@dataclass(frozen=True)
class StippleParams(ParamGroup):
    """The LBG algorithm and the dot size model (paper sections 3.3, 3.4, 4.1, 4.2)."""

    section = "stipple"
    size: float = option(4.0, gt=0.0, hi=1000.0, help="dot diameter in input pixels (size model 'constant')")
    size_model: str = option("constant", choices=SIZE_MODELS,
                             help="how each dot's size is chosen: " + ", ".join(SIZE_MODELS))
    size_min: float = option(2.0, gt=0.0, hi=1000.0, help="smallest dot diameter of the adaptive size models")
    size_max: float = option(5.0, gt=0.0, hi=1000.0, help="largest dot diameter of the adaptive size models")
    variance_lambda: float = option(0.3, gt=0.0, hi=100.0,
                                    help="lambda of the variance model s = lerp(sqrt(lambda/Var), min, max), "
                                         "Var a cell's darkness variance relative to the whole image's")
    focus: tuple | None = option(None, nargs=2, help="focus point X Y in pixels of the radial model (default: centre)")
    radius: float | None = option(None, gt=0.0, help="distance in pixels over which radial dots grow (default: half diagonal)")
    size_map: str | None = option(None, help="image whose brightness (0..1) sets the dot size of the 'map' model")
    points: int = option(0, lo=0, hi=10_000_000, help="target number of dots (0: let the dot size decide); with colour inks "
                                                          "the total over the inks, split by their ink "
                                                          "(stills only: a colour video refuses it)")
    lower: float = option(0.7, lo=0.0, help="remove threshold T_l (times the dot's ink) at the first iteration")
    upper: float = option(1.3, gt=0.0, help="split threshold T_u (times the dot's ink) at the first iteration")
    lower_end: float = option(0.45, lo=0.0, help="T_l after the hysteresis ramp")
    upper_end: float = option(1.55, gt=0.0, help="T_u after the hysteresis ramp")
    ramp_iterations: int = option(50, lo=1, hi=100_000, help="iterations over which the hysteresis widens")
    max_iterations: int = option(50, lo=1, hi=100_000, help="iteration limit of the split/remove phase")
    tolerance: float = option(0.001, lo=0.0, hi=1.0,
                              help="converged when at most this share of the points split or were removed")
    refine_iterations: int = option(6, lo=0, hi=100_000,
                                    help="iterations at the narrow refine band after convergence (tone accuracy), "
                                         "after the point start or given points")
    settle_iterations: int = option(4, lo=0, hi=100_000,
                                    help="iterations at the settle band after refining "
                                         "(evens out the refine's churn: blue-noise spectrum)")
    refine_lower: float = option(0.85, lo=0.0, help="T_l of the refine iterations")
    refine_upper: float = option(1.15, gt=0.0, help="T_u of the refine iterations")
    refine_fraction: float = option(0.5, gt=0.0, hi=1.0,
                                    help="share of the refine's split/remove candidates that change "
                                         "(a seeded coin per cell; 1: all, which can make a flat area "
                                         "flip all at once)")
    settle_lower: float = option(0.7, lo=0.0, help="T_l of the settle iterations")
    settle_upper: float = option(1.3, gt=0.0, help="T_u of the settle iterations")
    relax_iterations: int = option(2, lo=0, hi=1000, help="final iterations that only move points (no split/remove)")
    balance: bool = option(True, help="after convergence, split/remove the most off cells so ink matches the tone")
    start_set: str = option("dither", choices=("dither", "point"),
                            help="starting set: 'dither' (error diffusion of the density, about the expected "
                                 "dot count) or 'point' (initial_points random points, the paper's single point)")
    dither_ramp_start: int = option(25, lo=0, hi=100_000,
                                    help="hysteresis iteration the dither start begins at (0: the narrowest band)")
    dither_refine_iterations: int = option(2, lo=0, hi=100_000,
                                           help="refine iterations after the dither start (refine_iterations: "
                                                "after the point start or given points)")
    initial_points: int = option(1, lo=1, hi=10_000_000, help="random initial points of the 'point' start")
    seed: int = option(0, lo=0, hi=2**63 - 1, help="random seed (starting set, split jitter)")
    supersampling: int = option(2, lo=1, hi=8, help="scanlines per pixel row in the cell integration")

    def _check_together(self):
        if self.lower >= self.upper:
            raise LbganimError(f"stipple.lower ({self.lower}) must be below stipple.upper ({self.upper})")
        if self.lower_end >= self.upper_end:
            raise LbganimError(f"stipple.lower_end ({self.lower_end}) must be below stipple.upper_end ({self.upper_end})")
        if self.refine_lower >= self.refine_upper:
            raise LbganimError(f"stipple.refine_lower ({self.refine_lower}) must be below stipple.refine_upper ({self.refine_upper})")
        if self.settle_lower >= self.settle_upper:
            raise LbganimError(f"stipple.settle_lower ({self.settle_lower}) must be below stipple.settle_upper ({self.settle_upper})")
        if self.size_min > self.size_max:
            raise LbganimError(f"stipple.size_min ({self.size_min}) must not exceed stipple.size_max ({self.size_max})")
        if self.size_model == "map" and not self.size_map:
            raise LbganimError("size model 'map' needs stipple.size_map (an image file)")

    def hysteresis(self, iteration: int) -> tuple[float, float]:
        """(T_l, T_u) at ``iteration``: linear from the start band to the end band."""
        t = min(iteration / self.ramp_iterations, 1.0)
        return (self.lower + t * (self.lower_end - self.lower),
                self.upper + t * (self.upper_end - self.upper))

    def size_key(self):
        """The parameters that define dot sizes: a change restarts the hysteresis (4.1)."""
        return (self.size, self.size_model, self.size_min, self.size_max, self.variance_lambda,
                self.focus, self.radius, self.size_map)


@dataclass(frozen=True)
class DensityParams(ParamGroup):
    """From an image to the darkness map (docs/formats.md: density and ink)."""

    section = "density"
    epsilon: float = option(0.01, gt=0.0, hi=1.0, help="minimal darkness, so white areas still get sparse dots")
    gamma: float = option(1.0, gt=0.0, hi=10.0, help="darkness = (1 - grey) ** gamma")
    invert: bool = option(False, help="stipple the light parts instead (darkness = grey)")


@dataclass(frozen=True)
class RenderParams(ParamGroup):
    """Raster and vector output."""

    section = "render"
    scale: float = option(1.0, gt=0.0, hi=16.0, help="PNG pixels per input pixel")
    dot_scale: float = option(1.0, gt=0.0, hi=10.0, help="drawn diameter / ink diameter (shrink dots to inspect)")
    # the drawing style (lbganim.styles): what each dot is drawn as, its ink kept
    style: str = option("dots", help="what each dot is drawn as: dots, dashes (short strokes along the "
                                     "picture's contours), a built-in glyph (square, triangle, star, "
                                     "cross, hexagon, ring), glyph:FILE.svg (a one-path SVG symbol), "
                                     "or line (one closed line through all dots)")
    stroke_orientation: str = option("structure", help="direction of dashes and glyphs: structure "
                                     "(along the contours of the darkness), cell (the dot's Voronoi "
                                     "cell's long axis), random (fixed per dot), or an angle in degrees")
    dash_ratio: float = option(3.0, lo=1.0, hi=20.0, help="length / width of a dash where there is room (1: a "
                                                           "round dot); in dark tone dashes are shorter, to fit their cells")

    def _check_together(self):
        if self.style != "dots" or self.stroke_orientation != "structure":
            from .styles import check_style

            check_style(self.style, self.stroke_orientation)  # a one-line error before any work


#: optical flow methods (lbganim.flow implements them)
FLOW_METHODS = ("dis-ultrafast", "dis-fast", "dis-medium", "farneback", "tvl1")


@dataclass(frozen=True)
class AnimateParams(ParamGroup):
    """Per-frame stippling of an animation."""

    section = "animate"
    frame_iterations: int = option(4, lo=1, hi=10, help="LBG iterations per frame after the first")
    camera_iterations: int = option(3, lo=0, hi=10,
                                    help="LBG iterations of a frame where most of the picture moves (a moving "
                                         "camera, a zoom), with camera_overrelax (0: frame_iterations)")
    camera_overrelax: float = option(1.5, lo=1.0, hi=1.9,
                                     help="where the camera moves, a frame's kept dots move this many times the "
                                          "way to their centroids (over-relaxed Lloyd steps: the same tone in "
                                          "fewer iterations)")
    fast_motion: float = option(1.0, lo=0.0, hi=100.0,
                                help="where a filmed camera moves (an optical flow), a frame gets one more "
                                     "iteration for every this many dot spacings its dots moved (the median), "
                                     "up to 5 in all: the new picture a fast pan brings in keeps up with a "
                                     "still's tone (0: camera_iterations always)")
    frame_relax: int = option(0, lo=0, hi=10, help="relaxation-only iterations closing each frame")
    frame_balance: bool = option(True, help="the last-but-one split/remove iteration of a frame also splits/removes "
                                            "the most off (active) cells until the ink matches the tone "
                                            "(else a zoom or a fade drifts off it)")
    frame_lower: float = option(0.45, lo=0.0, help="fixed remove threshold T_l of frames after the first")
    frame_upper: float = option(1.55, gt=0.0, help="fixed split threshold T_u of frames after the first")
    static_lower: float = option(0.2, lo=0.0,
                                 help="remove threshold T_l of a frame where the camera is still (most of the "
                                      "picture does not move): births and deaths there are the tone rule's, "
                                      "where a neighbourhood is off, not a single cell's that a mover "
                                      "covered or uncovered")
    static_upper: float = option(2.5, gt=0.0, help="split threshold T_u of a frame where the camera is still")
    static_step: float = option(1.0, gt=0.0, hi=1.0,
                                help="where the camera is still, a frame's kept dots move this share of the "
                                     "way to their centroids (damped Lloyd steps: the still dots beside a "
                                     "mover are pulled to and fro less, crowds flicker less; slow pans "
                                     "over smooth pictures drift more; 1: plain Lloyd steps)")
    static_balance: float = option(0.04, lo=0.0, hi=1.0,
                                   help="a frame where the camera is still balances the count (frame_balance) "
                                        "only by what it is off by beyond this share of the tone's count: "
                                        "a slow exposure drift is followed, and the cells that movers "
                                        "cover and uncover do not set off deaths around them (0: exactly; "
                                        "1: no balance)")
    frame_fraction: float = option(1.0, gt=0.0, hi=1.0,
                                   help="share of the band's split/remove candidates that change per "
                                        "frame iteration (a seeded coin per cell)")
    tone_tolerance: float = option(0.05, lo=0.0, hi=1.0,
                                   help="births/deaths where a neighbourhood's mass/ink ratio is off by "
                                        "more than this (the tone follows the content)")
    tone_gain: float = option(0.5, lo=0.0, hi=1.0,
                              help="share of a neighbourhood's tone error corrected per iteration "
                                   "(0: no tone-driven births and deaths)")
    tone_radius: float = option(1.75, gt=0.0, hi=20.0,
                                help="blur of the regional tone, in dot spacings")
    tone_wake: float = option(0.08, lo=0.0, hi=1.0,
                              help="a place whose darkness changed by more than this share of itself "
                                   "since it was last worked on is worked on (0: the grey change test "
                                   "alone)")
    still_frames: int = option(8, lo=1, hi=255,
                               help="where the picture did not change (a place's grey within "
                                    "change_threshold of its recent mean, no flow), the tone wake reads "
                                    "the darkness of its mean over about this many frames, so a camera's "
                                    "sensor noise wakes no dots (1: each frame's own grey)")
    tone_repair: float = option(0.1, lo=0.0, hi=1.0,
                                help="a place whose neighbourhood's mass/ink ratio is off by more than "
                                     "this is worked on in the next frame, where the tone rule brings it "
                                     "within tone_tolerance (0: only where the picture changed)")
    active_set: bool = option(True, help="iterate only where the picture changed (else every cell of "
                                         "every frame)")
    flow_threshold: float = option(0.25, lo=0.0, hi=100.0,
                                   help="flow below this many pixels is noise: the dots stay put")
    motion_noise: float = option(0.024, lo=0.0, hi=1.0,
                                 help="grey change (0..1, blurred over 1.5 px) between two frames below "
                                      "which a place did not move: the flow there is noise and the dots "
                                      "stay (0: follow the flow everywhere)")
    motion_grow: float = option(1.0, lo=0.0, hi=20.0,
                                help="the places that show motion are closed by a disc of this many dot "
                                     "spacings: the flow is also kept in their holes and gaps (the uniform "
                                     "inside of a moving object), not in a rim around them")
    snap: bool = option(True, help="a dot whose frame iterations moved it less than move_threshold "
                                   "returns to where the flow put it (converged areas keep still)")
    change_threshold: float = option(0.03, gt=0.0, hi=1.0,
                                     help="grey change (0..1, averaged over half a dot spacing) since a "
                                          "place was last worked on that makes it active")
    move_threshold: float = option(0.1, lo=0.0, hi=100.0,
                                   help="a dot moved more than this many dot spacings beyond the flow "
                                        "keeps its neighbourhood active in the next frame (a Lloyd step "
                                        "of a converged still moves dots less than 0.07)")
    active_grow: float = option(1.5, lo=0.0, hi=20.0,
                                help="the active set grows by this many dot spacings (the neighbours)")
    freeze_threshold: float = option(0.02, lo=0.0, hi=1.0,
                                     help="an active cell whose dot moved less than this many dot spacings "
                                          "in a frame iteration, kept its dot and has no neighbour that moved "
                                          "more, is not computed again in that frame (0: every active cell "
                                          "every iteration)")
    flow: str = option("dis-fast", choices=FLOW_METHODS, help="optical flow method")
    flow_scale: float = option(0.0, lo=0.0, hi=1.0,
                               help="compute the flow at this fraction of the resolution (0: automatic, "
                                    "1/k for the largest whole k that keeps the flow at least 320 px wide: "
                                    "1 below 640 px, 1/2 at 768x576, 1/4 at 1280x720, 1/6 at 1920x1080)")
    scene_cut: float = option(0.04, gt=0.0, hi=1.0,
                              help="cut score (0..1: mean grey change that motion of a thumbnail pixel "
                                   "cannot explain, see lbganim.video.shots) that marks a scene cut")
    scene_cut_ratio: float = option(4.0, gt=1.0, hi=1000.0,
                                    help="... and how many times the recent median it must exceed")

    def _check_together(self):
        if self.frame_lower >= self.frame_upper:
            raise LbganimError(f"animate.frame_lower ({self.frame_lower}) must be below "
                               f"animate.frame_upper ({self.frame_upper})")
        if self.static_lower >= self.static_upper:
            raise LbganimError(f"animate.static_lower ({self.static_lower}) must be below "
                               f"animate.static_upper ({self.static_upper})")


#: picture sides the Mandelbrot zoom accepts
MANDELBROT_SIDES = (8, 8192)


@dataclass(frozen=True)
class MandelbrotParams(ParamGroup):
    """The zoom: target, depth per frame, frame count and picture size; the density's look.

    These bounds are the only ones: :func:`lbganim.mandelbrot.render_density` checks its
    arguments against this table too.
    """

    section = "mandelbrot"
    center: tuple = option((-0.7756837680090538, 0.1364673682946901), nargs=2, decimal=True,
                           help="zoom target RE IM (decimals of any length), kept at the "
                                "picture's centre")
    start_width: float = option(0.04, gt=0.0, decimal=True,
                                help="complex-plane width of frame 0 (4.5 shows the whole set)")
    end_width: float | None = option(None, gt=0.0, decimal=True,
                                     help="width of the last frame: sets the frame count "
                                          "(the first frame at or below it is the last)")
    zoom: float = option(1.025, gt=1.0, hi=2.0, help="scale factor per frame")
    frames: int = option(150, lo=1, hi=100_000, help="number of frames")
    resolution: str = option("640x360", help="picture size WIDTHxHEIGHT in pixels")
    supersample: int = option(2, lo=1, hi=4, help="fractal samples per pixel side (anti-aliasing)")
    escape_base: int = option(256, lo=16, hi=1_000_000, help="escape iterations per decade of zoom")
    max_iterations: int = option(0, lo=0, hi=10_000_000,
                                 help="iteration budget of every frame (0: escape_base more per "
                                      "decade of zoom, growing with depth)")
    bands: str = option("auto", choices=("auto", "fixed", "follow"),
                        help="band origin: fixed (a function of the count alone), follow (moves "
                             "with the frame's counts, slowly, so deep frames keep their bands), "
                             "auto (follow when the zoom goes past 1e-11)")
    fps: float = option(25.0, lo=0.01, hi=240.0, help="frame rate of the outputs")
    period: float = option(0.2, gt=0.0, hi=10.0,
                           help="contour bands: one per factor exp(period) of the escape time")
    paper: float = option(0.02, lo=0.0, hi=1.0, help="darkness of the light background between bands")
    ink: float = option(0.6, lo=0.0, hi=1.0, help="darkness of the bands' cores")
    inside: float = option(1.0, lo=0.0, hi=1.0, help="darkness inside the set")
    line_px: float = option(1.5, lo=0.0, hi=16.0, help="width in pixels of the pen along the set's boundary")
    workers: int | None = option(None, lo=1, hi=64,
                                 help="processes that compute the counts of frames ahead (the "
                                      "stippling stays one sequential shot; the frames are the "
                                      "same as with 1)")

    def size(self) -> tuple[int, int]:
        try:
            w, h = (int(v) for v in self.resolution.lower().split("x"))
        except ValueError:
            raise LbganimError(f"mandelbrot.resolution must be WIDTHxHEIGHT (got {self.resolution!r})") from None
        lo, hi = MANDELBROT_SIDES
        if not (lo <= w <= hi and lo <= h <= hi):
            raise LbganimError(f"mandelbrot.resolution must be between {lo}x{lo} and {hi}x{hi} "
                               f"(got {self.resolution})")
        return w, h

    def _check_together(self):
        self.size()
        from .mandelbrot.zoom import check_deep_zoom

        frames = check_deep_zoom(self)
        object.__setattr__(self, "frames", frames)


GROUPS: dict[str, type[ParamGroup]] = {
    g.section: g for g in (StippleParams, DensityParams, RenderParams, AnimateParams, MandelbrotParams)
}


def register(group: type[ParamGroup]) -> type[ParamGroup]:
    """Add a parameter group defined elsewhere (an extension's own section)."""
    GROUPS[group.section] = group
    return group


def check_value(group: type[ParamGroup], name: str, value):
    """``value`` converted and checked against the table's bounds for ``group.name``
    (for functions that take one parameter outside its group)."""
    f = next((f for f in fields(group) if f.name == name), None)
    if f is None:
        raise KeyError(f"{group.section}.{name}")
    v = _coerce(group.section, f, value)
    _check(group.section, f, v)
    return v


#: the presets shipped in the package (lbganim/configs is the top-level configs/ folder)
PRESETS = Path(__file__).resolve().parent / "configs"
#: a config file larger than this is not one (a TOML preset is a few hundred bytes)
MAX_CONFIG_BYTES = 1 << 20


def presets() -> list[str]:
    """The names of the shipped presets (``--config NAME``)."""
    return sorted(p.stem for p in PRESETS.glob("*.toml")) if PRESETS.is_dir() else []


def config_path(name) -> Path:
    """The file of ``--config NAME``: the path itself where it exists; else a shipped preset
    named ``NAME`` (``fine``, ``fine.toml`` or ``configs/fine.toml`` from outside the
    checkout); else a one-line error that lists the presets. Devices, pipes and files too
    large to be a config are refused before they are read."""
    import stat

    path = Path(name)
    if not path.exists():
        parent = path.parent.as_posix()
        stem = path.name[:-5] if path.name.endswith(".toml") else path.name
        if parent in (".", "configs") and (PRESETS / f"{stem}.toml").is_file():
            return PRESETS / f"{stem}.toml"
        raise LbganimError(f"config file not found: {path} (shipped presets, given by name: "
                           f"{', '.join(presets()) or 'none'})")
    try:
        st = path.stat()
    except OSError as e:
        raise LbganimError(f"cannot read config file {path}: {e.strerror or e}") from None
    if stat.S_ISDIR(st.st_mode):
        raise LbganimError(f"config file {path} is a directory")
    if not stat.S_ISREG(st.st_mode):
        raise LbganimError(f"config file {path} is not a regular file (a device, pipe or socket)")
    if st.st_size > MAX_CONFIG_BYTES:
        raise LbganimError(f"config file {path} is {st.st_size:,} bytes, too large for a config "
                           f"(at most {MAX_CONFIG_BYTES:,})")
    return path


def read_toml(path) -> dict[str, dict[str, Any]]:
    """Read a config file (or a shipped preset by name, see :func:`config_path`) into
    {section: {key: value}}, rejecting unknown sections/keys."""
    path = config_path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LbganimError(f"config file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise LbganimError(f"cannot read config file {path}: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise LbganimError(f"config file {path} is not valid TOML: {e}") from None
    for section, values in data.items():
        if section not in GROUPS:
            raise LbganimError(f"unknown config section [{section}] in {path} "
                               f"(known: {', '.join(sorted(GROUPS))})")
        if not isinstance(values, dict):
            raise LbganimError(f"config key {section!r} in {path} must be a [section]")
        known = {f.name for f in fields(GROUPS[section])}
        for key in values:
            if key not in known:
                raise LbganimError(f"unknown config key {section}.{key} in {path}")
    return data


def from_namespace(args, *groups: type[ParamGroup]) -> list[ParamGroup]:
    """Each group from defaults < the config file ``args.config`` < the flags in ``args``
    (an argparse namespace whose ``SECTION__NAME`` attributes are None where not given)."""
    from dataclasses import fields as _fields

    cfg = read_toml(args.config) if getattr(args, "config", None) else {}
    out = []
    for g in groups:
        cli = {f.name: getattr(args, f"{g.section}__{f.name}", None) for f in _fields(g)}
        out.append(build(g, cfg.get(g.section), cli))
    return out


def build(group: type[ParamGroup], *layers: dict[str, Any] | None) -> ParamGroup:
    """Construct ``group`` from layered dicts, later layers winning; None values are skipped."""
    merged: dict[str, Any] = {}
    known = {f.name for f in fields(group)}
    for layer in layers:
        for k, v in (layer or {}).items():
            if k not in known:
                raise LbganimError(f"unknown parameter {group.section}.{k}")
            if v is not None:
                merged[k] = v
    return group(**merged)


def _comment(text: str) -> str:
    """A TOML comment line: control characters (bar tab) are not allowed in comments."""
    return "# " + "".join(c if c.isprintable() or c == "\t" else f"\\x{ord(c):02x}" for c in text)


def to_toml(groups: list[ParamGroup], header: str = "") -> str:
    """Serialise parameter groups as TOML that :func:`read_toml` reads back (None omitted).

    Values are written by tomli-w (strings escaped whatever they hold); ``header``
    becomes comment lines, any control character in it escaped.
    """
    import tomli_w

    data = {g.section: {k: (list(v) if isinstance(v, tuple) else v)
                        for k, v in g.to_dict().items() if v is not None} for g in groups}
    head = "".join(_comment(line) + "\n" for line in header.split("\n")) if header else ""
    return head + tomli_w.dumps(data)
