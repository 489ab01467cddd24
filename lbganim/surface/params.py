"""The surface sampler's parameters (one table: config files ``[surface]`` and CLI flags)."""
from __future__ import annotations

from dataclasses import dataclass

from .. import params as P
from ..errors import LbganimError


@P.register
@dataclass(frozen=True)
class SurfaceParams(P.ParamGroup):
    """LBG on a triangle mesh or height field, and its remeshing (paper section 5)."""

    section = "surface"
    points: int | None = P.option(None, lo=1, hi=5_000_000,
                                  help="number of points (vertices of the remesh); default 2000 "
                                       "unless --edge-length is given")
    edge_length: float | None = P.option(None, gt=0.0,
                                         help="target edge length where the density is at its mean "
                                              "(instead of --points; the count follows the density)")
    exact: bool = P.option(True, help="with --points, make the count exact")
    density: str = P.option("curvature",
                            help="point density: 'uniform', 'curvature' (mean squared curvature) or a "
                                 "file of per-vertex values (.npy or text)")
    contrast: float = P.option(0.5, lo=0.0, hi=4.0,
                               help="curvature density = (H^2 / mean)^contrast: 1 makes edges about "
                                    "1/|H| long, smaller values even the sizes out")
    floor: float = P.option(0.1, lo=0.0, hi=1.0,
                            help="least density relative to the mean, so flat parts still get points")
    ceiling: float = P.option(0.0, lo=0.0,
                              help="greatest density relative to the mean (0: no cap)")
    smooth: float = P.option(1.2, lo=0.0, hi=10.0,
                             help="the squared curvature is smoothed over this many point spacings "
                                  "(the input's own resolution does not matter)")
    centroid_exponent: float = P.option(2.0, lo=1.0, hi=4.0,
                                        help="centroids weight the density to this power: a relaxed "
                                             "(centroidal) cell set has point density weight^(1/2), "
                                             "so 2 keeps the mass balance's density")
    initial_points: int = P.option(16, lo=1, hi=5_000_000, help="random initial points (paper: 16)")
    lower: float = P.option(0.7, lo=0.0, help="remove threshold T_l (times a cell's target mass), first iteration")
    upper: float = P.option(1.3, gt=0.0, help="split threshold T_u, first iteration")
    lower_end: float = P.option(0.55, lo=0.0, help="T_l after the hysteresis ramp")
    upper_end: float = P.option(1.45, gt=0.0, help="T_u after the hysteresis ramp")
    ramp_iterations: int = P.option(30, lo=1, hi=100_000, help="iterations over which the hysteresis widens")
    max_iterations: int = P.option(50, lo=1, hi=100_000, help="iteration limit of the split/remove phase")
    tolerance: float = P.option(0.002, lo=0.0, hi=1.0,
                                help="converged when at most this share of the points split or were removed")
    refine_iterations: int = P.option(2, lo=0, hi=1000, help="iterations at the narrow refine band")
    refine_lower: float = P.option(0.85, lo=0.0, help="T_l of the refine iterations")
    refine_upper: float = P.option(1.15, gt=0.0, help="T_u of the refine iterations")
    refine_fraction: float = P.option(0.5, gt=0.0, hi=1.0,
                                      help="share of the refine's split/remove candidates that change")
    relax_iterations: int = P.option(12, lo=0, hi=10_000,
                                     help="final Lloyd iterations (move to centroids only): triangle quality")
    relax_step: float = P.option(1.8, gt=0.0, hi=1.95,
                                 help="over-relaxation of the Lloyd iterations: each point moves this "
                                      "many times the way to its cell's centroid (1: plain Lloyd, "
                                      "which needs 20 iterations for the quality 1.8 reaches in 12)")
    boundary_snap: float = P.option(0.1, lo=0.0,
                                    help="on an open mesh, relaxation moves a point onto the boundary "
                                         "when its cell's boundary length exceeds this times sqrt(cell area)")
    pin_corners: bool = P.option(True, help="keep a height field's four corners: the cell holding "
                                            "one puts its point there, so the remesh does not cut it off")
    seed: int = P.option(0, lo=0, hi=2**63 - 1, help="random seed (initial points, split jitter)")

    def __post_init__(self):
        super().__post_init__()
        if self.points is None and self.edge_length is None:
            object.__setattr__(self, "points", 2000)

    def _check_together(self):
        if self.points is not None and self.edge_length is not None:
            raise LbganimError("give either surface.points or surface.edge_length, not both")
        for lo, hi in (("lower", "upper"), ("lower_end", "upper_end"), ("refine_lower", "refine_upper")):
            if getattr(self, lo) >= getattr(self, hi):
                raise LbganimError(f"surface.{lo} must be below surface.{hi}")

    def hysteresis(self, iteration: int) -> tuple[float, float]:
        t = min(iteration / self.ramp_iterations, 1.0)
        return (self.lower + t * (self.lower_end - self.lower),
                self.upper + t * (self.upper_end - self.upper))
