"""Quickstart from PyVista: any PyVista data set, one line, a correct picture.

    python examples/quickstart_pyvista.py --out pictures

Replaces ``grid.plot(volume=True)``: the image-data grid below is split into
tetrahedra (5 per voxel, conforming), sorted exactly and rendered.
"""

import argparse
import os

import numpy as np
import pyvista as pv

import tetsprite


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=".", help="folder for the picture")
    p.add_argument("--size", type=int, default=512, help="image width and height")
    p.add_argument("--n", type=int, default=24, help="grid points per axis")
    a = p.parse_args(argv)

    grid = pv.ImageData(dimensions=(a.n, a.n, a.n), spacing=(1 / (a.n - 1),) * 3)
    r = np.linalg.norm(grid.points - (0.3, 0.35, 0.8), axis=1)
    grid.point_data["wave"] = np.abs(np.sin(2 * np.pi * r / 0.3)) * np.exp(-1.6 * r)

    pic = tetsprite.plot(grid, cmap="inferno", camera="iso", size=(a.size, a.size),
                         screenshot=os.path.join(a.out, "quickstart_pyvista.png"))
    print(pic, "->", os.path.join(a.out, "quickstart_pyvista.png"))


if __name__ == "__main__":
    main()
