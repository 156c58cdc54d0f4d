"""Every script in examples/ runs on small data and writes what it says."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"

CASES = {
    "quickstart_pyvista.py": (["--n", "8"], ["quickstart_pyvista.png"], "pyvista"),
    "quickstart_meshio.py": (["--n", "4"], ["quickstart_meshio.png"], "meshio"),
    "time_series_movie.py": (["--steps", "3"], ["wave.mp4", "step_0002.vtu"], "imageio_ffmpeg"),
    "paraview_preset.py": ([], ["paraview_preset.png", "tetsprite_preset.json"], None),
    "orbit.py": (["--frames", "3", "--grid", "4"], ["orbit.gif"], None),
    "sort_for_another_renderer.py": (["--grid", "4"], ["sort_for_another_renderer.png",
                                                       "order.npy"], "matplotlib"),
}


def test_every_example_is_tested():
    if not EXAMPLES.is_dir():
        pytest.skip("examples/ is not beside the tests (installed package)")
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(CASES)


@pytest.mark.gl
@pytest.mark.parametrize("name", sorted(CASES))
def test_example_runs(name, tmp_path):
    if not EXAMPLES.is_dir():
        pytest.skip("examples/ is not beside the tests (installed package)")
    args, outputs, needs = CASES[name]
    if needs:
        pytest.importorskip(needs)
    r = subprocess.run([sys.executable, str(EXAMPLES / name), "--out", str(tmp_path),
                        "--size", "48", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    for out in outputs:
        assert (tmp_path / out).stat().st_size > 0, out
    pngs = [tmp_path / o for o in outputs if o.endswith(".png")]
    if pngs:
        from PIL import Image
        assert np.asarray(Image.open(pngs[0]).convert("L")).max() > 20    # not a blank picture
