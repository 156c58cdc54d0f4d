"""Quickstart from meshio: a hexahedral mesh in memory (or any file meshio reads).

    python examples/quickstart_meshio.py --out pictures

``tetsprite.plot`` takes a ``meshio.Mesh`` as it is: hexahedra, wedges and
pyramids are split into tetrahedra conformingly; the first non-constant point
field is shown over its range.  ``tetsprite.plot("file.vtu")`` does the same
from a file.
"""

import argparse
import os

import meshio
import numpy as np

import tetsprite


def hex_grid(n):
    """An n^3 grid of hexahedra on the unit cube as a meshio.Mesh with one field."""
    x = np.linspace(0, 1, n + 1)
    pts = np.stack(np.meshgrid(x, x, x, indexing="ij"), -1).reshape(-1, 3)
    i = np.arange((n + 1) ** 3).reshape((n + 1,) * 3)
    c = i[:-1, :-1, :-1].ravel()
    sx, sy, sz = (n + 1) ** 2, n + 1, 1
    hexes = np.stack([c, c + sx, c + sx + sy, c + sy,
                      c + sz, c + sx + sz, c + sx + sy + sz, c + sy + sz], axis=1)
    field = np.sin(4 * pts[:, 0]) * np.cos(3 * pts[:, 1]) + pts[:, 2]
    return meshio.Mesh(pts, [("hexahedron", hexes)],
                       point_data={"constant": np.ones(len(pts)), "u": field})


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=".", help="folder for the picture")
    p.add_argument("--size", type=int, default=512, help="image width and height")
    p.add_argument("--n", type=int, default=16, help="hexahedra per axis")
    a = p.parse_args(argv)
    path = os.path.join(a.out, "quickstart_meshio.png")
    pic = tetsprite.plot(hex_grid(a.n), cmap="coolwarm", opacity="sigmoid", camera="+x",
                         size=(a.size, a.size), screenshot=path)
    print(pic, "->", path)


if __name__ == "__main__":
    main()
