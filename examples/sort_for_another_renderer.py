"""The standalone sort feeding another renderer: matplotlib draws the cells as
translucent splats in tetsprite's exact back-to-front order (painter's
algorithm).  No OpenGL is involved: the sorter needs numpy (OpenCL makes it
fast); any renderer that draws cells in a given order can use it.

    python examples/sort_for_another_renderer.py --out pictures

From the command line: ``tetsprite sort MESH --view 1,2,-3 -o order.npy``.
"""

import argparse
import os

import numpy as np

import tetsprite
from tetsprite.sorter import seismic_grid


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=".", help="folder for the picture and the order")
    p.add_argument("--size", type=int, default=512, help="image width and height (pixels)")
    p.add_argument("--grid", type=int, default=12, help="hexes per axis")
    a = p.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mesh = seismic_grid(a.grid)
    view = np.array([1.0, 0.6, -0.8])
    res = tetsprite.Sorter(mesh).sort(view_dir=view)            # front to back
    order = res.order[::-1]                                         # painters want back to front
    assert tetsprite.check_order(tetsprite.Topology(mesh), order, view_dir=view,
                                 back_to_front=True) == 0
    np.save(os.path.join(a.out, "order.npy"), order)

    cam = tetsprite.Camera.framing(mesh, view_dir=view)
    right, up, _ = cam.basis()
    centres = mesh.points[mesh.tets].mean(axis=1)[order]     # far to near
    value = mesh.field("seismic")[mesh.tets].mean(axis=1)[order]
    x, y = centres @ right, centres @ up
    fig = plt.figure(figsize=(a.size / 100, a.size / 100), dpi=100, facecolor="black")
    ax = fig.add_axes([0, 0, 1, 1], facecolor="black")
    ax.scatter(x, y, c=value, cmap="viridis", s=4, alpha=np.clip(value * 1.5, 0.02, 1),
               linewidths=0)                                      # drawn in array order
    ax.set_aspect("equal")
    ax.axis("off")
    path = os.path.join(a.out, "sort_for_another_renderer.png")
    fig.savefig(path, facecolor="black")
    print(f"{mesh.n_cells:,} cells sorted on {res.backend}; splats drawn back to front -> {path}")


if __name__ == "__main__":
    main()
