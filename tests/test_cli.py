import subprocess
import sys

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.cli import main


def write_mesh(tmp_path):
    import meshio
    pts, tets = sorter.grid_tets(3)
    path = tmp_path / "grid.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], point_data={"f": pts[:, 0]}))
    return path, len(tets)


@pytest.mark.slow
def test_sort_writes_a_checked_order(tmp_path, capsys):
    path, m = write_mesh(tmp_path)
    out = tmp_path / "order.npy"
    assert main(["sort", str(path), "--view", "1,2,-3", "--check", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "0 adjacency constraints violated" in text and "M tets/s" in text
    order = np.load(out)
    assert order.dtype == np.int32 and sorted(order.tolist()) == list(range(m))
    topo = sorter.Topology(sorter.read_mesh(path))
    assert sorter.check_order(topo, order, view_dir=(1, 2, -3)) == 0
    assert main(["sort", str(path), "--eye", "5,5,5", "--back-to-front", "--check",
                 "--backend", "numpy", "-o", str(out)]) == 0
    assert sorter.check_order(topo, np.load(out), eye=(5, 5, 5), back_to_front=True) == 0


def test_info_reports_boundary_and_convexity(tmp_path, capsys):
    path, m = write_mesh(tmp_path)
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert f"{m:,} tetrahedra" in text and "convex, 1 component" in text
    assert "field            f: point" in text


def test_errors_are_one_line_and_non_zero(tmp_path, capsys):
    assert main(["info", str(tmp_path / "missing.vtu")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tetsprite: error:") and "no such file" in err[0]


def test_console_script_runs_as_a_module(tmp_path):
    path, _ = write_mesh(tmp_path)
    r = subprocess.run([sys.executable, "-m", "tetsprite", "sort", str(path), "--view", "0,0,1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "levels" in r.stdout
    r = subprocess.run([sys.executable, "-m", "tetsprite", "sort", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--view" in r.stderr


def test_render_writes_png_and_orbit_gif(tmp_path, capsys):
    from PIL import Image
    path, m = write_mesh(tmp_path)
    out = tmp_path / "img.png"
    assert main(["render", str(path), "--size", "48x32", "--view", "1,1,-1", "-o", str(out)]) == 0
    assert "M tets/s" in capsys.readouterr().out
    im = Image.open(out)
    assert im.size == (48, 32) and np.asarray(im.convert("L")).max() > 0
    assert main(["render", str(path), "--size", "32x32", "--orbit", "3", "--fragment", "paper",
                 "-o", str(tmp_path / "orbit.png")]) == 0
    assert (tmp_path / "orbit.gif").exists() and (tmp_path / "orbit_0002.png").exists()
    assert Image.open(tmp_path / "orbit.gif").n_frames == 3
    assert main(["render", str(path), "--size", "big", "-o", str(out)]) == 1


@pytest.mark.slow
def test_bench_runs_a_benchmark_script(tmp_path, capsys):
    assert main(["bench", "sort", "--grids", "3", "--repeat", "1", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "sort_throughput.md").exists() and (tmp_path / "sort_throughput.json").exists()
    assert "Sort throughput" in capsys.readouterr().out
