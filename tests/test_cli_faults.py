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
    kw.setdefault("stdout", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "tetsprite", *map(str, args)],
                          stderr=subprocess.PIPE, timeout=timeout, **kw)


# ---------------------------------------------------------------- 5: output is the input
@pytest.mark.parametrize("command", [["sort", "--view", "0,0,1"], ["render", "--size", "8x8"]])
def test_output_that_is_the_input_is_refused_and_nothing_is_written(tmp_path, capsys, command):
    path = grid_file(tmp_path)
    before = path.read_bytes()
    link = tmp_path / "link.vtu"
    link.symlink_to(path.name)
    os.link(path, tmp_path / "hard.vtu")
    for out in (path, link, tmp_path / "." / path.name, tmp_path / "hard.vtu"):
        assert main([command[0], str(path), *command[1:], "-o", str(out)]) == 2
        msg = one_error_line(capsys)
        assert "is the input file" in msg and str(out) in msg
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "hard.vtu", "link.vtu"]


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
    r = cli("sort", path, "--view", "0,0,1", "--backend", "numpy", "-o", "/dev/stdout",
            cwd=tmp_path)
    assert r.returncode == 0 and np.load(io.BytesIO(r.stdout)).tolist() == order.tolist()
    with open(tmp_path / "redirected.npy", "wb") as f:      # stdout is a regular file
        r = cli("sort", path, "--view", "0,0,1", "--backend", "numpy", "-o", "/dev/stdout",
                cwd=tmp_path, stdout=f)
    assert r.returncode == 0 and np.load(tmp_path / "redirected.npy").tolist() == order.tolist()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "redirected.npy"]


