"""``tetsprite render``: a mesh to a PNG or an orbit (GL imported when it runs)."""

import argparse
import os

import numpy as np

from .args import load_mesh, size, vec3

__all__ = ["add_parser", "run", "transfer_function", "camera_of", "print_frame"]


def add_parser(sub):
    r = sub.add_parser("render", help="render a mesh to a PNG",
                       description="Render a mesh headless (OpenGL on EGL) to a PNG, or an orbit "
                                   "to numbered PNGs and a GIF.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    r.add_argument("mesh", help="mesh file (or 'seismic')")
    r.add_argument("--field", help="point field to render (default: the first by name)")
    r.add_argument("--tf", default="viridis", help="colormap name or a transfer-function .json")
    r.add_argument("--size", default="512x512", help="image size WxH")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--view", type=vec3, help="orthographic view direction x,y,z, framing the mesh")
    g.add_argument("--eye", type=vec3, help="perspective eye point x,y,z")
    g.add_argument("--azimuth", type=float, help="orbit view: degrees about +y (with --elevation)")
    r.add_argument("--target", type=vec3, help="perspective: the point looked at (default: the "
                                               "bounding-box centre; needs --eye)")
    r.add_argument("--fov", type=float, default=30.0, help="perspective: vertical field of view, degrees")
    r.add_argument("--elevation", type=float, help="orbit view: degrees towards +y (default 0)")
    r.add_argument("--orbit", type=int, default=0, help="write N frames around the mesh and a GIF")
    r.add_argument("--fragment", choices=["planes", "paper"], help="fragment algorithm (default planes)")
    r.add_argument("--backend", choices=["auto", "opencl", "numpy"], default="auto",
                   help="sort backend: auto uses OpenCL when a device exists")
    r.add_argument("--background", type=vec3, default=(0.0, 0.0, 0.0), help="r,g,b in [0, 1]")
    r.add_argument("-o", "--output", default="out.png", help="output PNG")
    r.add_argument("--distributed", action="store_true",
                   help="sort-last rendering on every MPI rank (mpiexec -n P ...; extra 'mpi'); "
                        "-o may name a .npy file (the float32 premultiplied image)")
    r.set_defaults(func=run)
    return r


def transfer_function(spec, values, mesh, field_range=None, opacity=10.0):
    """A transfer function from a colormap name (an opacity ramp over the
    field's range, extinction up to ``opacity`` / bounding-box diagonal) or a
    .json file."""
    from ..renderer.transfer import TransferFunction
    if spec.endswith(".json") or os.path.exists(spec):
        return TransferFunction.from_json(spec)
    lo, hi = field_range or (float(values.min()), float(values.max()))
    if hi <= lo:
        hi = lo + 1.0
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
    return TransferFunction.from_colormap(spec, field_range=(lo, hi), tau_max=opacity / diag)


def camera_of(args, mesh):
    """The camera the options name (one of --view, --eye, --azimuth/--elevation,
    or CONTRACT.md's default view)."""
    from ..sorter.view import Camera, default_up
    if args.target is not None and args.eye is None:
        raise ValueError("--target needs --eye (a perspective view)")
    w, h = size(args.size)
    if args.eye is not None:
        target = args.target if args.target is not None else mesh.bounds.mean(axis=0)
        return Camera.perspective(args.eye, target, default_up(np.subtract(target, args.eye)),
                                  args.fov)
    if args.view is not None:
        return Camera.framing(mesh, view_dir=args.view, aspect=w / h)
    if args.azimuth is not None or args.elevation is not None:
        return Camera.orbit(mesh, args.azimuth or 0.0, args.elevation or 0.0)
    return Camera.default(mesh)


def print_frame(frame, n_cells):
    t = frame.timings
    parts = "  ".join(f"{k} {t[k] * 1e3:.1f} ms" for k in ("sort", "upload", "draw", "readback") if k in t)
    total = t.get("total", sum(t.values()))
    print(f"  {parts}  | frame {total * 1e3:.1f} ms, {n_cells / total / 1e6:.2f} M tets/s, "
          f"{frame.bytes_uploaded / n_cells:.1f} B/tet uploaded")


def run(args):
    if getattr(args, "distributed", False):
        from ..distributed.cli import run_distributed
        return run_distributed(args)
    from ..renderer import Renderer
    from ..renderer.image import save_gif, save_png
    from ..sorter.view import Camera
    mesh = load_mesh(args.mesh)
    width, height = size(args.size)
    name = args.field or (sorted(mesh.fields)[0] if mesh.fields else None)
    if name is None:
        raise ValueError(f"{args.mesh} has no point field to render")
    tf = transfer_function(args.tf, mesh.field(name), mesh)
    cam = camera_of(args, mesh)
    opts = {"fragment": args.fragment} if args.fragment else {}
    with Renderer(width, height, **opts) as r:
        scene = r.scene(mesh, field=name, tf=tf)
        if args.orbit:
            from tqdm import tqdm
            root, ext = os.path.splitext(args.output)
            frames = []
            for k in tqdm(range(args.orbit), desc="orbit", unit="frame"):
                cam = Camera.orbit(mesh, 360.0 * k / args.orbit, args.elevation or 0.0)
                frame = r.render(scene, cam, sort_backend=args.backend)
                save_png(frame.image, f"{root}_{k:04d}{ext or '.png'}", background=args.background)
                frames.append(frame.image)
            save_gif(frames, root + ".gif", background=args.background)
            print(f"{args.orbit} frames written to {root}_NNNN{ext or '.png'} and {root}.gif")
            print_frame(frame, mesh.n_cells)
            return 0
        frame = r.render(scene, cam, sort_backend=args.backend)
        save_png(frame.image, args.output, background=args.background)
    print(f"{mesh.n_cells:,} tets, field {name!r}, {width}x{height} -> {args.output}")
    print_frame(frame, mesh.n_cells)
    return 0
