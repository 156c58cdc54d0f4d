"""An orbit around a mesh as one movie (GIF here; .mp4 with imageio-ffmpeg).

    python examples/orbit.py --out movie

The command line does the same with ``tetsprite render MESH --orbit 36 -o spin.mp4``.
"""

import argparse
import os

from tetsprite.renderer import Renderer
from tetsprite.renderer.formats import MovieWriter
from tetsprite.renderer.opacity import transfer_function
from tetsprite.sorter import Camera, seismic_grid


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=".", help="folder for the movie")
    p.add_argument("--size", type=int, default=320, help="image width and height")
    p.add_argument("--frames", type=int, default=24, help="frames in one turn")
    p.add_argument("--grid", type=int, default=20, help="hexes per axis of the seismic grid")
    p.add_argument("-o", "--output", default="orbit.gif", help="movie name (.gif or .mp4)")
    a = p.parse_args(argv)
    mesh = seismic_grid(a.grid)
    peak = float(mesh.field("seismic").max())
    tf = transfer_function((0.05 * peak, 0.7 * peak), "magma", opacity="linear",
                           unit_distance=0.08, peak=0.9)
    path = os.path.join(a.out, a.output)
    with Renderer(a.size, a.size) as r, MovieWriter(path, fps=12, background=(0.05, 0.05, 0.08)) as movie:
        scene = r.scene(mesh, field="seismic", tf=tf)
        for k in range(a.frames):
            movie.add(r.render(scene, Camera.orbit(mesh, 360 * k / a.frames, 20)).image)
    print(f"{a.frames} frames of {mesh.n_cells:,} tets -> {path}")


if __name__ == "__main__":
    main()
