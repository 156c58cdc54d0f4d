"""A time series to an MP4: a numbered file set (as a simulation writes it),
read as one series, rendered with the mesh resident and only the scalars
uploaded per step, over a colour range fixed across steps.

    python examples/time_series_movie.py --out movie

The same from the command line::

    tetsprite info 'movie/step_*.vtu'
    tetsprite render 'movie/step_*.vtu' --all-steps -o movie/wave.mp4
"""

import argparse
import os

import meshio
import numpy as np

import tetsprite
from tetsprite.renderer import Renderer
from tetsprite.renderer.formats import MovieWriter, check_output
from tetsprite.renderer.opacity import transfer_function
from tetsprite.sorter import Camera, grid_tets


def write_steps(folder, n=12, steps=12):
    """A damped wave whose source moves: step_0000.vtu ... (one mesh, new values)."""
    pts, tets = grid_tets(n)
    for k in range(steps):
        r = np.linalg.norm(pts - (0.2 + 0.6 * k / max(steps - 1, 1), 0.4, 0.6), axis=1)
        wave = np.abs(np.sin(2 * np.pi * r / 0.25)) * np.exp(-2 * r)
        meshio.write(os.path.join(folder, f"step_{k:04d}.vtu"),
                     meshio.Mesh(pts, [("tetra", tets)], point_data={"wave": wave}))
    return os.path.join(folder, "step_*.vtu")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=".", help="folder for the files and the movie")
    p.add_argument("--size", type=int, default=384, help="image width and height")
    p.add_argument("--steps", type=int, default=12, help="time steps")
    p.add_argument("--format", default="mp4", choices=["mp4", "gif"], help="movie format")
    a = p.parse_args(argv)
    movie = os.path.join(a.out, f"wave.{a.format}")
    check_output(movie)                                  # before any work: .mp4 needs imageio-ffmpeg
    ts = tetsprite.read(write_steps(a.out, steps=a.steps))
    print(ts, "static mesh:", ts.static_mesh)
    mesh = ts.mesh(0)
    clim = ts.value_range("wave")                        # one range for every frame: no flicker
    tf = transfer_function(clim, "viridis", unit_distance=np.sqrt(3) / 4)
    cam = Camera.orbit(mesh, 35, 25)
    with Renderer(a.size, a.size) as r, MovieWriter(movie, fps=6) as out:
        scene = r.scene(mesh, tf=tf, values=ts.values("wave", 0))
        for k in range(len(ts)):
            scene.set_field(ts.values("wave", k))        # 4 B per vertex, nothing else
            out.add(r.render(scene, cam).image)
    print(f"{len(ts)} steps -> {movie} ({scene.bytes_field:,} B uploaded per step)")


if __name__ == "__main__":
    main()
