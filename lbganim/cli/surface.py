"""``lbganim surface``: curvature-adaptive LBG sampling and remeshing of a mesh or height field."""
from __future__ import annotations

import math
import time
from pathlib import Path

from .. import params as P
from ..errors import LbganimError
from . import _common as C

MESH_OUTPUTS = {".ply": "the remesh", ".obj": "the remesh", ".off": "the remesh",
                ".stl": "the remesh"}
OUTPUTS = {**MESH_OUTPUTS, ".npz": "the points (xyz, id, face, mass_ratio, target)",
           ".png": "a preview: points on the shaded input, beside the shaded remesh"}


def add_parser(sub):
    from ..surface.params import SurfaceParams

    p = sub.add_parser(
        "surface", help="sample a surface with LBG and remesh it",
        description="Curvature-adaptive sampling of a triangle mesh (OFF, PLY, OBJ, STL) or a height "
                    "map with Weighted LBG on restricted Voronoi cells (paper section 5), and its "
                    "restricted Delaunay remesh. The output format follows each -o extension: "
                    ".ply/.obj/.off/.stl (the remesh), .npz (the points), .png (a preview). The "
                    "quality (paper Table 1) is printed; the parameters used are saved beside the "
                    "first output as NAME.config.toml. Needs the 'surface' extra.",
        formatter_class=C.HelpFormatter)
    p.add_argument("input", nargs="?", help="mesh file (OFF, PLY, OBJ, STL)")
    p.add_argument("-o", "--output", action="append", required=True, metavar="OUT",
                   help="output file: .ply/.obj/.off/.stl, .npz or .png; repeat for several")
    p.add_argument("--height-field", metavar="IMAGE",
                   help="sample a height map instead of a mesh (one vertex per pixel)")
    p.add_argument("--height", type=float, metavar="H",
                   help="height of white in the height map, in pixels")
    p.add_argument("--view", type=float, nargs=2, default=(20.0, 15.0), metavar=("AZIMUTH", "ELEVATION"),
                   help="preview direction in degrees")
    p.add_argument("--up", choices=("y", "z"), default=None,
                   help="the model's up axis in the preview (default: z for height fields, y for meshes)")
    p.add_argument("--preview-size", type=int, default=640, metavar="PX", help="preview panel side")
    C.add_config(p)
    p.add_argument("--no-config-file", action="store_true", help="do not save the parameters used")
    C.add_group(p, SurfaceParams)
    p.set_defaults(run=run)


def run(args) -> int:
    try:
        from ..surface import pipeline as SP
        from ..surface.params import SurfaceParams
        from ..surface.quality import format_table, table1
    except ModuleNotFoundError as e:
        raise LbganimError(f"lbganim surface needs the 'surface' extra "
                           f"(pip install 'lbganim[surface]'): {e.name} is missing") from None
    C.check_outputs(args.output, OUTPUTS)
    if args.input and args.height_field:
        raise LbganimError("give a mesh file or --height-field, not both")
    if not 16 <= args.preview_size <= 8192:
        raise LbganimError(f"--preview-size must be 16..8192 (got {args.preview_size})")
    if not all(math.isfinite(a) for a in args.view):
        raise LbganimError(f"--view needs finite angles in degrees (got {args.view[0]:g} {args.view[1]:g})")
    (sp,) = C.resolve(args, SurfaceParams)
    # every file this run writes, the parameters' sidecar included, against every file it reads
    written = list(args.output) + ([] if args.no_config_file else [C.sidecar(args.output[0])])
    read = [args.input, args.height_field, args.config]
    if sp.density not in ("uniform", "curvature"):
        read.append(sp.density)
    C.refuse_overwrite(written, read)
    config_out = C.run_sidecar(args.output, args.no_config_file)
    t0 = time.perf_counter()
    values = SP.density_values(sp)
    mesh, fixed, values = SP.load_input(args.input, height_field=args.height_field,
                                        height=args.height, values=values)
    for what, n in fixed.items():
        if what == "merged duplicate vertices" and str(args.input).lower().endswith(".stl"):
            continue  # STL stores every triangle's corners separately: merging is the norm
        C.warn(f"{what}: {n}")
    bar = None
    if C.show_progress(args):
        SP.warmup()  # compile or load the kernels before the bar starts
        bar = _Bar()
    out = SP.remesh(mesh, sp, values=values, callback=bar.update if bar else None)
    if bar:
        bar.close()
    from ..io.transaction import Transaction

    with Transaction(args.output, config=config_out):  # all outputs or none, the config last
        elapsed = _write(args, out, sp, t0)
    if not args.quiet:
        r = out.report
        h = out.points.history
        print(f"{len(out.V)} points, {len(out.F)} triangles, {len(h)} iterations "
              f"({out.points.lbg_iterations} split/remove), {elapsed:.2f} s; boundary edges "
              f"{r['boundary_edges']}, non-manifold edges {r['nonmanifold_edges']}, Euler "
              f"characteristic {r['euler']} (input {mesh.euler()}) -> {', '.join(args.output)}")
        print(format_table({"remesh": table1(out.V, out.F)}))
    return 0


def _write(args, out, sp, t0) -> float:
    """Every output and the config (inside the run's transaction); the seconds of the work."""
    from ..surface import pipeline as SP

    for o in args.output:
        ext = Path(o).suffix.lower()
        if ext in MESH_OUTPUTS:
            from ..surface.mesh import write_mesh

            write_mesh(o, out.V, out.F)
        elif ext == ".npz":
            SP.save_points(o, out.points)
    elapsed = time.perf_counter() - t0
    for o in args.output:
        if Path(o).suffix.lower() == ".png":
            _preview(o, out, args)
    if not args.no_config_file:
        from ..io.atomic import write_text

        src = args.input or f"--height-field {args.height_field} --height {args.height}"
        write_text(C.sidecar(args.output[0]),
                   P.to_toml([sp], header=f"lbganim surface {src}"))
    return elapsed


def _preview(path, out, args):
    import imageio.v3 as iio

    from ..io.atomic import atomic_path
    from ..surface.preview import render

    up = args.up or ("z" if args.height_field else "y")
    img = render(out.mesh.V, out.mesh.F, points=out.V, point_faces=out.points.face,
                 remesh=(out.V, out.F), view=tuple(args.view), up=up, size=args.preview_size)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, img, extension=".png")


class _Bar:
    def __init__(self):
        from tqdm import tqdm

        self.t = tqdm(unit="it", desc="sampling", dynamic_ncols=True, leave=False)

    def update(self, st):
        h = st.history
        self.t.update(1)
        self.t.set_postfix_str(f"points {len(st.xyz)}  split {h.splits[-1]}  removed {h.removals[-1]}")

    def close(self):
        self.t.close()
