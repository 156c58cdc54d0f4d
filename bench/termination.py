"""Early ray termination: frame time with and without it, against VTK.

On a tetrahedrized grid (default 63^3 hexes, 1.25M tets) at 512^2, three
transfer functions over the whole field range (so culling leaves every cell
in): "visible" (every cell semi-transparent, about two optical depths across
the mesh: few pixels saturate), "dense" (about 12) and "opaque" (about 60).
For each, our frame with early termination (default chunk), without it,
and VTK's projected tetrahedra (vtkProjectedTetrahedraMapper, in a child
process) when the vtk wheel is installed; then a sweep of the chunk size on
the opaque scene.  Frames reuse one precomputed visibility order per view
for the draw-time columns; "frame" is the whole Renderer.render including
the sort.  Medians of --repeat frames after one warm-up round, runners
taking turns, each round in its own shuffled order.

Writes bench/results/termination.{json,md} (schema: bench/report.py).
"""

import argparse
import statistics

import numpy as np

from .. import renderer, sorter
from ..renderer.termination import DEFAULT_CHUNK, DEFAULT_OPAQUE
from ..sorter.samples import grid_tets, seismic_field
from . import report, results_dir, round_order, vtk_peer

SCENES = {"visible": 2.0, "dense": 12.0, "opaque": 60.0}   # optical depths across the mesh
CHUNKS = (65536, 262144, 524288)


def scene_tf(mesh, depth):
    """Five random colours over the field range, constant extinction giving
    ``depth`` optical depths along the bounding-box diagonal."""
    f = mesh.field("seismic")
    lo, hi = float(f.min()), float(f.max())
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    rgb = np.random.default_rng(7).random((5, 3))
    return renderer.TransferFunction(np.linspace(lo, hi, 5), rgb, np.full(5, depth / diag))


def _ours(mesh, tf, size, chunk):
    r = renderer.Renderer(size, size, early_termination=chunk is not None)
    if chunk is not None:
        r.termination_chunk = chunk
    return r, r.scene(mesh, field="seismic", tf=tf)


def measure_scene(mesh, tf, size, cam, order, repeat, with_vtk, chunks=(DEFAULT_CHUNK,)):
    runners = {}
    for chunk in chunks:
        runners[f"ert_{chunk}"] = _ours(mesh, tf, size, chunk)
    runners["no_ert"] = _ours(mesh, tf, size, None)
    peer = vtk_peer.VtkPeer(mesh, "seismic", tf, size, size, mapper="projected") if with_vtk else None
    times = {k: [] for k in runners}
    times.update({"vtk": []} if peer else {})
    images = {}
    names = list(times)
    for i in range(repeat + 1):
        # runners take turns, each round in its own shuffled order
        for j in round_order(len(names), i):
            name = names[j]
            if name == "vtk":
                img, secs = peer.render(cam)
            else:
                r, sc = runners[name]
                fr = r.render(sc, cam, order=order)
                secs = fr.timings["total"] - fr.timings["sort"]
                images[name] = fr
            if i:
                times[name].append(secs)
    out = {k: {"draw_s": float(statistics.median(v))} for k, v in times.items()}
    base = images["no_ert"].image
    out["saturated_pixels"] = float((base[..., 3] >= DEFAULT_OPAQUE).mean())
    out["covered_pixels"] = float((base[..., 3] > 0).mean())
    for name, fr in images.items():
        out[name]["max_abs_diff_255"] = float(np.abs(fr.image - base).max() * 255)
        if name != "no_ert":
            out[name]["marks"] = runners[name][0].termination.marks
        out[name]["drawn"] = fr.n_drawn
    for r, _ in runners.values():
        r.release()
    if peer:
        peer.release()
    return out


def table_md(results):
    rows = ["| scene | saturated pixels | ours, early termination (ms) | ours, without (ms) | "
            "VTK projected tetrahedra (ms) | speed-up from termination | ours / VTK frame rate | "
            "max \\|Δ\\| (/255) |", "|---|---|---|---|---|---|---|---|"]
    key = f"ert_{results['default_chunk']}"
    for name, r in results["scenes"].items():
        e, n = r[key]["draw_s"], r["no_ert"]["draw_s"]
        v = r.get("vtk", {}).get("draw_s")
        rows.append(f"| {name} | {100 * r['saturated_pixels']:.0f} % | {e * 1e3:.0f} | {n * 1e3:.0f} | "
                    + (f"{v * 1e3:.0f}" if v else "—") + f" | {n / e:.2f}× | "
                    + (f"{v / e:.2f}×" if v else "—") + f" | {r[key]['max_abs_diff_255']:.3f} |")
    return "\n".join(rows) + "\n"


def chunks_md(results):
    sw = results["chunk_sweep"]
    rows = ["| chunk (cells) | draw (ms) | mark passes | vs without |", "|---|---|---|---|"]
    n = sw["no_ert"]["draw_s"]
    for c in results["chunks"]:
        r = sw[f"ert_{c}"]
        rows.append(f"| {c} | {r['draw_s'] * 1e3:.0f} | {r['marks']} | {n / r['draw_s']:.2f}× |")
    return "\n".join(rows) + "\n"


def markdown(results):
    return "\n".join([
        "# Early ray termination", "",
        f"{results['tets'] / 1e6:.2f}M-tet grid ({results['grid']}³ hexes), {results['size']}², "
        f"one orbit view; every cell has extinction (nothing is culled). Saturation at alpha ≥ "
        f"1 − 1/4096. Times: draw, cull, upload and read-back of one frame with a precomputed "
        f"order (VTK: its whole Render()). Median of {results['repeat']} after one warm-up, the runners "
        "taking turns in an order shuffled anew each round.", "",
        table_md(results), "", "Chunk size on the opaque scene:", "", chunks_md(results)])


def readme_block(doc, key):
    """README Markdown: key "table" (per scene) or "chunks" (the sweep)."""
    if key == "table":
        return table_md(doc["results"])
    if key == "chunks":
        return chunks_md(doc["results"])
    raise KeyError(f"termination has README blocks 'table' and 'chunks', not {key!r}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grid", type=int, default=63)
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--no-vtk", action="store_true")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    pts, tets = grid_tets(a.grid, scheme=5)
    mesh = sorter.TetMesh(pts, tets, fields={"seismic": seismic_field(pts)})
    cam = renderer.Camera.orbit(mesh, 30.0, 20.0)
    r, sc = _ours(mesh, scene_tf(mesh, 1.0), 8, None)
    order = sc.sort(cam)           # one order for every frame (the sort is not timed here)
    r.release()
    with_vtk = not a.no_vtk and vtk_peer.vtk_available()[0]
    results = {"grid": a.grid, "tets": mesh.n_cells, "size": a.size, "repeat": a.repeat,
               "default_chunk": DEFAULT_CHUNK, "chunks": list(CHUNKS), "scenes": {}}
    for name, depth in SCENES.items():
        tf = scene_tf(mesh, depth)
        results["scenes"][name] = measure_scene(mesh, tf, a.size, cam, order, a.repeat, with_vtk)
        print(name, results["scenes"][name], flush=True)
    results["chunk_sweep"] = measure_scene(mesh, scene_tf(mesh, SCENES["opaque"]), a.size, cam,
                                           order, a.repeat, False, chunks=CHUNKS)
    env = report.environment(gl=True)
    _, md = report.write(a.out, "termination", results, markdown(results), env)
    print(open(md).read())


if __name__ == "__main__":
    main()
