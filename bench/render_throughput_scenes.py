"""Three scenes of the render benchmark that the demo transfer function does
not show: culling and early termination each get their chance, or none.

On the seismic grid at ``SCENE_SIZE``, orthographic orbit views:

* ``visible``: every cell has extinction (flat over the whole field range,
  about 2 optical depths along the bounding-box diagonal) and is
  semi-transparent -- the transfer function culls nothing and few pixels
  saturate: neither culling nor early termination can help;
* ``band``: extinction only on a narrow band of field values (10 % of the
  range), the rest transparent: culling leaves most cells out;
* ``opaque``: flat extinction of 60 optical depths along the diagonal: most
  pixels saturate after the first few layers, early termination helps.

For each: our frame with each footprint (``auto``, the default; ``hull``;
``sprite``), and VTK's ``vtkProjectedTetrahedraMapper``, interleaved view by view after
one warm-up frame each (medians over the views); then one untimed frame per
footprint with fragment statistics (``Renderer(statistics=True)``), with and
without early termination: fragments shaded and written per pixel, and the
shares of cells culled (transfer function, view) and of fragment work that
early termination skipped.
"""

import statistics

import numpy as np

from .. import renderer
from .render_throughput_runners import Ours, SharedTableTF, Vtk, interleaved, log

__all__ = ["SCENES", "SCENE_SIZE", "scene_tf", "measure_scenes", "scenes_md"]

SCENE_SIZE = 512
#: name -> (opacity profile, tau_max x bounding-box diagonal, band centre)
SCENES = {"visible": ("flat", 2.0, None), "band": ("band", 200.0, 0.35),
          "opaque": ("flat", 60.0, None)}
FOOTPRINTS = ("auto", "hull", "sprite")


def scene_tf(mesh, name):
    """The transfer function of scene ``name`` over the ``seismic`` field, and its description."""
    opacity, depth, centre = SCENES[name]
    f = mesh.field("seismic")
    lo, hi = float(f.min()), float(f.max())
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    kw = {"band_center": centre, "band_width": 0.1} if opacity == "band" else {}
    tf = renderer.TransferFunction.from_colormap("viridis", field_range=(lo, hi),
                                                 tau_max=depth / diag, opacity=opacity, **kw)
    spec = {"colormap": "viridis", "opacity": opacity, "field_range": [lo, hi],
            "tau_max": depth / diag, "optical_depth_along_diagonal": depth, **kw}
    return SharedTableTF(tf.s, tf.rgb, tf.tau, scale=tf.scale), spec


def _fragment_stats(run, cam, m):
    with_ert = run.statistics(cam)
    without = run.statistics(cam, early_termination=False)
    st, st0 = with_ert.statistics, without.statistics
    out = {"shaded_per_pixel": st["shaded_per_pixel"], "written_per_pixel": st["written_per_pixel"],
           "shaded_per_pixel_without_ert": st0["shaded_per_pixel"],
           "culled_tf_share": with_ert.n_culled_tf / m, "culled_view_share": with_ert.n_culled_view / m,
           "drawn_share": with_ert.n_drawn / m, "ert_marks": st["marks"],
           "saturated_pixels": float((without.image[..., 3] >= run.r.termination.opaque).mean())
           if run.r.termination is not None else None}
    if st["fragments_shaded"] is not None and st0["fragments_shaded"]:
        out["ert_skipped_shaded_share"] = 1.0 - st["fragments_shaded"] / st0["fragments_shaded"]
    if st0["fragments_written"]:
        out["ert_skipped_written_share"] = 1.0 - st["fragments_written"] / st0["fragments_written"]
    return out


