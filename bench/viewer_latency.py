"""Viewer latency: from a mouse event to the first preview image and to the full image.

What ``tetsprite view`` does between a mouse move and the image the page
gets, measured in-process on the server (the browser's decode and the
local network are not included): the event goes through
:meth:`ViewerState.handle_event` (a trackball step of a drag), the request
through the newest-only queue to the render thread
(:class:`~tetsprite.viewer.render_service.RenderService`), which draws it at
the preview resolution (half the side, plain MPVO sort), encodes the JPEG
the page is sent, then -- the mouse having stopped -- waits ``settle``
seconds and draws and encodes the full frame (exact sort).

* **preview ms**: event -> preview JPEG ready;
* **full ms**: the same event -> full JPEG ready, ``settle`` included (the
  time a user waits for the sharp image after the mouse stops);
* **sort / draw ms**: the sort and the draw (GL finished) of the preview and of
  the full frame (`Frame.timings`);
* **full render ms**: the full frame alone (``Frame.timings['total']``: sort,
  cull, upload, draw, read-back; no JPEG).

Meshes: about 70k tets (``seismic_grid(24)``), 215k (the Combustion
Chamber, ``comb/comb_tets.vtu`` of the real-mesh collection, or
``seismic_grid(35)`` without it) and 1.25M (``seismic_grid()``), at 512^2
and 1024^2, viridis with an opacity ramp as the viewer starts.  Each
configuration: one warm-up drag step, then ``--reps`` steps; medians.
Writes ``viewer_latency.{json,md}`` to ``--out`` (default bench/results/).
"""

import argparse
import statistics
import threading
import time

from .. import sorter
from . import data_dir, report, results_dir

__all__ = ["main", "measure", "readme_block", "MESHES", "SIZES"]

SIZES = (512, 1024)
MESHES = ("seismic-70k", "comb-215k", "seismic-1.25M")


def load(name, data=None):
    """(TetMesh, description) of a benchmark mesh."""
    if name == "seismic-70k":
        return sorter.seismic_grid(24), "seismic grid 24^3 x 5 (generated)"
    if name == "seismic-1.25M":
        return sorter.seismic_grid(), "seismic grid 63^3 x 5 (generated)"
    path = (data or data_dir()) / "comb" / "comb_tets.vtu"
    if path.exists():
        return sorter.read_mesh(path, drop_degenerate=True), "Combustion Chamber (comb_tets.vtu)"
    return sorter.seismic_grid(35), "seismic grid 35^3 x 5 (generated; comb_tets.vtu not found)"


def measure(mesh, size, reps=5, settle=0.25, preview_scale=0.5, sort_backend="auto"):
    """Latencies (seconds) of ``reps`` drag steps on ``mesh`` at ``size`` x ``size``:
    {"preview": [...], "full": [...], "full_render": [...], "cells_drawn": int, "gl": info}."""
    from ..viewer.app import encode_jpeg
    from ..viewer.render_service import RenderService
    from ..viewer.state import ViewerState

    state = ViewerState(mesh, size=(size, size), preview_scale=preview_scale)
    got = {}
    cond = threading.Condition()

    def on_frame(req, frame, full):
        encode_jpeg(frame.image, 92 if full else 70)
        with cond:
            got[(req.serial, full)] = (time.perf_counter(), frame)
            cond.notify_all()

    def wait(key):
        with cond:
            if not cond.wait_for(lambda: key in got, 600):
                raise RuntimeError(f"no frame {key} within 600 s")
            return got[key]

    svc = RenderService(on_frame, preview_scale=preview_scale, settle=settle,
                        sort_backend=sort_backend).start()
    out = {"preview": [], "full": [], "full_render": []}
    try:
        state.handle_event({"type": "LeftButtonPress", "x": 100, "y": 100})
        x = 100
        for k in range(reps + 1):
            x += 8
            t0 = time.perf_counter()
            kind = state.handle_event({"type": "MouseMove", "x": x, "y": 100,
                                       "w": size, "h": size})
            req = state.request(preview=kind == "preview", made_at=t0)
            svc.submit(req)
            t_prev, preview = wait((req.serial, False))
            t_full, frame = wait((req.serial, True))
            if k == 0:
                continue                    # warm-up: topology, table, programs
            out["preview"].append(t_prev - t0)
            out["full"].append(t_full - t0)
            out["full_render"].append(frame.timings["total"])
            for name, f in (("preview", preview), ("full", frame)):
                for stage in ("sort", "draw"):
                    out.setdefault(f"{name}_{stage}", []).append(f.timings[stage])
        out["cells_drawn"] = int(frame.n_drawn)
        out["gl"] = svc.renderer_info
    finally:
        svc.stop()
    return out


