"""Bad input at the reader and the renderer: cells whose ids disagree with
their type, far views, NaN values, files that hang or eat the machine, sizes
beyond the driver or the memory, faces shared by three or more cells.  Every
file is made here."""

import os
import subprocess
import sys

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.cli import main
from tetsprite.testing import grid_file, one_error_line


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
        scene.set_field("f")                       # a new time step: said once, not again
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
        r = subprocess.run([sys.executable, "-m", "tetsprite", "info", str(path)],
                           capture_output=True, timeout=60)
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
    with pytest.raises(GLError, match="larger than the GL driver's largest framebuffer"):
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


def test_a_cell_lying_on_a_face_inside_another_cell_is_split_off(tmp_path):
    """A tetrahedron listed first whose face is the inner face of a hexahedron's
    split: the hexahedron keeps its own inner face, the tetrahedron is split off."""
    from itertools import combinations

    import meshio
    from tetsprite.sorter.cells import split_cells
    pts = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    hexa = np.array([[0, 1, 3, 2, 4, 5, 7, 6]])
    tets = split_cells("hexahedron", hexa).tets
    seen = {}
    for i, t in enumerate(tets):
        for f in combinations(sorted(t.tolist()), 3):
            seen.setdefault(f, []).append(i)
    face, (t1, _) = next((f, v) for f, v in seen.items() if len(v) == 2)
    points = np.vstack([pts, pts[tets[t1]].mean(axis=0)])
    path = tmp_path / "inner.vtu"
    meshio.write(str(path), meshio.Mesh(points, [("tetra", np.array([[*face, 8]])),
                                                 ("hexahedron", hexa)],
                                        point_data={"f": points[:, 0]}))
    mesh, rep = sorter.read_mesh_report(path)
    assert rep["non_manifold"]["detached_cells"] == [0]
    topo = sorter.Topology(mesh)
    res = sorter.Sorter(topo, backend="numpy").sort(view_dir=(0.3, 0.2, -1))
    assert sorted(res.order.tolist()) == list(range(mesh.n_cells))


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