def test_render_to_stdout_is_a_png(tmp_path, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path)
    r = cli("render", path, "--size", "16x16", "-o", "-", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith(b"\x89PNG\r\n"), r.stderr
    r = cli("render", path, "--size", "16x16", "--orbit", "2", "-o", "-", cwd=tmp_path)
    assert r.returncode == 2 and b"--orbit" in r.stderr and not r.stdout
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


# ---------------------------------------------------------------- 3: the default field
def test_default_field_is_the_first_that_varies():
    pts, tets = sorter.grid_tets(2)
    mesh = sorter.TetMesh(pts, tets, fields={"a_density": np.ones(len(pts)),
                                             "b_nan": np.where(pts[:, 0] > 0.5, np.nan, 2.0),
                                             "c_temp": pts[:, 2]})
    assert mesh.default_field() == "c_temp"      # b_nan is constant where it has values
    flat = sorter.TetMesh(pts, tets, fields={"z": np.ones(len(pts)), "y": np.zeros(len(pts))})
    assert flat.default_field() == "y"
    assert sorter.TetMesh(pts, tets).default_field() is None


def test_render_picks_the_varying_field(tmp_path, capsys, renderer):
    renderer(8, 8)                                       # skips without EGL
    path = grid_file(tmp_path, fields=lambda p: {"density": np.ones(len(p)), "temp": p[:, 0]})
    out = tmp_path / "a.png"
    assert main(["render", str(path), "--size", "24x24", "-o", str(out)]) == 0
    assert "field 'temp'" in capsys.readouterr().out and out.exists()


def test_an_empty_image_is_an_error_unless_allowed(tmp_path, capsys, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path, fields=lambda p: {"density": np.ones(len(p))})
    out = tmp_path / "a.png"
    assert main(["render", str(path), "--size", "24x24", "-o", str(out)]) == 1
    msg = one_error_line(capsys)
    assert "image is empty" in msg and "'density'" in msg and "[1, 1]" in msg
    assert "--allow-empty" in msg and not out.exists()
    assert main(["render", str(path), "--size", "24x24", "--allow-empty", "-o", str(out)]) == 0
    assert out.exists()


# ---------------------------------------------------------------- 4: NaN field values
def test_a_nan_keeps_the_field_and_renders_transparent(tmp_path, caplog, renderer):
    from tetsprite.renderer.exact import render_reference
    from tetsprite.renderer.image import image_error
    from tetsprite.renderer.transfer import TransferFunction
    r = renderer(32, 32)
    path = grid_file(tmp_path, fields=lambda p: {"f": np.where(
        (p == p.max(axis=0)).all(axis=1), np.nan, p[:, 0] + p[:, 1])})
    mesh, rep = sorter.read_mesh_report(path)
    assert mesh.n_missing("f") == 1 and any("NaN" in n for n in rep["notes"])
    tf = TransferFunction.from_colormap("viridis", field_range=mesh.field_range("f"), tau_max=4)
    cam = sorter.Camera.default(mesh)
    with caplog.at_level("WARNING", logger="tetsprite"):
        scene = r.scene(mesh, field="f", tf=tf)
    said = [m for m in caplog.messages if "NaN" in m]
    assert len(said) == 1 and "1 of 64 points" in said[0]
    image = r.render(scene, cam).image
    ref = render_reference(mesh, "f", tf, cam, 32, 32)
    assert np.isfinite(ref).all() and ref[..., 3].max() > 0.1
    err = image_error(image, ref)
    assert err["max_255"] < 8 and err["rmse_255"] < 1
    # the cells touching the NaN point are left out, as in an explicit order without them
    keep = ~np.isnan(mesh.field("f"))[mesh.tets].any(axis=1)
    full = sorter.TetMesh(mesh.points, mesh.tets[keep], fields={"f": np.nan_to_num(
        mesh.field("f"), nan=0.0)})
    assert image_error(render_reference(full, "f", tf, cam, 32, 32), ref)["max_255"] < 1e-3
    scene.release()


def test_a_field_that_is_all_nan_is_an_error(tmp_path, capsys, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path, fields=lambda p: {"f": np.full(len(p), np.nan),
                                                 "g": p[:, 0]})
    assert main(["info", str(path)]) == 0
    assert "no values (all NaN)" in capsys.readouterr().out
    assert main(["render", str(path), "--field", "f", "-o", str(tmp_path / "x.png")]) == 1
    assert "NaN at every point" in one_error_line(capsys)
    with pytest.raises(sorter.NonFiniteError, match="no value at any point"):
        sorter.read_mesh(path, field="f")


# ---------------------------------------------------------------- 9: inputs that hang or eat
def test_devices_pipes_and_directories_are_refused_in_one_line(tmp_path):
    fifo = tmp_path / "mesh.vtk"
    os.mkfifo(fifo)
    for path, what in (("/dev/zero", "character device"), (fifo, "named pipe"),
                       (tmp_path, "directory")):
        r = cli("info", path, timeout=60)
        err = r.stderr.decode().strip().splitlines()
        assert r.returncode == 1 and len(err) == 1 and what in err[0], err


def test_plot3d_sniffing_reads_the_head_only(tmp_path, monkeypatch):
    from tetsprite.sorter.readers import plot3d
    path = tmp_path / "blob.unknown"
    path.write_bytes(np.array([1000, 1000, 1000], "<i4").tobytes() + b"\0" * 100_000)
    monkeypatch.setattr(plot3d, "_bytes", lambda p: pytest.fail("read the whole file"))
    assert not plot3d.looks_like_plot3d(str(path))


def test_large_allocations_are_estimated_first(monkeypatch):
    from tetsprite.sorter.memory import OutOfMemoryError
    mesh = sorter.TetMesh(*sorter.grid_tets(4))
    monkeypatch.setenv("TETSPRITE_MEMORY_LIMIT", "10K")
    with pytest.raises(OutOfMemoryError, match=r"topology of 320 tetrahedra needs about .* "
                                               r"more than the 0 MiB available"):
        sorter.Topology(mesh)
    monkeypatch.setenv("TETSPRITE_MEMORY_LIMIT", "1G")
    assert sorter.Topology(mesh).n_cells == 320


def test_the_exact_reference_estimates_its_memory(monkeypatch):
    from tetsprite.renderer.exact import render_reference
    from tetsprite.renderer.transfer import TransferFunction
    from tetsprite.sorter.memory import OutOfMemoryError
    mesh = sorter.TetMesh(*sorter.grid_tets(2), fields={"f": np.arange(27.0)})
    monkeypatch.setenv("TETSPRITE_MEMORY_LIMIT", "1M")
    with pytest.raises(OutOfMemoryError, match="exact reference of a 4000x4000 image"):
        render_reference(mesh, "f", TransferFunction.from_colormap("viridis"),
                         sorter.Camera.default(mesh), 4000, 4000)


# ---------------------------------------------------------------- 10: huge framebuffers
def test_framebuffers_too_large_say_so(monkeypatch, renderer):
    from tetsprite.renderer.context import GLError
    from tetsprite.renderer.draw import Renderer
    from tetsprite.sorter.memory import OutOfMemoryError
    limit = renderer(8, 8).info["max_texture_size"]
    with pytest.raises(GLError, match=f"larger than the GL driver's largest framebuffer"):
        Renderer(limit + 1, 16)
    monkeypatch.setenv("TETSPRITE_MEMORY_LIMIT", "64M")
    with pytest.raises(OutOfMemoryError, match=r"2048x2048 rgba32f framebuffer \(64 MiB\) "
                                               r"and its image needs about"):
        Renderer(2048, 2048)


def test_the_largest_accepted_size_fails_clearly_on_a_software_renderer(renderer, tmp_path,
                                                                       capsys):
    from tetsprite.renderer.context import GLError
    from tetsprite.renderer.draw import Renderer
    from tetsprite.sorter.memory import OutOfMemoryError
    if not renderer(8, 8).info.get("software"):
        pytest.skip("a hardware driver may well allocate 4 GiB")
    with pytest.raises((GLError, OutOfMemoryError), match="16384x16384 rgba32f framebuffer"):
        Renderer(16384, 16384)
    path = grid_file(tmp_path)
    assert main(["render", str(path), "--size", "16384x16384", "-o",
                 str(tmp_path / "x.png")]) == 1
    assert "16384x16384 rgba32f framebuffer (4.0 GiB)" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu"]


# ---------------------------------------------------------------- 11-13: camera options
def test_negative_vectors_need_no_equals_sign(tmp_path, capsys):
    path = grid_file(tmp_path)
    assert main(["sort", str(path), "--view", "-1,0,0", "--check"]) == 0
    assert "0 adjacency constraints violated" in capsys.readouterr().out
    assert main(["sort", str(path), "--eye", "-3,-2,-1", "--check"]) == 0
    assert "0 adjacency constraints violated" in capsys.readouterr().out


@pytest.mark.parametrize("options", [["--view", "1,0,0", "--eye", "3,3,3"],
                                     ["--view", "1,0,0", "--azimuth", "30"],
                                     ["--target", "0,0,0"],
                                     ["--azimuth", "inf"], ["--elevation", "nan"],
                                     ["--view", "inf,0,0"]])
def test_conflicting_or_non_finite_camera_options_are_usage_errors(tmp_path, capsys, options):
    path = grid_file(tmp_path)
    out = tmp_path / "x.png"
    assert main_exit(["render", str(path), *options, "-o", str(out)]) == 2
    assert "error" in capsys.readouterr().err and not out.exists()


def main_exit(argv):
    try:
        return main(argv)
    except SystemExit as exc:                      # argparse's usage errors
        return exc.code


def test_each_camera_option_works_alone(tmp_path, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path)
    for options in (["--view", "-1,-1,-1"], ["--eye", "-2,-2,-3", "--target", "0.5,0.5,0.5"],
                    ["--azimuth", "40"], ["--elevation", "30"], ["--eye", "3,3,3"]):
        out = tmp_path / "x.png"
        assert main(["render", str(path), "--size", "16x16", *options, "-o", str(out)]) == 0
        out.unlink()


def test_render_honours_backend_opencl(tmp_path, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path)
    env = dict(os.environ, TETSPRITE_OPENCL_DEVICE="no-such-device-anywhere")
    r = cli("render", path, "--size", "16x16", "--backend", "opencl", "-o", tmp_path / "x.png",
            env=env)
    err = r.stderr.decode().strip().splitlines()
    assert r.returncode == 1 and "no OpenCL device found" in err[-1], err
    assert not (tmp_path / "x.png").exists()
    r = cli("render", path, "--size", "16x16", "--backend", "numpy", "-o", tmp_path / "x.png",
            env=env)
    assert r.returncode == 0 and (tmp_path / "x.png").exists()


# ---------------------------------------------------------------- 14: nothing done, non-zero
def test_demo_and_bench_fail_when_they_did_nothing(tmp_path, capsys):
    assert main(["demo", "--size", "0x0", "-o", str(tmp_path / "d.png")]) == 1
    assert "size" in one_error_line(capsys) and not (tmp_path / "d.png").exists()
    assert main(["bench", "real-meshes", "--data", str(tmp_path / "nonexistent"),
                 "--out", str(tmp_path / "out")]) == 1
    assert "no data folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["bench", "real-meshes", "--data", str(tmp_path / "empty"),
                 "--out", str(tmp_path / "out")]) == 1


