"""PyVista's ``add_volume`` beside ``tetsprite.plot``: one scene, both errors against the exact image.

The scene: the seismic grid (a damped spherical wave on a tetrahedrized
cube), viridis over the field's range, opacity rising linearly, an
orthographic view from three quarters above.  Both renderers get the same
colours and the same extinction: PyVista's ``add_volume`` on an
``UnstructuredGrid`` uses VTK's ``vtkUnstructuredGridVolumeRayCastMapper``,
which reads its opacity values as an attenuation per
``opacity_unit_distance`` (see :mod:`tetsprite.bench.vtk_peer`), so it gets
``tau(s) * d`` with ``d = 1 / tau_max``, sampled at 255 points over the
colour range (PyVista 0.49 zeroes an opacity list exactly as long as its
256 colours).  Both images are compared with
:func:`tetsprite.renderer.exact.render_reference` (CONTRACT.md) in 1/255
units over the four channels.

PyVista renders in a child process (VTK's EGL window and moderngl's EGL
contexts do not share a process).  ``tetsprite bench pyvista``; results and
the picture (PyVista | tetsprite | exact) in
``bench/results/pyvista_side_by_side.{json,md,png}``.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from . import report, results_dir

__all__ = ["main", "readme_block", "measure"]

_SAMPLES = 255


def _child(npz, out):
    """Render the scene of ``npz`` with PyVista; write the (h, w, 4) float32
    premultiplied image and the seconds of one screenshot to ``out`` (.npz)."""
    import pyvista as pv
    d = np.load(npz)
    tets = d["tets"]
    cells = np.hstack([np.full((len(tets), 1), 4), tets]).ravel()
    grid = pv.UnstructuredGrid(cells, np.full(len(tets), pv.CellType.TETRA, dtype=np.uint8),
                               d["points"])
    grid.point_data["s"] = d["values"]
    w, h = (int(x) for x in d["size"])
    pl = pv.Plotter(off_screen=True, window_size=(w, h))
    pl.add_volume(grid, scalars="s", clim=tuple(d["clim"]), cmap="viridis",
                  opacity=list(d["opacity"]), opacity_unit_distance=float(d["unit"]),
                  shade=False, show_scalar_bar=False)
    pl.set_background("black")
    cam = pl.camera
    center, view = d["center"], d["view_dir"]
    cam.focal_point = tuple(center)
    cam.position = tuple(center - 10.0 * float(d["half_height"]) * view)
    cam.up = tuple(d["up"])
    cam.enable_parallel_projection()
    cam.parallel_scale = float(d["half_height"])
    pl.reset_camera_clipping_range()
    t0 = time.perf_counter()
    img = pl.screenshot(transparent_background=True, return_img=True)
    secs = time.perf_counter() - t0
    np.savez(out, image=np.ascontiguousarray(img, dtype=np.float32) / 255.0, seconds=secs)
    pl.close()


def measure(grid=20, size=256):
    """Render both and the exact reference; returns (results dict, (pyvista, ours, exact))."""
    import pyvista

    from ..plotting import plot
    from ..renderer.exact import render_reference
    from ..renderer.image import image_error
    from ..renderer.opacity import transfer_function
    from ..sorter import Camera, seismic_grid
    mesh = seismic_grid(grid)
    v = mesh.field("seismic")
    clim = (float(v.min()), float(v.max()))
    unit = float(np.sqrt(3.0)) / 4
    tf = transfer_function(clim, "viridis", unit_distance=unit)
    cam = Camera.orbit(mesh, 30.0, 20.0)
    t0 = time.perf_counter()
    ours = plot(mesh, tf=tf, camera=cam, size=(size, size)).image
    t_ours = time.perf_counter() - t0
    d = 1.0 / tf.tau_max
    s = np.linspace(clim[0], clim[1], _SAMPLES)
    with tempfile.TemporaryDirectory() as tmp:
        npz, out = os.path.join(tmp, "scene.npz"), os.path.join(tmp, "out.npz")
        np.savez(npz, points=mesh.points, tets=mesh.tets, values=v, clim=np.array(clim),
                 opacity=np.clip(tf.evaluate(s)[1] * d, 0, 1), unit=d, size=np.array([size, size]),
                 center=np.array(cam.center), view_dir=np.array(cam.view_dir),
                 up=np.array(cam.up), half_height=cam.half_height)
        r = subprocess.run([sys.executable, "-m", "tetsprite.bench.pyvista_side_by_side",
                            "--child", npz, out], capture_output=True, text=True, timeout=900)
        if r.returncode != 0:
            raise RuntimeError(f"PyVista child failed: {r.stderr.strip()[-400:]}")
        got = np.load(out)
        theirs, t_theirs = got["image"], float(got["seconds"])
    ref = render_reference(mesh, "seismic", tf, cam, size, size)
    res = {"grid": grid, "tets": mesh.n_cells, "size": size, "pyvista": pyvista.__version__,
           "tetsprite_error": image_error(ours, ref), "pyvista_error": image_error(theirs, ref),
           "empty_image_error": image_error(np.zeros_like(ref), ref),
           "tetsprite_s": t_ours, "pyvista_screenshot_s": t_theirs,
           "scene": {"clim": clim, "unit_distance": unit, "pyvista_opacity_unit_distance": d,
                     "camera": cam.to_dict()}}
    return res, (theirs, ours, ref)


def picture(images, path, gap=4):
    """PyVista | tetsprite | exact, over black, side by side (a PNG)."""
    from PIL import Image

    from ..output import atomic_write
    from ..renderer.image import to_rgb8
    rows = [to_rgb8(np.clip(im, 0, 1)) for im in images]
    sep = np.full((rows[0].shape[0], gap, 3), 255, dtype=np.uint8)
    strip = np.concatenate([rows[0], sep, rows[1], sep, rows[2]], axis=1)
    return atomic_write(path, lambda f: Image.fromarray(strip).save(f, format="PNG"))


def readme_block(doc, key="table"):
    """Markdown of a results document (``key``: ``table``)."""
    if key != "table":
        raise KeyError(key)
    r = doc["results"]
    e, p = r["tetsprite_error"], r["pyvista_error"]
    return "\n".join([
        f"The seismic grid ({r['tets']:,} tets), {r['size']}x{r['size']}, the same colours and "
        "extinction; error against the exact image (CONTRACT.md, 1/255 units, four channels):",
        "", "| renderer | RMSE | max |", "|---|---:|---:|",
        f"| PyVista {r['pyvista']} `add_volume` (VTK's unstructured ray caster) | "
        f"{p['rmse_255']:.2f} | {p['max_255']:.1f} |",
        f"| `tetsprite.plot` | {e['rmse_255']:.2f} | {e['max_255']:.1f} |",
        f"| (an empty image, for scale) | {r['empty_image_error']['rmse_255']:.2f} | "
        f"{r['empty_image_error']['max_255']:.1f} |", ""])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--grid", type=int, default=20, help="hexes per axis of the seismic grid")
    p.add_argument("--size", type=int, default=256, help="square image size")
    p.add_argument("--out", default=str(results_dir()), help="results folder")
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        _child(*a.child)
        return 0
    res, images = measure(a.grid, a.size)
    env = report.environment(gl=True)
    md = ("## PyVista's add_volume beside tetsprite.plot\n\n" + readme_block({"results": res})
          + "\n![PyVista | tetsprite | exact](pyvista_side_by_side.png)\n")
    report.write(a.out, "pyvista_side_by_side", res, md, env)
    picture(images, os.path.join(a.out, "pyvista_side_by_side.png"))
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
