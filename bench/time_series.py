"""Time series: scalars only per step against a full reload (bytes uploaded, time per step).

The paper's case: many time steps of one mesh.  When points and cells stay
the same, geometry, topology and the per-cell data stay resident on the GPU
and only the new scalars travel (``Scene.set_field``: 4 B per vertex), then
the frame is sorted (the order does not change with the field, the sorter
recomputes it) and drawn.  A full reload builds the mesh, uploads geometry
and scalars and rebuilds the topology for every step, as a renderer that
treats each step as a new data set does.

Both run side by side in one process on the same steps (a damped spherical
wave whose source moves), alternating per step; the first step of each is a
warm-up.  Reported: bytes uploaded per step (field + element buffer +
uniforms; a reload adds the resident geometry) and the median time per step
(upload + sort + draw + readback; a reload adds building the mesh and the
topology).  ``tetsprite bench time-series``; results in
``bench/results/time_series.{json,md}``.
"""

import argparse
import statistics
import sys
import time

import numpy as np

from . import report, results_dir

__all__ = ["main", "readme_block", "measure"]


def _steps(points, k):
    from ..sorter.samples import seismic_field
    return [seismic_field(points, source=(0.3 + 0.4 * i / max(k - 1, 1), 0.35, 0.8))
            for i in range(k)]


def measure(grid=40, steps=8, size=512, backend="auto"):
    """Run both modes; returns the results dict (see the module docstring)."""
    from ..renderer import Camera, Renderer
    from ..renderer.opacity import transfer_function
    from ..sorter.mesh import TetMesh
    from ..sorter.samples import grid_tets
    points, tets = grid_tets(grid)
    values = _steps(points, steps)
    mesh = TetMesh(points, tets, fields={"s": values[0]})
    tf = transfer_function((0.0, float(max(v.max() for v in values))), "viridis",
                           unit_distance=np.sqrt(3.0) / 20)
    cam = Camera.orbit(mesh, 30.0, 20.0)
    rows = {"resident": [], "reload": []}
    with Renderer(size, size) as r:
        scene = r.scene(mesh, tf=tf, values=values[0])
        r.render(scene, cam, sort_backend=backend)           # warm-up: shaders, kernels
        for k, v in enumerate(values):
            t0 = time.perf_counter()
            scene.set_field(v)
            frame = r.render(scene, cam, sort_backend=backend)
            rows["resident"].append({"s": time.perf_counter() - t0,
                                     "bytes": scene.bytes_field + frame.bytes_uploaded,
                                     "field_bytes": scene.bytes_field})
            t0 = time.perf_counter()
            m = TetMesh(points, tets)
            fresh = r.scene(m, tf=tf, values=v)
            frame2 = r.render(fresh, cam, sort_backend=backend)
            rows["reload"].append({"s": time.perf_counter() - t0,
                                   "bytes": fresh.bytes_resident + frame2.bytes_uploaded,
                                   "field_bytes": fresh.bytes_resident})
            fresh.release()
        gl = r.info
        sort_device = scene.last_sort.backend if scene.last_sort is not None else backend
    out = {"grid": grid, "tets": mesh.n_cells, "points": mesh.n_points, "steps": steps,
           "size": size, "gl_renderer": gl.get("renderer"), "sort_device": sort_device,
           "rows": rows}
    for mode, rs in rows.items():
        timed = rs[1:] or rs
        out[mode] = {"median_ms": 1e3 * statistics.median(x["s"] for x in timed),
                     "bytes_per_step": int(statistics.median(x["bytes"] for x in timed)),
                     "upload_bytes_per_vertex": statistics.median(x["field_bytes"] for x in timed)
                     / mesh.n_points}
    out["time_ratio"] = out["reload"]["median_ms"] / out["resident"]["median_ms"]
    out["bytes_ratio"] = out["reload"]["bytes_per_step"] / out["resident"]["bytes_per_step"]
    return out


def readme_block(doc, key="table"):
    """Markdown of a results document (``key``: ``table``)."""
    if key != "table":
        raise KeyError(key)
    r = doc["results"]
    lines = [f"{r['steps']} time steps of a {r['tets']:,}-tet mesh ({r['points']:,} vertices), "
             f"{r['size']}x{r['size']}, GL {r['gl_renderer']}, sort on {r['sort_device']}; "
             "median per step after a warm-up.", "",
             "| per step | bytes uploaded | B/vertex (data) | ms |", "|---|---:|---:|---:|"]
    names = {"resident": "scalars only (`Scene.set_field`)",
             "reload": "full reload (mesh, geometry, topology)"}
    for mode in ("resident", "reload"):
        m = r[mode]
        lines.append(f"| {names[mode]} | {m['bytes_per_step']:,} | "
                     f"{m['upload_bytes_per_vertex']:.1f} | {m['median_ms']:.1f} |")
    lines.append(f"| ratio | {r['bytes_ratio']:.1f}x | | {r['time_ratio']:.1f}x |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--grid", type=int, default=40, help="hexes per axis (5 tets each)")
    p.add_argument("--steps", type=int, default=8, help="time steps")
    p.add_argument("--size", type=int, default=512, help="square image size")
    p.add_argument("--backend", default="auto", choices=["auto", "opencl", "numpy"],
                   help="sort backend")
    p.add_argument("--out", default=str(results_dir()), help="results folder")
    a = p.parse_args(argv)
    res = measure(a.grid, a.steps, a.size, a.backend)
    env = report.environment(gl=True)
    doc = {"results": res}
    md = "## Time series: scalars only against a full reload\n\n" + readme_block(doc)
    report.write(a.out, "time_series", res, md, env)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