# ---------------------------------------------------------------- 15: messages
def test_messages_say_what_and_where(tmp_path, capsys):
    mesh = sorter.TetMesh(*sorter.grid_tets(2))
    with pytest.raises(ValueError, match="width must be a positive integer"):
        sorter.PixelGrid.covering(mesh, view_dir=(0, 0, 1), width=0)
    from tetsprite.renderer.transfer import TransferFunction
    tf = tmp_path / "tf.json"
    tf.write_text('{"s": [1, 0], "rgb": [[0, 0, 0], [1, 1, 1]], "tau": [1, 1]}')
    with pytest.raises(ValueError, match="tf.json"):
        TransferFunction.from_json(str(tf))
    path = grid_file(tmp_path)
    assert main(["render", str(path), "--tf", "/dev/zero", "-o", str(tmp_path / "x.png")]) == 1
    assert "'/dev/zero' is not a regular file" in one_error_line(capsys)
    loop = tmp_path / "loop.vtu"
    loop.symlink_to("loop.vtu")
    assert main(["info", str(loop)]) == 1
    assert "symbolic link loop" in one_error_line(capsys)


# ---------------------------------------------------------------- 16: non-manifold faces
def _overlapping_blocks(tmp_path):
    """Three hexahedra: a column of two, and a copy of the upper one (a second
    block overlapping the first along its interface)."""
    import meshio
    pts = np.array([[x, y, z] for z in (0, 1, 2) for y in (0, 1) for x in (0, 1)], float)

    def hexa(z):
        p = [z * 4, z * 4 + 1, z * 4 + 3, z * 4 + 2]
        return p + [v + 4 for v in p]
    path = tmp_path / "blocks.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("hexahedron", np.array([hexa(0), hexa(1)])),
                                              ("hexahedron", np.array([hexa(1)]))],
                                        point_data={"f": pts[:, 2]}))
    return path


