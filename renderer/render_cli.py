"""``tetsprite render`` and ``tetsprite demo``: the GL side of the command line."""

import os
import time

import numpy as np

__all__ = ["render_command", "demo_command", "sort_table"]


from .cli import _size


def _transfer(spec, values, mesh, field_range=None, opacity=10.0):
    """A transfer function from a colormap name (an opacity ramp over the
    field's range, extinction up to ``opacity`` / bounding-box diagonal) or a
    .json file."""
    from renderer.transfer import TransferFunction
    if spec.endswith(".json") or os.path.exists(spec):
        return TransferFunction.from_json(spec)
    lo, hi = field_range or (float(values.min()), float(values.max()))
    if hi <= lo:
        hi = lo + 1.0
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
    return TransferFunction.from_colormap(spec, field_range=(lo, hi), tau_max=opacity / diag)


def _camera(args, mesh):
    from renderer.camera import Camera
    if args.eye is not None:
        target = args.target if args.target is not None else mesh.bounds.mean(axis=0)
        return Camera.perspective(args.eye, target, (0, 1, 0), args.fov)
    if args.view is not None:
        lo, hi = mesh.bounds
        up = (0, 1, 0) if abs(np.dot(np.asarray(args.view) / np.linalg.norm(args.view), (0, 1, 0))) < 0.95 else (1, 0, 0)
        return Camera.ortho(args.view, up, 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo))
    if args.azimuth is not None:
        return Camera.orbit(mesh, args.azimuth, args.elevation)
    return Camera.default(mesh)


def sort_table(mesh, views, backend="auto", repeat=3):
    """Sort ``mesh`` for each view ``repeat`` times; returns printable lines."""
    import sorter
    t = time.perf_counter()
    topo = sorter.Topology(mesh, progress=mesh.n_cells > 500_000)
    t_topo = time.perf_counter() - t
    s = sorter.Sorter(topo, backend=backend)
    s.sort(view_dir=views[0])  # warm-up: kernel compilation
    lines = [f"visibility sort of {mesh.n_cells:,} tets on {s.device_name}",
             f"  topology (once)   {t_topo * 1e3:9.1f} ms  "
             f"({topo.nbytes / mesh.n_cells:.0f} B/tet)",
             "  view                      orient  successors     bfs      total   levels   M tets/s"]
    for v in views:
        runs = [s.sort(view_dir=v) for _ in range(repeat)]
        med = {k: float(np.median([r.timings[k] for r in runs])) for k in runs[0].timings}
        bad = sorter.check_order(topo, runs[0].order, view_dir=v)
        lines.append(f"  {str(tuple(round(x, 2) for x in v)):<24}" +
                     "".join(f"{med[k] * 1e3:8.2f} ms" for k in ("orient", "successors", "bfs", "total"))
                     + f"  {runs[0].n_levels:6d}  {mesh.n_cells / med['total'] / 1e6:8.1f}"
                     + ("" if bad == 0 else f"  ({bad} violations!)"))
    return lines, s


def _print_frame(frame, n_cells):
    t = frame.timings
    parts = "  ".join(f"{k} {t[k] * 1e3:.1f} ms" for k in ("sort", "upload", "draw", "readback") if k in t)
    total = t.get("total", sum(t.values()))
    print(f"  {parts}  | frame {total * 1e3:.1f} ms, {n_cells / total / 1e6:.2f} M tets/s, "
          f"{frame.bytes_uploaded / n_cells:.1f} B/tet uploaded")


def render_command(args, load):
    import renderer
    from renderer.image import save_gif, save_png
    mesh = load(args.mesh)
    width, height = _size(args.size)
    name = args.field or (sorted(mesh.fields)[0] if mesh.fields else None)
    if name is None:
        raise ValueError(f"{args.mesh} has no point field to render")
    tf = _transfer(args.tf, mesh.field(name), mesh)
    opts = {"fragment": args.fragment} if args.fragment else {}
    with renderer.Renderer(width, height, **opts) as r:
        scene = r.scene(mesh, field=name, tf=tf)
        if args.orbit:
            from tqdm import tqdm
            root, ext = os.path.splitext(args.output)
            frames = []
            for k in tqdm(range(args.orbit), desc="orbit", unit="frame"):
                cam = renderer.Camera.orbit(mesh, 360.0 * k / args.orbit, args.elevation)
                frame = r.render(scene, cam)
                save_png(frame.image, f"{root}_{k:04d}{ext or '.png'}", background=args.background)
                frames.append(frame.image)
            save_gif(frames, root + ".gif", background=args.background)
            print(f"{args.orbit} frames written to {root}_NNNN{ext or '.png'} and {root}.gif")
            _print_frame(frame, mesh.n_cells)
            return 0
        frame = r.render(scene, _camera(args, mesh))
        save_png(frame.image, args.output, background=args.background)
    print(f"{mesh.n_cells:,} tets, field {name!r}, {width}x{height} -> {args.output}")
    _print_frame(frame, mesh.n_cells)
    return 0


def demo_command(args):
    import sorter
    t = time.perf_counter()
    mesh = sorter.seismic_grid()
    print(f"embedded mesh: {mesh.n_cells:,} tets ({round(mesh.n_cells ** (1 / 3) / 5 ** (1 / 3))}^3 hexes "
          f"x 5), field 'seismic', built in {(time.perf_counter() - t) * 1e3:.0f} ms")
    lines, _ = sort_table(mesh, [(0.3, 0.5, -0.8), (-0.6, 0.2, -0.7), (0, 0, -1)])
    print("\n".join(lines))
    try:
        import renderer
        r = renderer.Renderer(*_size(args.size))
    except Exception as exc:  # no GL stack: the sort table is the demo
        print(f"rendering skipped: {type(exc).__name__}: {exc}")
        return 0
    from renderer.image import save_png
    with r:
        peak = float(mesh.field("seismic").max())
        tf = _transfer("viridis", None, mesh, field_range=(0.08 * peak, 0.7 * peak), opacity=100.0)
        scene = r.scene(mesh, field="seismic", tf=tf)
        cam = renderer.Camera.orbit(mesh, 30.0, 20.0)
        r.render(scene, cam)               # warm-up: shader compilation
        frame = r.render(scene, cam)
        save_png(frame.image, args.output, background=(0.05, 0.05, 0.08))
    print(f"rendered {args.size} -> {args.output}")
    _print_frame(frame, mesh.n_cells)
    return 0
