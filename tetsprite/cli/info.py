"""``tetsprite info``: what a mesh file holds and what reading it repaired (no GL)."""

from .args import EMBEDDED, load_mesh

__all__ = ["add_parser", "run"]


def add_parser(sub):
    i = sub.add_parser("info", help="cells, points, fields, boundary, convexity of a mesh",
                       description="What a mesh file holds, what reading it repaired, and the "
                                   "mesh's boundary and convexity.")
    i.add_argument("mesh", help="mesh file, time series (.pvd, .xdmf, Exodus, a quoted "
                                "pattern 'step_*.vtu') or 'seismic' for the embedded grid")
    i.set_defaults(func=run)
    return i


def run(args):
    from ..sorter.info import describe_file, format_info, mesh_info
    from ..sorter.series import is_series, read_series
    if args.mesh in EMBEDDED:
        print("\n".join(format_info(args.mesh, mesh_info(load_mesh(args.mesh)))))
    elif is_series(args.mesh):
        print("\n".join(series_lines(read_series(args.mesh))))
    else:
        print("\n".join(describe_file(args.mesh)))
    return 0


def series_lines(ts, limit=12):
    """Printable lines about a TimeSeries: steps, times, fields, whether the
    mesh changes, then the first step's mesh."""
    from ..sorter.info import format_info, mesh_info
    t = ts.times
    shown = ", ".join(f"{x:g}" for x in t[:limit]) + (", ..." if len(t) > limit else "")
    m = ts.mesh(0)
    lines = [f"{ts.source}: {len(ts)} time steps, t = {shown}",
             "  mesh: " + ("the same in every step (only the fields change)" if ts.static_mesh
                           else "changes between steps"),
             f"  fields in every step: {', '.join(ts.field_names) or 'none'}",
             "first step:"]
    return lines + ["  " + x for x in format_info(f"step 0 (t = {t[0]:g})", mesh_info(m))]
