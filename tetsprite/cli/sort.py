"""``tetsprite sort``: the visibility order of one view (never imports GL)."""

import functools
import sys
import time

from .args import load_mesh, size, vec3

__all__ = ["add_parser", "run"]


def add_parser(sub):
    s = sub.add_parser("sort", help="visibility order of the cells for one view",
                       description="Visibility order of the cells of a mesh for one view, "
                                   "with timings and optional checks.")
    s.add_argument("mesh", help="mesh file (or 'seismic' for the embedded 1.25M-tet grid)")
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--view", type=vec3, help="orthographic view direction x,y,z")
    g.add_argument("--eye", type=vec3, help="perspective eye point x,y,z")
    s.add_argument("--backend", choices=["auto", "opencl", "numpy"], default="auto",
                   help="auto: OpenCL when a device exists, else numpy")
    s.add_argument("--back-to-front", action="store_true", help="write the reversed order")
    s.add_argument("-o", "--output", help="write the order as a .npy int32 array ('-': "
                                          "standard output, the report then goes to stderr)")
    s.add_argument("--mode", choices=["auto", "mpvo", "exact", "mpvonc"], default="auto",
                   help="auto: exact for non-convex or disconnected meshes, else mpvo")
    s.add_argument("--resolution", default="512x512",
                   help="the image the exact mode must be right for")
    s.add_argument("--check", action="store_true",
                   help="count violated adjacency constraints and ray-order violations")
    s.set_defaults(func=run)
    return s


def run(args):
    from ..output import is_stdout, write_npy
    from ..sorter import PixelGrid, Sorter, Topology, check_order
    from ..sorter.check import ray_order_violations
    to_stdout = is_stdout(args.output)
    say = functools.partial(print, file=sys.stderr if to_stdout else sys.stdout)
    mesh = load_mesh(args.mesh)
    t = time.perf_counter()
    topo = Topology(mesh, progress=True if mesh.n_cells > 500_000 else None)
    t_topo = time.perf_counter() - t
    s = Sorter(topo, backend=args.backend)
    view = dict(view_dir=args.view) if args.view else dict(eye=args.eye)
    w, h = size(args.resolution)
    grid = PixelGrid.covering(mesh, width=w, height=h, **view)
    res = s.sort(mode=args.mode, grid=grid, **view)
    order = res.order[::-1].copy() if args.back_to_front else res.order
    say(f"{mesh.n_cells:,} cells on {s.device_name}: topology {t_topo * 1e3:.1f} ms (once)")
    for k in ("boundary", "orient", "successors", "bfs", "total"):
        if k != "boundary" or res.mode != "mpvo":
            say(f"  {k:<11}{res.timings[k] * 1e3:9.2f} ms")
    extra = f" ({res.extra_edges} boundary edges at {w}x{h})" if res.mode != "mpvo" else ""
    say(f"  mode {res.mode}{extra}: {res.n_levels} levels, {res.released} cells released, "
          f"{mesh.n_cells / res.timings['total'] / 1e6:.1f} M tets/s")
    if args.check:
        bad = check_order(topo, order, back_to_front=args.back_to_front, **view)
        say(f"  check: {bad} adjacency constraints violated")
        rv = ray_order_violations(topo, order, grid, back_to_front=args.back_to_front)
        say(f"  check: {rv['violations']} ray-order violations in {rv['pairs']:,} consecutive "
              f"pairs along {rv['n_rays']:,} rays ({rv['overlaps']} overlapping cell pairs)")
        if bad and not res.released:
            return 1
    if args.output:
        write_npy(args.output, order)
        say(f"  order written to {'standard output' if to_stdout else args.output}")
    return 0
