"""``tetsprite render``: a mesh or a time series to an image, an orbit or a movie
(GL imported when it runs).  The output's extension picks the format
(:mod:`tetsprite.renderer.formats`: .png .jpg .npy, movies .gif .mp4)."""

import logging
import os

import numpy as np

from ..errors import UsageError
from ..output import is_stdout
from ..renderer.pieces import INTEGRATIONS, MAX_POINTS     # numpy only, no GL
from . import look
from .args import EMBEDDED, load_mesh, size, vec3
from .checks import check_not_empty
from .look import add_camera_options, add_look_options

__all__ = ["add_parser", "run", "renderer_options", "transfer_function", "camera_of",
           "print_frame"]

log = logging.getLogger("tetsprite.cli.render")


def add_parser(sub):
    r = sub.add_parser("render", help="render a mesh or a time series to an image or a movie",
                       description="Render a mesh headless (OpenGL on EGL) to an image (.png, "
                                   ".jpg, .npy), an orbit or the steps of a time series to "
                                   "numbered images or one movie (.gif, .mp4).",
                       formatter_class=look.DefaultsHelp)
    r.add_argument("mesh", help="mesh file, time series (.pvd, .xdmf, Exodus with steps, a "
                                "quoted pattern 'step_*.vtu') or 'seismic'")
    r.add_argument("--field", help="point field to render (default: the first non-constant "
                                   "one by name)")
    add_look_options(r)
    r.add_argument("--size", default="512x512", help="image size WxH")
    add_camera_options(r)
    r.add_argument("--orbit", type=int, default=0,
                   help="N frames around the mesh: one movie when -o is .gif/.mp4, else "
                        "numbered images and a GIF")
    steps = r.add_mutually_exclusive_group()
    steps.add_argument("--all-steps", action="store_true",
                       help="every step of a time series: numbered images (t_0000.png, ...) "
                            "or one movie")
    steps.add_argument("--step", type=int, help="render step K of a time series (default: 0)")
    steps.add_argument("--time", type=float, help="render the step nearest time T (default: --step)")
    r.add_argument("--fps", type=float, default=10.0, help="movie frames per second")
    r.add_argument("--fragment", choices=["planes", "paper"], help="fragment algorithm (default: planes)")
    r.add_argument("--integration", choices=INTEGRATIONS, default="auto",
                   help="ray segments: table = a pre-integration table lookup; pieces = the "
                        "transfer function's linear pieces integrated per fragment (no table; "
                        f"at most {MAX_POINTS} control points); auto (default) = the pieces where "
                        "they draw about as fast (narrow features without quadrature), else the "
                        "table, or the pieces where the table, probed on the scene's segments, "
                        "is off")
    r.add_argument("--backend", choices=["auto", "opencl", "numpy"], default="auto",
                   help="sort backend: auto uses OpenCL when a device exists")
    r.add_argument("--background", type=vec3, default=(0.0, 0.0, 0.0), help="r,g,b in [0, 1]")
    r.add_argument("--scalar-bar", action="store_true",
                   help="draw a colour bar with the opacity curve, field name, range and "
                        "(time series) the time (needs matplotlib)")
    r.add_argument("--transparent", action="store_true",
                   help="PNG with the image's opacity instead of a background")
    r.add_argument("-o", "--output", default="out.png",
                   help="output file; its extension picks the format: .png .jpg .npy "
                        "(float32 premultiplied RGBA) .gif .mp4; '-' writes a PNG to "
                        "standard output")
    r.add_argument("--allow-empty", action="store_true",
                   help="write an empty (fully transparent) image instead of failing")
    r.add_argument("--distributed", action="store_true",
                   help="sort-last rendering on every MPI rank (mpiexec -n P ...; extra 'mpi'); "
                        "-o may name a .npy file (the float32 premultiplied image)")
    r.set_defaults(func=run)
    return r


def renderer_options(args):
    """The Renderer keyword arguments the options name (``--fragment``,
    ``--integration``): a dict, empty for the defaults."""
    opts = {"fragment": args.fragment} if args.fragment else {}
    if getattr(args, "integration", "auto") != "auto":
        opts["integration"] = args.integration
    return opts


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
    """The camera the options name (:func:`tetsprite.cli.look.camera_of`)."""
    w, h = size(args.size)
    return look.camera_of(args, mesh, w, h)


def print_frame(frame, n_cells):
    t = frame.timings
    parts = "  ".join(f"{k} {t[k] * 1e3:.1f} ms" for k in ("sort", "upload", "draw", "readback") if k in t)
    total = t.get("total", sum(t.values()))
    print(f"  {parts}  | frame {total * 1e3:.1f} ms, {n_cells / total / 1e6:.2f} M tets/s, "
          f"{frame.bytes_uploaded / n_cells:.1f} B/tet uploaded")


def _numbered(path, k):
    root, ext = os.path.splitext(path)
    return f"{root}_{k:04d}{ext}"


def _source(args):
    """(TimeSeries or None, TetMesh, step)."""
    from ..interop import read
    from ..sorter.series import TimeSeries
    wants_steps = args.all_steps or args.step is not None or args.time is not None
    if args.mesh in EMBEDDED:
        data = load_mesh(args.mesh)
    else:
        data = read(args.mesh)
    if not isinstance(data, TimeSeries):
        if wants_steps:
            raise ValueError(f"{args.mesh} is one mesh, not a time series: --all-steps, --step "
                             "and --time need a .pvd, .xdmf, Exodus file with time steps or a "
                             "quoted pattern like 'step_*.vtu'")
        return None, data, 0
    step = data.step_at(args.time) if args.time is not None else (args.step or 0)
    if not 0 <= step < len(data):
        raise ValueError(f"--step {step}: {args.mesh} has {len(data)} time steps (0..{len(data) - 1})")
    if not wants_steps and len(data) > 1:
        log.info("%s: %d time steps; rendering step 0 (--all-steps renders every one)",
                 args.mesh, len(data))
    return data, data.mesh(step), step


