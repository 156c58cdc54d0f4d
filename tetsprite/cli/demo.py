"""``tetsprite demo``: sort and render the embedded 1.25M-tet seismic grid."""

import time

import numpy as np

from .args import size
from .render import print_frame

__all__ = ["add_parser", "run", "sort_table", "demo_tf", "demo_camera"]


def add_parser(sub):
    d = sub.add_parser("demo", help="sort and render the embedded 1.25M-tet seismic grid",
                       description="What `make demo` runs: the sort table of the embedded grid, "
                                   "then one rendered frame.")
    d.add_argument("-o", "--output", default="demo.png", help="output PNG")
    d.add_argument("--size", default="512x512", help="image size WxH")
    d.set_defaults(func=run)
    return d


def sort_table(mesh, views, backend="auto", repeat=3):
    """Sort ``mesh`` for each view ``repeat`` times; returns printable lines and the Sorter."""
    from ..sorter import Sorter, Topology, check_order
    t = time.perf_counter()
    topo = Topology(mesh, progress=mesh.n_cells > 500_000)
    t_topo = time.perf_counter() - t
    s = Sorter(topo, backend=backend)
    s.sort(view_dir=views[0])  # warm-up: kernel compilation
    lines = [f"visibility sort of {mesh.n_cells:,} tets on {s.device_name}",
             f"  topology (once)   {t_topo * 1e3:9.1f} ms  "
             f"({topo.nbytes / mesh.n_cells:.0f} B/tet)",
             "  view                      orient  successors     bfs      total   levels   M tets/s"]
    for v in views:
        runs = [s.sort(view_dir=v) for _ in range(repeat)]
        med = {k: float(np.median([r.timings[k] for r in runs])) for k in runs[0].timings}
        bad = check_order(topo, runs[0].order, view_dir=v)
        lines.append(f"  {str(tuple(round(x, 2) for x in v)):<24}" +
                     "".join(f"{med[k] * 1e3:8.2f} ms" for k in ("orient", "successors", "bfs", "total"))
                     + f"  {runs[0].n_levels:6d}  {mesh.n_cells / med['total'] / 1e6:8.1f}"
                     + ("" if bad == 0 else f"  ({bad} violations!)"))
    return lines, s


def demo_tf(mesh):
    """The demo's look: the wave's nested shells over the whole volume.  The
    field decays away from its source, so colours and opacity follow log10 of
    it over two decades below its peak; the peak's opacity is 0.95 per
    quarter of the bounding-box diagonal."""
    from ..renderer.opacity import transfer_function
    peak = float(mesh.field("seismic").max())
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    return transfer_function((0.01 * peak, peak), "viridis", log_scale=True,
                             unit_distance=diag / 4)


def demo_camera(mesh, aspect=1.0):
    """Three quarters from above, the whole cube in the frame (its corners
    just inside: the bounding sphere, zoomed by 1.05)."""
    from ..sorter.named_views import adjust
    from ..sorter.view import Camera
    cam = Camera.orbit(mesh, 30.0, 20.0)
    return adjust(cam, zoom=1.05 * min(1.0, aspect))


def run(args):
    from ..sorter import seismic_grid
    width, height = size(args.size)
    t = time.perf_counter()
    mesh = seismic_grid()
    print(f"embedded mesh: {mesh.n_cells:,} tets ({round(mesh.n_cells ** (1 / 3) / 5 ** (1 / 3))}^3 "
          f"hexes x 5), field 'seismic', built in {(time.perf_counter() - t) * 1e3:.0f} ms")
    lines, _ = sort_table(mesh, [(0.3, 0.5, -0.8), (-0.6, 0.2, -0.7), (0, 0, -1)])
    print("\n".join(lines))
    from ..renderer import Renderer
    from ..renderer.image import save_png
    with Renderer(width, height) as r:    # no GL stack: GLUnavailableError, exit 1
        tf = demo_tf(mesh)
        scene = r.scene(mesh, field="seismic", tf=tf)
        cam = demo_camera(mesh, width / height)
        r.render(scene, cam)               # warm-up: shader compilation
        frame = r.render(scene, cam)
        save_png(frame.image, args.output, background=(0.05, 0.05, 0.08))
    print(f"rendered {args.size} -> {args.output}")
    print_frame(frame, mesh.n_cells)
    return 0
