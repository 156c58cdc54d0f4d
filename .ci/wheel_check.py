#!/usr/bin/env python3
"""What a user gets from the wheel: build it from this checkout, install it (not
editable) into a fresh virtual environment, and from a folder outside the checkout
run the command line and the import.  Exits non-zero with the failing step."""

import argparse
import glob
import os
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]


def step(title, cmd, cwd, env=None, timeout=900):
    print(f"wheel-check: {title}: {' '.join(map(str, cmd))}", flush=True)
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=timeout)
    if r.returncode != 0:
        sys.stdout.write(r.stdout[-4000:])
        sys.stderr.write(r.stderr[-4000:])
        sys.exit(f"wheel-check: FAILED at '{title}' (exit {r.returncode})")
    return r.stdout


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default=str(ROOT.parent / "shared" / "data"),
                   help="the real-mesh collection (a file of it is sorted and rendered)")
    a = p.parse_args()
    a.data = os.path.abspath(a.data)
    with tempfile.TemporaryDirectory(prefix="tetsprite-wheel-") as tmp:
        tmp = pathlib.Path(tmp)
        step("build the wheel", [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                                 "-w", tmp / "dist", ROOT], cwd=ROOT)
        (whl,) = glob.glob(str(tmp / "dist" / "tetsprite-*.whl"))
        step("fresh venv", [sys.executable, "-m", "venv", tmp / "venv"], cwd=tmp)
        py = tmp / "venv" / "bin" / "python"
        step("install the wheel", [py, "-m", "pip", "install", "-q", "-c", ROOT / "constraints.txt",
                                   whl], cwd=tmp)
        run = tmp / "run"
        run.mkdir()
        env = dict(os.environ, PYTHONPATH="")
        tetsprite = tmp / "venv" / "bin" / "tetsprite"
        print(step("version", [tetsprite, "--version"], cwd=run, env=env).strip())
        out = step("import", [py, "-c",
                              "import importlib.metadata as m, sys, tetsprite; "
                              "d = m.distribution('tetsprite'); "
                              "tops = sorted(set(d.read_text('top_level.txt').split())); "
                              "print(tetsprite.__file__, tops); "
                              "assert tops == ['tetsprite'], tops; "
                              "assert 'site-packages' in tetsprite.__file__"], cwd=run, env=env)
        print(out.strip())
        mesh = pathlib.Path(a.data) / "comb" / "comb_tets.vtu"
        if not mesh.exists():
            mesh = run / "grid.vtu"
            print(f"wheel-check: {a.data} has no comb/comb_tets.vtu; writing a generated grid instead")
            step("write a mesh", [py, "-c",
                                  "import meshio; from tetsprite.sorter import grid_tets; "
                                  "p, t = grid_tets(6); meshio.write('grid.vtu', meshio.Mesh(p, "
                                  "[('tetra', t)], point_data={'f': p[:, 0] * p[:, 1]}))"],
                 cwd=run, env=env)
        print(step("sort --check", [tetsprite, "sort", mesh, "--view", "0.3,0.5,-0.8", "--check",
                                    "--resolution", "128x128"], cwd=run, env=env))
        print(step("render", [tetsprite, "render", mesh, "--size", "96x96", "-o", "x.png"],
                   cwd=run, env=env))
        step("the image", [py, "-c", "from PIL import Image; import numpy as np; "
                           "a = np.asarray(Image.open('x.png')); "
                           "assert a.shape == (96, 96, 3) and a.max() > 0, a.shape"], cwd=run, env=env)
        step("bench from the wheel", [tetsprite, "bench", "sort", "--help"], cwd=run, env=env)
    print("wheel-check: the installed wheel works")


if __name__ == "__main__":
    main()
