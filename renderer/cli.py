"""The ``tetsprite`` command line: sort, info, render, demo.

``sort`` and ``info`` need only the sorter; GL is imported by ``render`` and
``demo`` when they run.
"""

import argparse
import os
import sys
import time

import numpy as np

__all__ = ["main"]


def _vec3(text):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three numbers x,y,z, got {text!r}") from None
    if len(v) != 3:
        raise argparse.ArgumentTypeError(f"expected three numbers x,y,z, got {text!r}")
    return tuple(v)


def _load(path, drop_degenerate=True):
    import sorter
    if path in ("seismic", "default"):
        return sorter.seismic_grid()
    return sorter.read_mesh(path, drop_degenerate=drop_degenerate)


def _size(text):
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"a size must look like 512x512, got {text!r}") from None
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise ValueError(f"a size must be between 1x1 and 16384x16384, got {text!r}")
    return w, h


def _atomic_save(path, array):
    tmp = f"{path}.tmp{os.getpid()}.npy"
    np.save(tmp, array)
    os.replace(tmp, path)


def cmd_sort(args):
    import sorter
    mesh = _load(args.mesh)
    t = time.perf_counter()
    topo = sorter.Topology(mesh, progress=True if mesh.n_cells > 500_000 else None)
    t_topo = time.perf_counter() - t
    s = sorter.Sorter(topo, backend=args.backend)
    view = dict(view_dir=args.view) if args.view else dict(eye=args.eye)
    w, h = _size(args.resolution)
    grid = sorter.PixelGrid.covering(mesh, width=w, height=h, **view)
    res = s.sort(mode=args.mode, grid=grid, **view)
    order = res.order[::-1].copy() if args.back_to_front else res.order
    print(f"{mesh.n_cells:,} cells on {s.device_name}: topology {t_topo * 1e3:.1f} ms (once)")
    for k in ("boundary", "orient", "successors", "bfs", "total"):
        if k != "boundary" or res.mode != "mpvo":
            print(f"  {k:<11}{res.timings[k] * 1e3:9.2f} ms")
    extra = f" ({res.extra_edges} boundary edges at {w}x{h})" if res.mode != "mpvo" else ""
    print(f"  mode {res.mode}{extra}: {res.n_levels} levels, {res.released} cells released, "
          f"{mesh.n_cells / res.timings['total'] / 1e6:.1f} M tets/s")
    if args.check:
        from sorter.check import ray_order_violations
        bad = sorter.check_order(topo, order, back_to_front=args.back_to_front, **view)
        print(f"  check: {bad} adjacency constraints violated")
        rv = ray_order_violations(topo, order, grid, back_to_front=args.back_to_front)
        print(f"  check: {rv['violations']} ray-order violations in {rv['pairs']:,} consecutive "
              f"pairs along {rv['n_rays']:,} rays ({rv['overlaps']} overlapping cell pairs)")
        if bad and not res.released:
            return 1
    if args.output:
        _atomic_save(args.output, order)
        print(f"  order written to {args.output}")
    return 0


def cmd_info(args):
    from sorter.info import describe_file, format_info, mesh_info
    if args.mesh in ("seismic", "default"):
        print("\n".join(format_info(args.mesh, mesh_info(_load(args.mesh)))))
    else:
        print("\n".join(describe_file(args.mesh)))
    return 0


def cmd_render(args):
    from renderer.render_cli import render_command
    return render_command(args, _load)


BENCHES = {"sort": "sort_throughput.py", "render": "render_throughput.py",
           "speed-vs-error": "speed_vs_error.py", "real-meshes": "real_meshes.py"}


def cmd_bench(args):
    """Run one of the benchmark scripts of the source tree's bench/ folder."""
    import pathlib
    import runpy
    bench = pathlib.Path(__file__).resolve().parents[1] / "bench"
    script = bench / BENCHES[args.which]
    if not script.exists():
        raise FileNotFoundError(f"{script} not found: the benchmarks live in the bench/ folder "
                                "of a source checkout (pip install -e .[bench])")
    sys.argv = [str(script)] + list(args.rest)
    sys.path.insert(0, str(bench))
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def cmd_demo(args):
    from renderer.render_cli import demo_command
    return demo_command(args)


def build_parser():
    p = argparse.ArgumentParser(prog="tetsprite", description=(
        "Direct volume rendering of tetrahedral meshes: exact visibility sort (OpenCL) "
        "and point-sprite projected tetrahedra (OpenGL, headless EGL)."))
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("sort", help="visibility order of the cells for one view")
    s.add_argument("mesh", help="mesh file (or 'seismic' for the embedded 1.25M-tet grid)")
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--view", type=_vec3, help="orthographic view direction x,y,z")
    g.add_argument("--eye", type=_vec3, help="perspective eye point x,y,z")
    s.add_argument("--backend", choices=["auto", "opencl", "numpy"], default="auto")
    s.add_argument("--back-to-front", action="store_true")
    s.add_argument("-o", "--output", help="write the order as a .npy int32 array")
    s.add_argument("--mode", choices=["auto", "mpvo", "exact", "mpvonc"], default="auto",
                   help="auto: exact for non-convex or disconnected meshes, else mpvo")
    s.add_argument("--resolution", default="512x512",
                   help="the image the exact mode must be right for (default 512x512)")
    s.add_argument("--check", action="store_true",
                   help="count violated adjacency constraints and ray-order violations")
    s.set_defaults(func=cmd_sort)

    i = sub.add_parser("info", help="cells, points, fields, boundary, convexity of a mesh")
    i.add_argument("mesh")
    i.set_defaults(func=cmd_info)

    r = sub.add_parser("render", help="render a mesh to a PNG")
    r.add_argument("mesh", help="mesh file (or 'seismic')")
    r.add_argument("--field")
    r.add_argument("--tf", default="viridis", help="colormap name or a transfer-function .json")
    r.add_argument("--size", default="512x512")
    r.add_argument("--view", type=_vec3)
    r.add_argument("--eye", type=_vec3)
    r.add_argument("--target", type=_vec3)
    r.add_argument("--fov", type=float, default=30.0)
    r.add_argument("--azimuth", type=float)
    r.add_argument("--elevation", type=float, default=0.0)
    r.add_argument("--orbit", type=int, default=0, help="write N frames around the mesh and a GIF")
    r.add_argument("--fragment", choices=["planes", "paper"])
    r.add_argument("--backend", choices=["auto", "opencl", "numpy"], default="auto")
    r.add_argument("--background", type=_vec3, default=(0.0, 0.0, 0.0), help="r,g,b in [0, 1]")
    r.add_argument("-o", "--output", default="out.png")
    r.set_defaults(func=cmd_render)

    b = sub.add_parser("bench", help="run a benchmark (writes bench/results/)")
    b.add_argument("which", choices=sorted(BENCHES))
    b.add_argument("rest", nargs=argparse.REMAINDER, help="arguments of the benchmark (--help)")
    b.set_defaults(func=cmd_bench)

    d = sub.add_parser("demo", help="sort and render the embedded 1.25M-tet seismic grid")
    d.add_argument("-o", "--output", default="demo.png")
    d.add_argument("--size", default="512x512")
    d.set_defaults(func=cmd_demo)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args) or 0
    except KeyboardInterrupt:
        print("tetsprite: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"tetsprite: error: {msg}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