def measure_scenes(mesh, cams, size=SCENE_SIZE, with_vtk=True, cap_s=None):
    """{scene: {"tf": spec, "runs": interleaved(...), "stats": {footprint: ...}, "ratios": ...}}"""
    out = {}
    m = mesh.n_cells
    for name in SCENES:
        tf, spec = scene_tf(mesh, name)
        log(f"  scene {name} at {size}x{size}:")
        runners = {}
        try:
            for fp in FOOTPRINTS:
                runners[f"ours_{fp}"] = Ours(mesh, tf, size, footprint=fp)
            if with_vtk:
                try:
                    runners["vtk_projected"] = Vtk(mesh, tf, size, cap_s)
                except Exception as exc:
                    log(f"    vtk_projected: not created ({type(exc).__name__}: {exc})")
            res = interleaved(runners, cams, m)
            stats = {fp: _fragment_stats(runners[f"ours_{fp}"], cams[0], m) for fp in FOOTPRINTS}
        finally:
            for run in runners.values():
                run.release()
        rec = {"tf": spec, "runs": res, "stats": stats, "ratios": {}}
        v = res.get("vtk_projected", {})
        for fp in FOOTPRINTS:
            o = res.get(f"ours_{fp}", {})
            if "median" in o and "median" in v:
                per_view = [b["t_frame"] / a["t_frame"] for a, b in zip(o["frames"], v["frames"])]
                rec["ratios"][fp] = {"median_per_view": float(statistics.median(per_view)),
                                     "min": min(per_view), "max": max(per_view),
                                     "of_medians": v["median"]["t_frame"] / o["median"]["t_frame"]}
        for fp in FOOTPRINTS:
            s = stats[fp]
            log(f"    {fp}: {s['shaded_per_pixel']} shaded/px, culled {s['culled_tf_share']:.0%}, "
                f"ERT skipped {s.get('ert_skipped_written_share', float('nan')):.0%} of the "
                "fragments written"
                + (f"; {rec['ratios'][fp]['median_per_view']:.2f}x VTK" if fp in rec["ratios"] else ""))
        out[name] = rec
    return out


def _x(v, fmt="{:.2f}"):
    return "—" if v is None else fmt.format(v)


def scenes_md(scenes):
    """The per-scene table: frame times, ratios to VTK, fragments per pixel, skipped shares."""
    rows = ["| scene | footprint | t_frame (s) | VTK t_frame (s) | ours / VTK frame rate "
            "(per view: median, min–max) | fragments shaded / pixel | written / pixel | "
            "cells culled (TF / view) | fragments written / shaded skipped by early termination |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name, rec in scenes.items():
        v = rec["runs"].get("vtk_projected", {}).get("median", {}).get("t_frame")
        for fp in FOOTPRINTS:
            o = rec["runs"].get(f"ours_{fp}", {}).get("median", {}).get("t_frame")
            r = rec["ratios"].get(fp)
            s = rec["stats"][fp]
            ratio = "—" if r is None else (f"**{r['median_per_view']:.2f}×** "
                                           f"({r['min']:.2f}–{r['max']:.2f})")
            rows.append(
                f"| {name} | {fp} | {_x(o, '{:.3f}')} | {_x(v, '{:.3f}')} | {ratio} | "
                f"{_x(s['shaded_per_pixel'], '{:.1f}')} | {_x(s['written_per_pixel'], '{:.1f}')} | "
                f"{100 * s['culled_tf_share']:.0f} % / {100 * s['culled_view_share']:.0f} % | "
                f"{_x(s.get('ert_skipped_written_share'), '{:.0%}')} / "
                f"{_x(s.get('ert_skipped_shaded_share'), '{:.0%}')} |")
    return "\n".join(rows) + "\n"


def scenes_intro(report):
    sc = report["scenes"]
    n = report.get("scene_views", report["n_views"])
    return (f"{report['mesh']['tets']:,} tets at {report['scene_size']}², {n} orthographic orbit "
            "views; each configuration renders one warm-up frame, then one frame per view "
            "(configurations interleaved view by view); times are medians over the views, the ratio "
            "is VTK's frame time over ours per view. Fragment counts come from one extra untimed "
            "frame of the first view (GL_ARB_pipeline_statistics_query: fragment-program "
            "invocations, which llvmpipe counts before its depth test, so early termination "
            "shows only in the fragments written; an occlusion query: fragments written). "
            "Transfer functions (viridis "
            "colours): " + "; ".join(
                f"{k}: {v['tf']['opacity']} extinction, {v['tf']['optical_depth_along_diagonal']:g} "
                "optical depths along the diagonal"
                + (f" on a band of 10 % of the range at {v['tf']['band_center']:.0%}"
                   if v["tf"]["opacity"] == "band" else "")
                for k, v in sc.items()) + ".")
