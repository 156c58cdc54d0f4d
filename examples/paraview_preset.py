"""A ParaView colour-map preset (exported from ParaView's colour map editor)
used as it is, and a tetsprite transfer function written back as one.

    python examples/paraview_preset.py --out pictures

ParaView's opacity is per "Scalar Opacity Unit Distance": pass the same
unit distance and the picture has the same opacity (extinction
``-ln(1 - a) / d``, exact).  On the command line::

    tetsprite render mesh.vtu --tf preset.json --unit-distance 0.1 -o out.png
"""

import argparse
import json
import os

import numpy as np

import tetsprite
from tetsprite.sorter import TetMesh, grid_tets

#: What ParaView's "Export" writes for a preset (a list of presets).
PRESET = [{
    "ColorSpace": "Diverging", "Name": "Cool to Warm (opacity ramp)", "NanColor": [1, 1, 0],
    "RGBPoints": [0.0, 0.23, 0.299, 0.754, 0.5, 0.865, 0.865, 0.865, 1.0, 0.706, 0.016, 0.15],
    "Points": [0.0, 0.0, 0.5, 0.0, 0.4, 0.05, 0.5, 0.0, 1.0, 0.8, 0.5, 0.0],
}]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=".", help="folder for the files")
    p.add_argument("--size", type=int, default=512, help="image width and height")
    a = p.parse_args(argv)
    preset = os.path.join(a.out, "cool_to_warm.json")
    with open(preset, "w") as f:
        json.dump(PRESET, f)

    pts, tets = grid_tets(14)
    mesh = TetMesh(pts, tets, fields={"temperature": 300 + 50 * pts[:, 2] * np.sin(3 * pts[:, 0])})
    lo, hi = (float(v) for v in (mesh.field("temperature").min(), mesh.field("temperature").max()))
    tf = tetsprite.TransferFunction.from_paraview(preset, unit_distance=0.25, field_range=(lo, hi))
    path = os.path.join(a.out, "paraview_preset.png")
    tetsprite.plot(mesh, tf=tf, camera="iso", size=(a.size, a.size), screenshot=path)
    back = os.path.join(a.out, "tetsprite_preset.json")
    tf.to_paraview(back, unit_distance=0.25, name="from tetsprite")   # import it in ParaView
    print(f"{preset} -> {path}; written back as {back}")


if __name__ == "__main__":
    main()
