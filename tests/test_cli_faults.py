"""Bad input and faults at the command line: outputs that never destroy, inputs
that never mislead, options that say what they do.  Every file is made here."""

import os
import signal
import stat
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.cli import main
from tetsprite.output import (OutputError, OutputIsInputError, atomic_write, protect_inputs,
                              write_npy, write_text)


def grid_file(tmp_path, name="grid.vtu", fields=None):
    import meshio
    pts, tets = sorter.grid_tets(3)
    path = tmp_path / name
    point_data = fields(pts) if fields else {"f": pts[:, 0]}
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], point_data=point_data))
    return path


def one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def cli(*args, timeout=120, **kw):
    return subprocess.run([sys.executable, "-m", "tetsprite", *map(str, args)],
                          capture_output=True, timeout=timeout, **kw)


# ---------------------------------------------------------------- 5: output is the input
@pytest.mark.parametrize("command", [["sort", "--view", "0,0,1"], ["render", "--size", "8x8"]])
def test_output_that_is_the_input_is_refused_and_nothing_is_written(tmp_path, capsys, command):
    path = grid_file(tmp_path)
    before = path.read_bytes()
    link = tmp_path / "link.vtu"
    link.symlink_to(path.name)
    for out in (path, link, tmp_path / "." / path.name):
        assert main([command[0], str(path), *command[1:], "-o", str(out)]) == 2
        msg = one_error_line(capsys)
        assert "is the input file" in msg and str(out) in msg
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "link.vtu"]


def test_protected_inputs_refuse_every_write(tmp_path):
    src = tmp_path / "tf.json"
    src.write_text("{}")
    with protect_inputs(str(src)):
        with pytest.raises(OutputIsInputError, match="tf.json"):
            write_text(tmp_path / "tf.json", "x")
    assert src.read_text() == "{}"
    write_text(src, "y")                         # outside the block: a plain output again
    assert src.read_text() == "y"


# ---------------------------------------------------------------- 6: what is at the path
def test_symlink_is_followed_and_kept(tmp_path):
    target = tmp_path / "real.npy"
    write_npy(target, np.arange(3))
    link = tmp_path / "link.npy"
    link.symlink_to("real.npy")
    write_npy(link, np.arange(5))
    assert link.is_symlink() and np.load(target).tolist() == list(range(5))
    dangling = tmp_path / "new.npy"
    dangling.symlink_to("made.npy")
    write_npy(dangling, np.arange(2))
    assert dangling.is_symlink() and np.load(tmp_path / "made.npy").tolist() == [0, 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.npy", "made.npy", "new.npy",
                                                         "real.npy"]