def run(args):
    if getattr(args, "distributed", False):
        from ..distributed.cli import run_distributed
        return run_distributed(args)
    from ..renderer import Renderer
    from ..renderer.formats import MovieWriter, check_output, save_image
    from ..sorter.named_views import adjust
    from ..sorter.view import Camera
    to_stdout = is_stdout(args.output)
    if to_stdout and (args.orbit or args.all_steps):
        raise UsageError("--orbit and --all-steps write several files: name one with -o, not "
                         "standard output")
    movie = not to_stdout and check_output(args.output) in (".gif", ".mp4")
    if args.orbit < 0:
        raise ValueError(f"--orbit needs a number of frames >= 1, got {args.orbit}")
    if args.orbit and args.all_steps:
        raise ValueError("--orbit and --all-steps: choose one (an orbit of one step, or the steps "
                         "from one view)")
    if movie and not (args.orbit or args.all_steps):
        raise ValueError(f"-o {args.output}: a movie needs --orbit N or --all-steps; for one "
                         "picture use .png, .jpg or .npy")
    if args.transparent and not (to_stdout or args.output.lower().endswith(".png")):
        raise ValueError("--transparent needs a .png output")
    series, mesh, step = _source(args)
    width, height = size(args.size)
    name = args.field or mesh.default_field()
    if name is None:
        raise ValueError(f"{args.mesh} has no point field to render")
    values = mesh.field(name)
    if np.isnan(values).all():
        raise ValueError(f"{args.mesh}: field {name!r} is NaN at every point; choose another "
                         "with --field")
    if series is not None and args.clim is None and len(series) > 1:
        vrange = series.value_range(name)      # fixed across steps: no flicker
    else:
        vrange = (float(values.min()), float(values.max()))
    tf, lim = look.tf_of(args, mesh, vrange)
    cam = camera_of(args, mesh)
    opts = renderer_options(args)
    write = dict(background=args.background, transparent=args.transparent)

    def finish(image, k=None):
        if not args.scalar_bar:
            return image
        from ..renderer.scalar_bar import draw_scalar_bar
        t = None if series is None else float(series.times[step if k is None else k])
        return draw_scalar_bar(image, tf, lim, name, time=t)

    from tqdm import tqdm
    quiet = not log.isEnabledFor(logging.WARNING)
    with Renderer(width, height, **opts) as r:
        scene = r.scene(mesh, tf=tf, values=values)
        if args.orbit or args.all_steps:
            n = args.orbit or len(series)
            sink = MovieWriter(args.output, fps=args.fps, background=args.background) if movie \
                else None
            frames, rebuilt = [], 0
            try:
                for k in tqdm(range(n), desc="orbit" if args.orbit else "steps",
                              unit="frame", disable=quiet):
                    if args.orbit:
                        view = adjust(Camera.orbit(mesh, 360.0 * k / n, args.elevation or 0.0),
                                      zoom=args.zoom, roll=args.roll)
                    else:
                        view = cam
                        if series.static_mesh:
                            scene.set_field(series.values(name, k))
                        elif series.mesh(k) is not scene.mesh:
                            m = series.mesh(k)
                            scene.release()
                            scene = r.scene(m, tf=tf, values=m.field(name))
                            rebuilt += 1
                    frame = r.render(scene, view, sort_backend=args.backend)
                    if k == 0 and not args.allow_empty:      # before anything is written
                        check_not_empty([frame.image], scene.mesh, name, args.mesh)
                    image = finish(frame.image, None if args.orbit else k)
                    if sink is not None:
                        sink.add(image)
                    else:
                        save_image(image, _numbered(args.output, k), **write)
                        if args.orbit:
                            frames.append(image)
                if sink is not None:
                    sink.close()
            except BaseException:
                if sink is not None:
                    sink.abort()
                raise
            if args.orbit and not movie:
                from ..renderer.image import save_gif
                gif = os.path.splitext(args.output)[0] + ".gif"
                save_gif(frames, gif, background=args.background)
                print(f"{n} frames written to {_numbered(args.output, 0).replace('0000', 'NNNN')} "
                      f"and {gif}")
            else:
                what = "orbit" if args.orbit else "time steps"
                dest = args.output if movie else _numbered(args.output, 0).replace("0000", "NNNN")
                print(f"{n} frames ({what}, colour range {lim[0]:g}..{lim[1]:g}) -> {dest}")
                if rebuilt:
                    print(f"  the mesh changes between steps: rebuilt {rebuilt} times")
            print_frame(frame, scene.mesh.n_cells)
            return 0
        frame = r.render(scene, cam, sort_backend=args.backend)
        if not args.allow_empty:
            check_not_empty([frame.image], mesh, name, args.mesh)
        if to_stdout:
            from ..renderer.image import save_png
            save_png(finish(frame.image), args.output, background=args.background)
            return 0
        save_image(finish(frame.image), args.output, **write)
    at = f" (step {step}, t = {series.times[step]:g})" if series is not None else ""
    print(f"{mesh.n_cells:,} tets, field {name!r}{at}, {width}x{height} -> {args.output}")
    print_frame(frame, mesh.n_cells)
    return 0