def test_cells_beyond_two_at_a_face_are_really_split_off(tmp_path):
    mesh, rep = sorter.read_mesh_report(_overlapping_blocks(tmp_path))
    assert rep["non_manifold"]["detached_cells"] == [2]
    topo = sorter.Topology(mesh)
    order = sorter.Sorter(topo, backend="numpy").sort(view_dir=(0.2, 0.3, -1)).order
    assert sorted(order.tolist()) == list(range(mesh.n_cells))


def test_faces_that_cannot_be_split_apart_are_refused_naming_the_file(tmp_path, monkeypatch):
    from tetsprite.sorter.readers import build
    path = _overlapping_blocks(tmp_path)
    monkeypatch.setattr(build, "detach_cells",
                        lambda points, tets, rows, faces: (tets, np.arange(len(points)), []))
    with pytest.raises(sorter.NonManifoldError, match=r"blocks.vtu: .*cannot be split apart "
                                                      r".*shared by file cells \[0, 1, 2\]"):
        sorter.read_mesh(path)


def test_a_huge_sparse_file_is_refused_before_it_is_read(tmp_path, monkeypatch):
    from tetsprite.sorter.memory import OutOfMemoryError
    path = tmp_path / "huge.vtk"
    with open(path, "wb") as f:
        f.write(b"# vtk DataFile Version 4.2\n")
        f.truncate(64 << 30)                  # 64 GiB, no blocks on disk
    monkeypatch.setenv("TETSPRITE_MEMORY_LIMIT", "8G")
    with pytest.raises(OutOfMemoryError, match=r"reading .*huge.vtk \(64.0 GiB\) needs about "
                                               r"128.0 GiB of memory, more than the 8.0 GiB"):
        sorter.read_mesh(path)