_INTRO = """From a mouse event of a drag to the image the page is sent, measured on the
server (the browser's decode and the network are not included): the event
goes through `ViewerState.handle_event`, the request through the newest-only
queue to the render thread, which draws a preview (half the side, plain MPVO
sort) and encodes its JPEG; the mouse having stopped, it waits `settle` (0.25 s)
and draws and encodes the full frame (exact sort).

* **preview ms**: event -> preview JPEG ready;
* **full ms**: the same event -> full JPEG ready, the settle time included;
* **sort / draw ms**: the sort and the draw (GL finished) of the preview and of
  the full frame (`Frame.timings`);
* **full render ms**: the full frame alone (`Frame.timings["total"]`: sort, cull,
  upload, draw, read-back; no JPEG) -- also the wait after a mouse *release*,
  which asks for the full frame at once."""


def _table(rows):
    lines = ["| mesh | tets | image | preview ms | full ms | full render ms "
             "| preview sort / draw ms | full sort / draw ms | cells drawn |",
             "|---|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        st = r.get("stages_ms", {})
        split = lambda name: (f"{st[name + '_sort']:.0f} / {st[name + '_draw']:.0f}"
                              if name + "_sort" in st else "")
        lines.append(f"| {r['mesh']} | {r['tets']:,} | {r['size']}x{r['size']} | "
                     f"{r['preview_ms']:.0f} | {r['full_ms']:.0f} | {r['full_render_ms']:.0f} | "
                     f"{split('preview')} | {split('full')} | {r['cells_drawn']:,} |")
    return "\n".join(lines)


def readme_block(doc, key):
    """The README's block ``key`` ("table") from a results document."""
    if key != "table":
        raise KeyError(f"viewer_latency has no README block {key!r} (only 'table')")
    res = doc["results"]
    return (_table(res["rows"]) + "\n\n"
            f"Server side, median of {res['reps']} drag steps; previews at "
            f"{res['preview_scale']:g} x the side with the MPVO sort, the full frame "
            f"{res['settle'] * 1e3:.0f} ms after the mouse stops (included in *full ms*). "
            f"Machine: {report.describe(doc['environment'])}.\n")


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m tetsprite.bench.viewer_latency", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int, default=5, help="drag steps per configuration")
    p.add_argument("--settle", type=float, default=0.25, help="seconds before the full frame")
    p.add_argument("--preview-scale", type=float, default=0.5)
    p.add_argument("--sizes", default=",".join(map(str, SIZES)), help="image sides, comma separated")
    p.add_argument("--meshes", default=",".join(MESHES), help=f"any of {', '.join(MESHES)}")
    p.add_argument("--data", help="the real-mesh collection (default: ../shared/data)")
    p.add_argument("--backend", default="auto", choices=["auto", "opencl", "numpy"])
    p.add_argument("--out", help="results folder (default: bench/results/)")
    args = p.parse_args(argv)
    import pathlib
    data = pathlib.Path(args.data) if args.data else None
    sizes = [int(s) for s in args.sizes.split(",")]
    rows, gl = [], None
    t_start = time.perf_counter()
    for name in args.meshes.split(","):
        mesh, what = load(name, data)
        for size in sizes:
            m = measure(mesh, size, reps=args.reps, settle=args.settle,
                        preview_scale=args.preview_scale, sort_backend=args.backend)
            gl = m["gl"]
            row = {"mesh": name, "description": what, "tets": int(mesh.n_cells), "size": size,
                   "preview_ms": statistics.median(m["preview"]) * 1e3,
                   "full_ms": statistics.median(m["full"]) * 1e3,
                   "full_render_ms": statistics.median(m["full_render"]) * 1e3,
                   "cells_drawn": m["cells_drawn"],
                   "stages_ms": {k: statistics.median(m[k]) * 1e3 for k in
                                 ("preview_sort", "preview_draw", "full_sort", "full_draw")},
                   "samples_s": {k: m[k] for k in ("preview", "full", "full_render")}}
            rows.append(row)
            print(f"{name} {size}^2: preview {row['preview_ms']:.0f} ms, full "
                  f"{row['full_ms']:.0f} ms (render {row['full_render_ms']:.0f} ms)", flush=True)
    env = report.environment(gl=None, opencl=True)
    env["gl"] = {k: gl[k] for k in ("vendor", "renderer", "version") if gl and k in gl} or None
    results = {"rows": rows, "reps": args.reps, "settle": args.settle,
               "preview_scale": args.preview_scale, "backend": args.backend,
               "seconds": time.perf_counter() - t_start}
    md = ("# Viewer latency\n\n" + _INTRO + "\n\n" + _table(rows) + "\n\n"
          f"Median of {args.reps} drag steps after one warm-up; {results['seconds']:.0f} s in all.\n")
    paths = report.write(args.out or results_dir(), "viewer_latency", results, md, env)
    print("wrote", *paths)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