def test_hard_links_all_see_the_new_content_and_mode_is_kept(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old")
    os.chmod(a, 0o640)
    os.link(a, b)
    write_text(b, "new")
    assert a.read_text() == "new" and os.stat(a).st_ino == os.stat(b).st_ino
    assert stat.S_IMODE(os.stat(a).st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_symlink_loop_is_named(tmp_path):
    loop = tmp_path / "loop.png"
    loop.symlink_to("loop.png")
    with pytest.raises(OutputError, match="symbolic link loop"):
        write_text(loop, "x")
    assert main(["info", str(loop)]) == 1


def test_devices_and_pipes_are_written_through_not_replaced(tmp_path):
    write_text("/dev/null", "nothing")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    with pytest.raises(OutputError, match="'/dev/full'") as exc:
        write_text("/dev/full", "x" * 10000)
    assert ".tmp" not in str(exc.value)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    write_text(fifo, "through the pipe")
    assert reader.communicate(timeout=30)[0] == b"through the pipe"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_dash_writes_to_stdout(tmp_path):
    path = grid_file(tmp_path)
    r = cli("sort", path, "--view", "0,0,1", "--backend", "numpy", "-o", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    import io
    order = np.load(io.BytesIO(r.stdout))
    assert sorted(order.tolist()) == list(range(135)) and b"levels" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu"]


def test_output_into_a_directory_names_it_and_leaves_nothing(tmp_path, capsys):
    path = grid_file(tmp_path)
    folder = tmp_path / "out"
    folder.mkdir()
    assert main(["sort", str(path), "--view", "0,0,1", "-o", str(folder)]) == 1
    msg = one_error_line(capsys)
    assert str(folder) in msg and "directory" in msg and ".tmp" not in msg
    assert list(folder.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "out"]


# ---------------------------------------------------------------- 7: permissions
def test_outputs_get_the_mode_plain_open_gives(tmp_path):
    old = os.umask(0o027)
    try:
        write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o640


# ---------------------------------------------------------------- 8: leftovers
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_during_a_write_leaves_no_temporary(tmp_path, signum):
    code = textwrap.dedent(f"""
        import os, signal, sys, time
        from tetsprite.output import atomic_write
        def slow(f):
            f.write(b"partial")
            f.flush()
            print("writing", flush=True)
            time.sleep(60)
        atomic_write(sys.argv[1], slow)
    """)
    out = tmp_path / "x.png"
    p = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    assert p.stdout.readline() == b"writing\n"
    p.send_signal(signum)
    p.wait(timeout=30)
    assert p.returncode != 0
    assert list(tmp_path.iterdir()) == []


def test_a_failing_write_names_the_output_not_the_temporary(tmp_path):
    def fail(f):
        raise OSError(28, "No space left on device", str(tmp_path / ".x.png.abc.tmp"))
    with pytest.raises(OutputError) as exc:
        atomic_write(tmp_path / "x.png", fail)
    assert "x.png" in str(exc.value) and ".tmp" not in str(exc.value)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- 1: ids against the type
def _hex20_grid():
    """Two quadratic hexahedra side by side: (32, 3) points, (2, 20) VTK-order ids."""
    pts, idx = [], {}

    def p(x, y, z):
        if (x, y, z) not in idx:
            idx[(x, y, z)] = len(pts)
            pts.append((x, y, z))
        return idx[(x, y, z)]
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
             (0, 4), (1, 5), (2, 6), (3, 7)]
    cells = []
    for i in range(2):
        c = [(x + 2 * i, y, z) for x, y, z in [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0),
                                               (0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2)]]
        corners = [p(*q) for q in c]
        mids = [p(*[(a + b) // 2 for a, b in zip(c[e0], c[e1])]) for e0, e1 in edges]
        cells.append(corners + mids)
    return np.array(pts, float) / 2, np.array(cells)


def _vtu(path, pts, cells, vtk_type):
    n = cells.shape[1]
    path.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" '
        'byte_order="LittleEndian"><UnstructuredGrid>'
        f'<Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(cells)}"><Points>'
        '<DataArray type="Float64" NumberOfComponents="3" format="ascii">'
        f'{" ".join(map(str, pts.ravel()))}</DataArray></Points><Cells>'
        '<DataArray type="Int64" Name="connectivity" format="ascii">'
        f'{" ".join(map(str, cells.ravel()))}</DataArray>'
        '<DataArray type="Int64" Name="offsets" format="ascii">'
        f'{" ".join(str(n * (i + 1)) for i in range(len(cells)))}</DataArray>'
        '<DataArray type="UInt8" Name="types" format="ascii">'
        f'{" ".join(str(vtk_type) for _ in cells)}</DataArray></Cells>'
        '<PointData><DataArray type="Float64" Name="f" format="ascii">'
        f'{" ".join(str(x) for x in pts[:, 0])}</DataArray></PointData>'
        '</Piece></UnstructuredGrid></VTKFile>')
    return path


def _legacy(path, pts, cells, vtk_type):
    n = cells.shape[1]
    path.write_text(
        "# vtk DataFile Version 4.2\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n"
        f"POINTS {len(pts)} double\n" + "\n".join(" ".join(map(str, q)) for q in pts) + "\n"
        f"CELLS {len(cells)} {len(cells) * (n + 1)}\n"
        + "\n".join(f"{n} " + " ".join(map(str, c)) for c in cells) + "\n"
        f"CELL_TYPES {len(cells)}\n" + "\n".join(str(vtk_type) for _ in cells) + "\n")
    return path


@pytest.mark.parametrize("writer", ["vtu", "legacy"])
def test_cells_listing_more_ids_than_their_type_are_read_by_their_count(tmp_path, writer):
    pts, cells = _hex20_grid()
    if writer == "legacy":
        pytest.importorskip("vtkmodules")
        path = _legacy(tmp_path / "h.vtk", pts, cells, 12)
    else:
        path = _vtu(tmp_path / "h.vtu", pts, cells, 12)
    mesh, rep = sorter.read_mesh_report(path)
    from tetsprite.sorter.mesh import signed_volumes
    vol = np.abs(signed_volumes(mesh.local_points, mesh.tets)).sum() / 6
    assert vol == pytest.approx(2.0)                  # the whole 2 x 1 x 1 box
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [2, 1, 1]])
    assert rep["degenerate_dropped"] == 0
    assert any("declared hexahedron (8 nodes) list 20 point ids" in n for n in rep["notes"])


@pytest.mark.parametrize("writer", ["vtu", "legacy"])
def test_a_count_no_type_of_the_family_has_is_refused_naming_the_cell(tmp_path, writer):
    pts, cells = _hex20_grid()
    bad = cells[:, :7]
    if writer == "legacy":
        pytest.importorskip("vtkmodules")
        path = _legacy(tmp_path / "h.vtk", pts, bad, 12)
    else:
        path = _vtu(tmp_path / "h.vtu", pts, bad, 12)
    with pytest.raises(sorter.MeshFileError, match=r"file cell 0 is declared hexahedron "
                                                   r"\(8 nodes\) but lists 7 point ids") as e:
        sorter.read_mesh(path)
    assert str(path) in str(e.value)


def test_info_prints_the_total_volume(tmp_path, capsys):
    pts, cells = _hex20_grid()
    assert main(["info", str(_vtu(tmp_path / "h.vtu", pts, cells, 12))]) == 0
    assert "volume           2 " in capsys.readouterr().out


def test_meshio_blocks_with_the_wrong_width_are_checked():
    from tetsprite.sorter.readers.cell_counts import check_block
    notes = []
    kind, _ = check_block("m.msh", "tetra", np.zeros((3, 10), np.int64), np.arange(3), notes)
    assert kind == "tetra10" and "read as tetra10" in notes[0]
    with pytest.raises(sorter.MeshFileError, match="m.msh: file cell 5 .* lists 9 point ids"):
        check_block("m.msh", "tetra", np.zeros((3, 9), np.int64), np.arange(5, 8), notes)


# ---------------------------------------------------------------- 2: far eyes, huge views
def test_huge_view_vectors_and_far_eyes_sort_exactly(backend):
    mesh = sorter.TetMesh(*sorter.grid_tets(3))
    topo = sorter.Topology(mesh)
    s = sorter.Sorter(topo, backend=backend)
    for v in ((1e308, 1e308, 0), (1e-320, 1e-320, 0)):
        order = s.sort(view_dir=v).order
        assert sorter.check_order(topo, order, view_dir=(1, 1, 0)) == 0
    order = s.sort(eye=(1e308,) * 3).order
    assert sorter.check_order(topo, order, view_dir=(-1, -1, -1)) == 0


@pytest.mark.parametrize("view", [dict(view_dir=(np.inf, 0, 0)), dict(view_dir=(0, 0, 0)),
                                  dict(eye=(np.nan, 0, 0))])
def test_views_that_are_not_representable_are_value_errors(view):
    mesh = sorter.TetMesh(*sorter.grid_tets(2))
    with pytest.raises(ValueError):
        sorter.Sorter(mesh, backend="numpy").sort(**view)
