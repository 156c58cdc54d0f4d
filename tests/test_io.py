"""read_mesh on every file of the shared collection, and the conversion checks:
conforming splits (no non-manifold face, the input's volume, the input's
boundary), repairs, fields, readers and their failures."""
import functools
import itertools
import sys

import numpy as np
import pytest

from tetsprite import sorter
import tetsprite.sorter.info  # noqa: F401
from tetsprite.testing import data_file
from tetsprite.sorter.cells import FACES, VOXEL_TO_HEX, rows_in
from tetsprite.sorter.io import read_mesh_report, read_raw

# file, read options, tetrahedra, points, reader (prefix), volume tolerance of the split
CASES = [
    ("bluntfin/bluntfin_tets.vtu", {"drop_degenerate": True}, 187_318, 40_921, "meshio", None),
    ("bluntfin/bluntfinxyz.bin", {}, 224_759, 40_921, "PLOT3D", 1e-9),
    ("bluntfin/bluntfinq.bin", {}, 224_759, 40_921, "PLOT3D", None),
    ("can/can.vtu", {}, 28_800, 6_724, "vtk XML", 2e-3),
    ("comb/comb_tets.vtu", {}, 215_040, 47_025, "meshio", None),
    ("comb/combxyz.bin", {}, 258_048, 47_025, "PLOT3D", 1e-5),
    ("disk_out_ref/disk_out_ref.ex2", {}, 44_832, 8_499, "Exodus II via netCDF4", 1e-9),
    ("hexa/hexa.vtk", {}, 63_888, 12_167, "meshio", 1e-9),
    ("mixed_small/CylinderLinear.vtk", {}, 1_522, 465, "vtk legacy", None),
    ("mixed_small/PentaHexa.vtk", {}, 2_028, 401, "vtk legacy", 2e-3),  # curved faces
    ("mixed_small/tetraMesh.vtk", {}, 160, 55, "meshio", None),
    ("mixed_small/uGridEx.vtk", {}, 14, 14, "vtk legacy", 1e-9),
    ("post_vtk/post.vtk", {}, 8_750, 2_200, "meshio", None),
    ("sfepy/cube_cylinder.mesh", {}, 54_517, 10_490, "meshio", None),
    ("sfepy/elbow.mesh", {}, 8_161, 1_823, "meshio", None),
    ("sfepy/matrix_fiber.mesh", {}, 11_712, 2_421, "meshio", 1e-9),
    ("sfepy/perfusion_micro3d.mesh", {}, 18_161, 3_728, "meshio", None),
    ("sfepy/piezo_mesh_micro.vtk", {}, 42_744, 8_918, "meshio", None),
    ("sfepy/wheelset.vtk", {}, 21_934, 5_457, "meshio", None),
    ("skfem_msh/box.msh", {}, 1_105, 358, "meshio", None),
    ("skfem_msh/cuubat.msh", {}, 1_391, 419, "meshio", None),
    ("skfem_msh/quadratic_sphere_tet.msh", {}, 722, 214, "meshio", None),
    ("spx/spx.inp", {"drop_degenerate": True}, 12_935, 2_896, "meshio", None),
    ("spx/spx.kvsml", {"drop_degenerate": True}, 12_935, 2_896, "KVSML", None),
    ("spx/spx_havs.off", {"drop_degenerate": True}, 12_935, 2_896, "HAVS", None),
    ("vtk_cells/Hexahedron.vtu", {}, 6, 8, "meshio", 1e-12),
    ("vtk_cells/Pyramid.vtu", {}, 2, 5, "meshio", 1e-12),
    ("vtk_cells/Tetra.vtu", {}, 1, 4, "meshio", None),
    ("vtk_cells/Voxel.vtu", {}, 6, 8, "vtk XML", 1e-12),
    ("vtk_cells/Wedge.vtu", {}, 3, 6, "meshio", 1e-12),
]
IDS = [c[0] for c in CASES]
SPLIT = [c for c in CASES if c[5] is not None]


@functools.lru_cache(maxsize=None)
def _read(rel, items=()):
    return read_mesh_report(data_file(rel), **dict(items))


def read(rel, **kw):
    return _read(rel, tuple(sorted(kw.items())))


@pytest.mark.parametrize("rel, kw, tets, points, reader, tol", CASES, ids=IDS)
def test_every_file_reads_into_a_mesh_whose_topology_builds(rel, kw, tets, points, reader, tol):
    mesh, rep = read(rel, **kw)
    assert (mesh.n_cells, mesh.n_points) == (tets, points)
    assert rep["reader"].startswith(reader)
    assert rep["tets"] == tets and len(rep["file_cell"]) == tets
    sorter.Topology(mesh)                       # no NonManifoldError
    assert mesh.tets.dtype == np.int32 and set(rep["fields"]) == set(mesh.fields)


def _faces(raw, point_map):
    """Every face of every volume cell in mesh ids, cyclic order, collapsed
    vertices removed: list of (L, (f, L) int64 rings, (f,) int64 cells)."""
    tet = ((0, 1, 2), (0, 1, 3), (1, 2, 3), (0, 2, 3))
    rings = {}
    for b in raw.blocks:
        kind, conn = b.kind, b.conn
        if conn is None or not (kind in FACES or kind in ("voxel", "tetra")):
            continue
        if kind == "voxel":
            kind, conn = "hexahedron", conn[:, VOXEL_TO_HEX]
        g = point_map[conn]
        for f in (FACES[kind] if kind != "tetra" else tet):
            r = g[:, list(f)]
            s = np.sort(r, axis=1)
            ok = (s[:, 1:] != s[:, :-1]).all(axis=1)
            rings.setdefault(len(f), []).append((r[ok], b.rows[ok]))
            for ring, row in zip(r[~ok], b.rows[~ok]):       # collapsed: drop repeats
                ring = list(dict.fromkeys(ring.tolist()))
                if len(ring) >= 3:
                    rings.setdefault(len(ring), []).append((np.array([ring]), np.array([row])))
    return [(L, np.concatenate([x for x, _ in v]), np.concatenate([y for _, y in v]))
            for L, v in sorted(rings.items())]


def _triples(rings):
    """(f * C(L, 3), 3) sorted vertex triples inside each face."""
    L = rings.shape[1]
    return np.concatenate([np.sort(rings[:, list(c)], axis=1)
                           for c in itertools.combinations(range(L), 3)])


def _cell_volumes(points, raw):
    """Volume of each volume cell by the divergence theorem over its faces,
    each face fanned from its vertex centroid (independent of any diagonal)."""
    total = 0.0
    for b in raw.blocks:
        kind, conn = b.kind, b.conn
        if conn is None or kind not in FACES and kind not in ("voxel", "tetra"):
            continue
        if kind == "tetra":
            p = points[conn]
            total += np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0], np.cross(
                p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))).sum() / 6
            continue
        if kind == "voxel":
            kind, conn = "hexahedron", conn[:, VOXEL_TO_HEX]
        c0 = points[conn].mean(axis=1, keepdims=True)
        v = np.zeros(len(conn))
        for f in FACES[kind]:
            P = points[conn[:, list(f)]] - c0
            cf = P.mean(axis=1)
            for i in range(len(f)):
                v += np.einsum("ij,ij->i", cf, np.cross(P[:, i], P[:, (i + 1) % len(f)])) / 6
        total += np.abs(v).sum()
    return total


@pytest.mark.parametrize("rel, kw, tets, points, reader, tol", SPLIT, ids=[c[0] for c in SPLIT])
def test_split_meshes_keep_the_volume_and_the_boundary_of_the_cells(rel, kw, tets, points,
                                                                     reader, tol):
    mesh, rep = read(rel, **kw)
    raw = read_raw(data_file(rel))[0]
    p = mesh.local_points
    t = mesh.tets
    vol = np.einsum("ij,ij->i", p[t[:, 1]] - p[t[:, 0]],
                    np.cross(p[t[:, 2]] - p[t[:, 0]], p[t[:, 3]] - p[t[:, 0]])).sum() / 6
    ref = _cell_volumes(raw.points - mesh.offset, raw)
    assert abs(vol - ref) <= tol * ref
    # faces of the input: listed by two cells = interior, by one = boundary
    groups = _faces(raw, rep["point_map"])
    keys = np.concatenate([np.pad(np.sort(r, axis=1), ((0, 0), (0, 6 - L)), constant_values=-1)
                           for L, r, _ in groups])
    _, inv, cnt = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    once = (cnt == 1)[inv.ravel()]
    start = np.cumsum([0] + [len(r) for _, r, _ in groups])
    topo = sorter.Topology(mesh)
    tri = np.unique(np.sort(topo.boundary_triangles().astype(np.int64), axis=1), axis=0)
    bnd = [(L, r[once[s0:s0 + len(r)]]) for (L, r, _), s0 in zip(groups, start)]
    inner = [(L, r[~once[s0:s0 + len(r)]]) for (L, r, _), s0 in zip(groups, start)]
    # a triangle face glued onto half of a boundary quad (uGridEx.vtk) pairs up with it
    quads = [r for L, r in bnd if L == 4]
    bt = [r for L, r in bnd if L == 3]
    glued = 0
    if quads and bt:
        glued = int(rows_in(np.sort(bt[0], axis=1), _triples(quads[0])).sum())
    assert glued == rep["forced_diagonals"]
    assert len(tri) == sum((L - 2) * len(r) for L, r in bnd) - 2 * glued
    # each boundary triangle lies in a boundary face of the input, none in an interior one
    assert rows_in(tri, np.concatenate([_triples(r) for L, r in bnd])).all()
    inner_t = [_triples(r) for L, r in inner if len(r)]
    assert not inner_t or not rows_in(tri, np.concatenate(inner_t)).any()
    # boundary quads are cut along the diagonal through their smallest vertex
    if not rep["forced_diagonals"] and quads:
        q = quads[0]
        r = np.argmin(q, axis=1)
        rot = q[np.arange(len(q))[:, None], (r[:, None] + np.arange(4)) % 4]
        halves = np.concatenate([rot[:, [0, 1, 2]], rot[:, [0, 2, 3]]])
        assert rows_in(np.sort(halves, axis=1), tri).all()


def test_pentahexa_reports_its_two_collapsed_shared_faces_and_stays_manifold():
    mesh, rep = read("mixed_small/PentaHexa.vtk")
    shared = rep["shared_collapsed_faces"]
    assert len(shared) == 2
    assert sorted(len(s["cells"]) for s in shared) == [12, 30]
    assert all(len(set(s["points"])) == 1 for s in shared)   # each collapsed to one point
    assert rep["non_manifold"] is None and rep["collapsed_cells"] == 42
    assert rep["cells_in_file"] == {"penta_prism": 60, "hexa_prism": 150}
    assert any("vanish" in n for n in rep["notes"])
    strict = sorter.read_mesh(data_file("mixed_small/PentaHexa.vtk"), non_manifold="error")
    sorter.Topology(strict)


def _write_vtk(path, points, cells, point_data=None, cell_data=None):
    import meshio
    meshio.write(str(path), meshio.Mesh(points, cells, point_data=point_data or {},
                                        cell_data=cell_data or {}))


def _fan_of_three(tmp_path):
    """Three tetrahedra on one face: two above it (overlapping), one below."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, 1], [0.3, 0.3, 2],
                    [0.2, 0.2, -1]], float)
    path = tmp_path / "fan.vtk"
    _write_vtk(path, pts, [("tetra", np.array([[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]]))],
               point_data={"f": pts[:, 2]})
    return path


def test_faces_of_three_cells_are_split_off_or_refused(tmp_path):
    path = _fan_of_three(tmp_path)
    mesh, rep = read_mesh_report(path)
    nm = rep["non_manifold"]
    assert nm["faces"] == [[0, 1, 2]] and nm["cells"] == [[0, 1, 2]]
    assert nm["detached_cells"] == [1] and nm["duplicated_points"] == 4
    topo = sorter.Topology(mesh)
    assert mesh.n_points == 10 and topo.n_interior == 1
    assert np.allclose(mesh.fields["f"][6:], [0, 0, 0, 2])   # copies carry the field
    with pytest.raises(sorter.NonManifoldError, match=r"fan.vtk: 1 faces .*points \[0, 1, 2\].*"
                                                      r"cells \[0, 1, 2\]"):
        sorter.read_mesh(path, non_manifold="error")


def test_files_without_volume_cells_say_what_they_hold():
    with pytest.raises(sorter.MeshFileError, match=r"blow.vtk: holds no tetrahedra or other "
                                                   r"volume cells \(129 quad, 928 triangle"):
        sorter.read_mesh(data_file("mixed_small/blow.vtk"))
    with pytest.raises(sorter.MeshFileError, match=r"ex28.msh: holds no .*1,178 triangle"):
        sorter.read_mesh(data_file("skfem_msh/ex28.msh"))


@pytest.mark.parametrize("rel", ["spx/spx_coord.dat", "spx/spx_connect.dat",
                                 "spx/KVS.data_README.md"])
def test_files_that_are_not_meshes_give_one_clear_line(rel):
    with pytest.raises(sorter.MeshFileError) as err:
        sorter.read_mesh(data_file(rel))
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(data_file(rel))) and "cannot read it" in msg


def test_errors_name_the_file_and_the_place(tmp_path):
    with pytest.raises(sorter.MeshFileError, match="no such file"):
        sorter.read_mesh(tmp_path / "missing.vtu")
    with pytest.raises(sorter.MeshFileError, match="is a directory"):
        sorter.read_mesh(tmp_path)
    with pytest.raises(sorter.DegenerateCellError, match=r"spx.inp: 1 cells .*file cell 0"):
        sorter.read_mesh(data_file("spx/spx.inp"))
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [np.nan, 0, 0]], float)
    _write_vtk(tmp_path / "nan.vtk", pts, [("tetra", np.array([[0, 1, 2, 4]]))])
    with pytest.raises(sorter.NonFiniteError, match="nan.vtk: 1 points .*file point 4"):
        sorter.read_mesh(tmp_path / "nan.vtk")
    _write_vtk(tmp_path / "unused.vtk", pts, [("tetra", np.array([[0, 1, 2, 3]]))],
               point_data={"bad": np.array([0, 1, 2, 3, np.nan]), "g": np.arange(5.0)})
    mesh, rep = read_mesh_report(tmp_path / "unused.vtk")
    assert mesh.n_points == 4 and rep["unused_points"] == 1 and "g" in mesh.fields
    _write_vtk(tmp_path / "range.vtk", pts[:4], [("tetra", np.array([[0, 1, 2, 9]]))])
    with pytest.raises(sorter.IndexRangeError, match="range.vtk: 1 tetra cells .*file cell 0"):
        sorter.read_mesh(tmp_path / "range.vtk")


def test_the_spx_formats_agree():
    """AVS UCD (through meshio, which reorders its tetrahedra), KVSML and HAVS:
    the same cells; KVSML and HAVS keep the raw order, 12,924 tets inverted."""
    inp, r1 = read("spx/spx.inp", drop_degenerate=True)
    kvs, r2 = read("spx/spx.kvsml", drop_degenerate=True)
    havs, r3 = read("spx/spx_havs.off", drop_degenerate=True)
    assert r1["inverted_cells"] == 11 and r2["inverted_cells"] == r3["inverted_cells"] == 12_924
    assert np.allclose(kvs.points, havs.points) and np.allclose(kvs.points, inp.points, atol=1e-5)
    assert np.array_equal(np.sort(kvs.tets, axis=1), np.sort(havs.tets, axis=1))
    assert np.array_equal(np.sort(kvs.tets, axis=1), np.sort(inp.tets, axis=1))
    assert np.allclose(kvs.fields["value"], inp.fields["density"], atol=1e-6)
    assert np.allclose(havs.fields["value"], inp.fields["density"], atol=1e-6)


def test_kvsml_damage_is_named(tmp_path):
    src = data_file("spx/spx.kvsml").parent
    for name in ("spx.kvsml", "spx_coord.dat", "spx_value.dat"):
        (tmp_path / name).write_bytes((src / name).read_bytes())
    conn = (src / "spx_connect.dat").read_bytes()
    (tmp_path / "spx_connect.dat").write_bytes(conn[:len(conn) // 2])
    with pytest.raises(sorter.MeshFileError, match=r"spx.kvsml: .*Connection holds [\d,]+ "
                                                   r"values, 51,744 expected"):
        sorter.read_mesh(tmp_path / "spx.kvsml")
    (tmp_path / "spx_connect.dat").write_bytes(b"99999, " + conn)
    with pytest.raises(sorter.MeshFileError, match="51,744 expected"):
        sorter.read_mesh(tmp_path / "spx.kvsml")
    (tmp_path / "spx_connect.dat").write_bytes(b"99999, " + conn[conn.index(b",") + 1:])
    with pytest.raises(sorter.IndexRangeError, match="spx.kvsml: 1 tetra cells .*file cell 0"):
        sorter.read_mesh(tmp_path / "spx.kvsml")
    (tmp_path / "spx_connect.dat").unlink()
    with pytest.raises(sorter.MeshFileError, match="spx_connect.dat is missing"):
        sorter.read_mesh(tmp_path / "spx.kvsml")


def test_exodus_read_by_netcdf4_matches_vtk_and_joins_vector_fields():
    pytest.importorskip("vtkmodules")
    from tetsprite.sorter.readers.exodus import read_exodus
    from tetsprite.sorter.readers.vtk_reader import read_vtk
    path = str(data_file("disk_out_ref/disk_out_ref.ex2"))
    a, b = read_exodus(path), read_vtk(path)
    ca, cb = a.blocks[0].conn, b.blocks[0].conn       # VTK numbers the nodes its own way
    assert np.allclose(a.points[ca], b.points[cb])
    assert set(a.point_data) == set(b.point_data) and a.point_data["V"].shape == (8499, 3)
    for k in a.point_data:
        assert np.allclose(a.point_data[k][ca], b.point_data[k][cb])
    mesh, rep = read("disk_out_ref/disk_out_ref.ex2")
    assert any("KeyError" in r for r in rep["passed_over"])     # meshio's known failure
    assert {"V_magnitude", "V_x", "V_y", "V_z", "Temp"} <= set(mesh.fields)


def test_missing_optional_readers_name_the_extra(monkeypatch):
    import tetsprite.sorter.readers.vtk_reader as vr
    monkeypatch.setattr(vr, "_import", lambda: None)
    monkeypatch.setitem(sys.modules, "netCDF4", None)
    for rel in ("can/can.vtu", "disk_out_ref/disk_out_ref.ex2"):
        with pytest.raises(sorter.MeshFileError, match=r"pip install tetsprite\[io\]") as err:
            sorter.read_mesh(data_file(rel))
        assert "\n" not in str(err.value)


def test_exodus_without_netcdf4_is_read_by_vtk(monkeypatch):
    pytest.importorskip("vtkmodules")
    monkeypatch.setitem(sys.modules, "netCDF4", None)
    mesh, rep = read_mesh_report(data_file("disk_out_ref/disk_out_ref.ex2"))
    assert rep["reader"].startswith("vtk ExodusII") and mesh.n_cells == 44_832
    assert {"V_magnitude", "Temp"} <= set(mesh.fields)


def test_truncated_classic_netcdf_is_refused_before_any_reader(tmp_path):
    pytest.importorskip("netCDF4")
    data = data_file("disk_out_ref/disk_out_ref.ex2").read_bytes()
    (tmp_path / "cut.ex2").write_bytes(data[:-4000])     # netCDF would read zeros there
    with pytest.raises(sorter.MeshFileError, match=r"cut.ex2: cannot read it \(truncated: "
                                                   r"700,400 bytes"):
        sorter.read_mesh(tmp_path / "cut.ex2")


def test_plot3d_pairs_grids_with_their_q_files():
    from tetsprite.sorter.readers.plot3d import plot3d_pair
    mesh, rep = read("comb/combxyz.bin")
    assert rep["cells_in_file"] == {"hexahedron": 43_008} and rep["dims"] == [(57, 33, 25)]
    assert rep["q"].endswith("combq.bin") and "big-endian" in rep["layout"]
    lo, hi = mesh.fields["density"].min(), mesh.fields["density"].max()
    assert abs(lo - 0.198) < 1e-3 and abs(hi - 0.710) < 1e-3
    assert not mesh.fields["energy"].any()
    assert {"momentum_magnitude", "momentum_x", "momentum_y", "momentum_z"} <= set(mesh.fields)
    mesh, rep = read("bluntfin/bluntfinxyz.bin")
    assert rep["cells_in_file"] == {"hexahedron": 37_479} and rep["merged_points"] == 39
    assert rep["collapsed_cells"] == 39 and rep["freestream"][0]["mach"] == pytest.approx(2.95)
    assert any("484 bytes after the q data" in n for n in rep["notes"])
    g = str(data_file("bluntfin/bluntfinxyz.bin"))
    assert plot3d_pair(g)[1].endswith("bluntfinq.bin")
    assert plot3d_pair(g.replace("xyz.bin", "q.bin"))[0] == g


def _plot3d(path, dims, order=">", prec=4, markers=False, blocks=1, iblank=False):
    """A PLOT3D grid (blocks stacked in z, sharing a layer) and its q file."""
    a, b, c = dims
    i, j, k = (x.ravel(order="F").astype(float) for x in
               np.meshgrid(np.arange(a), np.arange(b), np.arange(c), indexing="ij"))
    f, n = f"{order}f{prec}", a * b * c

    def wrap(x):
        if not markers:
            return x
        size = np.array([len(x)], f"{order}i4").tobytes()
        return size + x + size
    head = (np.array([blocks], f"{order}i4").tobytes() if blocks > 1 else b"") + \
        np.array(list(dims) * blocks, f"{order}i4").tobytes()
    body = b"".join(np.concatenate([i, j, k + m * (c - 1)]).astype(f).tobytes()
                    + (np.ones(n, f"{order}i4").tobytes() if iblank else b"")
                    for m in range(blocks))
    path.write_bytes(wrap(head) + wrap(body))
    q = np.concatenate([[0.5, 0, 1e6, 0], np.arange(5 * n)]).astype(f).tobytes() * blocks
    (path.parent / path.name.replace("xyz", "q")).write_bytes(wrap(head) + wrap(q))


@pytest.mark.parametrize("layout", [dict(), dict(order="<"), dict(prec=8), dict(markers=True),
                                    dict(blocks=2), dict(iblank=True)],
                         ids=["big", "little", "double", "markers", "two-blocks", "iblank"])
def test_plot3d_layouts_are_recognised(tmp_path, layout):
    path = tmp_path / "gridxyz.bin"
    _plot3d(path, (3, 4, 2), **layout)
    mesh, rep = read_mesh_report(path)
    nb = layout.get("blocks", 1)
    assert rep["cells_in_file"] == {"hexahedron": 6 * nb} and mesh.n_cells == 36 * nb
    assert rep["merged_points"] == 12 * (nb - 1)          # the blocks share a layer
    assert rep["freestream"][0]["mach"] == 0.5
    assert np.allclose(mesh.fields["density"][:3], [0, 1, 2])
    assert len(sorter.Topology(mesh).boundary) == 2 * (2 * 6 + 2 * 3 * nb + 2 * 2 * nb)


def test_plot3d_declared_sizes_are_checked_before_reading(tmp_path):
    path = tmp_path / "hugexyz.bin"
    path.write_bytes(np.array([10 ** 4, 10 ** 4, 10 ** 4], ">i4").tobytes() + bytes(64))
    with pytest.raises(sorter.MeshFileError, match="not a PLOT3D grid file"):
        sorter.read_mesh(path)
    _plot3d(tmp_path / "okxyz.bin", (3, 3, 3))
    q = tmp_path / "okq.bin"
    q.write_bytes(q.read_bytes()[:100])
    with pytest.raises(sorter.MeshFileError, match="okq.bin: q file is truncated"):
        sorter.read_mesh(tmp_path / "okxyz.bin")
    q.unlink()
    mesh, rep = read_mesh_report(tmp_path / "okxyz.bin")
    assert not mesh.fields and any("no q file" in n for n in rep["notes"])


def test_voxels_that_meshio_drops_are_read_by_vtk():
    pytest.importorskip("vtkmodules")
    mesh, rep = read("vtk_cells/Voxel.vtu")
    assert rep["cells_in_file"] == {"voxel": 1} and mesh.n_flipped == 0
    assert any("cannot handle" in r for r in rep["passed_over"])


def test_reference_cells_of_vtk_need_no_flipping():
    for name in ("Hexahedron", "Pyramid", "Tetra", "Voxel", "Wedge"):
        mesh, rep = read(f"vtk_cells/{name}.vtu")
        assert mesh.n_flipped == 0 and rep["inverted_cells"] == 0, name


def test_fields_point_cell_vector_and_selection(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -2]], float)
    tets = np.array([[0, 1, 2, 3], [0, 2, 1, 4]])
    _write_vtk(tmp_path / "f.vtk", pts, [("tetra", tets)],
               point_data={"u": pts}, cell_data={"c": [np.array([1.0, 3.0])]})
    mesh, rep = read_mesh_report(tmp_path / "f.vtk")
    assert set(mesh.fields) == {"u_magnitude", "u_x", "u_y", "u_z", "c"}
    assert np.allclose(mesh.fields["u_magnitude"], np.linalg.norm(pts, axis=1))
    # shared points: volume-weighted (volumes 1/6 and 2/6): (1 + 2 * 3) / 3
    assert np.allclose(mesh.fields["c"], [7 / 3, 7 / 3, 7 / 3, 1, 3])
    info = {f["name"]: f for f in rep["fields_in_file"]}
    assert info["u"]["association"] == "point" and info["u"]["components"] == 3
    assert info["c"]["association"] == "cell" and info["c"]["range"] == [1.0, 3.0]
    assert set(sorter.read_mesh(tmp_path / "f.vtk", field="u").fields) == {
        "u_magnitude", "u_x", "u_y", "u_z"}
    assert set(sorter.read_mesh(tmp_path / "f.vtk", field="u_y").fields) == {"u_y"}
    with pytest.raises(sorter.MeshFileError, match=r"no point field 'v' \(point fields: u_m"):
        sorter.read_mesh(tmp_path / "f.vtk", field="v")
    with pytest.raises(sorter.MeshFileError, match="point fields: Pressure"):
        sorter.read_mesh(data_file("post_vtk/post.vtk"), field="Temperature")


def test_duplicate_points_are_merged_unless_asked_not_to():
    mesh, rep = read("post_vtk/post.vtk")
    assert rep["merged_points"] == 88 and mesh.n_points == 2_200
    raw = sorter.read_mesh(data_file("post_vtk/post.vtk"), merge_tol=None)
    assert raw.n_points == 2_288 and sorter.info.count_coincident(raw.points) == 88
    assert sorter.info.count_coincident(mesh.points) == 0


def test_quadratic_tetrahedra_linearised_or_subdivided():
    mesh, rep = read("skfem_msh/quadratic_sphere_tet.msh")
    assert rep["linearised"] == {"tetra10": 722} and any("linearised" in n for n in rep["notes"])
    fine, rep2 = read("skfem_msh/quadratic_sphere_tet.msh", quadratic="subdivide")
    assert fine.n_cells == 8 * 722 and rep2["subdivided"] == {"tetra10": 722}
    sorter.Topology(fine)

    def volume(m):
        p, t = m.local_points, m.tets
        return np.einsum("ij,ij->i", p[t[:, 1]] - p[t[:, 0]],
                         np.cross(p[t[:, 2]] - p[t[:, 0]], p[t[:, 3]] - p[t[:, 0]])).sum() / 6
    assert volume(mesh) < volume(fine) < 4 / 3 * np.pi * 0.5 ** 3   # closer to the sphere


def test_pieces_of_a_pvtu_are_joined(tmp_path):
    pytest.importorskip("vtkmodules")
    pts, tets = sorter.grid_tets(2)
    half = len(tets) // 2
    for name, part in (("a", tets[:half]), ("b", tets[half:])):
        used = np.unique(part)
        local = np.searchsorted(used, part)
        _write_vtk(tmp_path / f"{name}.vtu", pts[used], [("tetra", local)],
                   point_data={"f": pts[used, 0]})
    (tmp_path / "all.pvtu").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="0.1" '
        'byte_order="LittleEndian">\n<PUnstructuredGrid GhostLevel="0">\n'
        '<PPointData><PDataArray type="Float64" Name="f"/></PPointData>\n'
        '<PPoints><PDataArray type="Float64" NumberOfComponents="3"/></PPoints>\n'
        '<Piece Source="a.vtu"/>\n<Piece Source="b.vtu"/>\n</PUnstructuredGrid>\n</VTKFile>\n')
    mesh, rep = read_mesh_report(tmp_path / "all.pvtu")
    assert mesh.n_cells == len(tets) and mesh.n_points == len(pts) and rep["merged_points"] > 0
    whole = sorter.Topology(sorter.TetMesh(pts, tets))
    assert len(sorter.Topology(mesh).boundary) == len(whole.boundary)


def test_readme_facts_of_the_collection():
    facts = {  # file: (cells in the file, extra report facts)
        "comb/comb_tets.vtu": ({"tetra": 215_040}, {}),
        "bluntfin/bluntfin_tets.vtu": ({"tetra": 187_395},
                                       {"merged_points": 39, "degenerate_dropped": 77}),
        "hexa/hexa.vtk": ({"hexahedron": 10_648}, {"points_in_file": 12_167}),
        "disk_out_ref/disk_out_ref.ex2": ({"hexahedron": 7_472}, {"points_in_file": 8_499}),
        "can/can.vtu": ({"hexahedron": 4_800}, {"points_in_file": 6_724}),
        "post_vtk/post.vtk": ({"tetra": 8_750}, {"merged_points": 88}),
        "spx/spx.inp": ({"tetra": 12_936}, {"degenerate_dropped": 1}),
        "mixed_small/tetraMesh.vtk": ({"tetra": 160}, {"inverted_cells": 80}),
        "sfepy/matrix_fiber.mesh": ({"hexahedron": 1_952}, {}),
        "mixed_small/uGridEx.vtk": ({"vertex": 1, "line": 2, "triangle": 2, "triangle_strip": 1,
                                     "polygon": 1, "quad": 1, "tetra": 2, "hexahedron": 2}, {}),
    }
    for rel, (cells, extra) in facts.items():
        kw = {"drop_degenerate": True} if rel.startswith(("spx", "bluntfin")) else {}
        mesh, rep = read(rel, **kw)
        assert rep["cells_in_file"] == cells, rel
        for k, v in extra.items():
            assert rep[k] == v, (rel, k)
    info = sorter.info.mesh_info(read("spx/spx.inp", drop_degenerate=True)[0])
    assert abs(info["volume_over_hull"] - 0.68) < 0.01 and not info["convex"]


def _write_exodus(path):
    """Two element blocks sharing a quad: a hexahedron and a wedge, with a nodal
    vector (U_X, U_Y, U_Z), a nodal scalar and an element scalar in both blocks."""
    netCDF4 = pytest.importorskip("netCDF4")
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1],
                    [1, 1, 1], [0, 1, 1], [2, 0, 0], [2, 0, 1]], float)
    hexa = np.array([[1, 2, 3, 4, 5, 6, 7, 8]])
    wedge = np.array([[2, 9, 3, 6, 10, 7]])
    with netCDF4.Dataset(str(path), "w", format="NETCDF3_64BIT_OFFSET") as d:
        d.api_version, d.version, d.floating_point_word_size, d.title = 5.0, 5.0, 8, "two blocks"
        d.file_size = 1
        for name, n in (("len_string", 33), ("len_name", 33), ("num_dim", 3), ("num_nodes", 10),
                        ("num_elem", 2), ("num_el_blk", 2), ("num_el_in_blk1", 1),
                        ("num_nod_per_el1", 8), ("num_el_in_blk2", 1), ("num_nod_per_el2", 6),
                        ("num_nod_var", 4), ("num_elem_var", 1), ("time_step", None)):
            d.createDimension(name, n)
        d.createVariable("time_whole", "f8", ("time_step",))[:] = [0.0]
        d.createVariable("eb_status", "i4", ("num_el_blk",))[:] = [1, 1]
        d.createVariable("eb_prop1", "i4", ("num_el_blk",))[:] = [10, 20]
        d.variables["eb_prop1"].setncattr("name", "ID")
        for i, c in enumerate("xyz"):
            d.createVariable(f"coord{c}", "f8", ("num_nodes",))[:] = pts[:, i]
        cn = d.createVariable("coor_names", "S1", ("num_dim", "len_name"))
        cn[:] = netCDF4.stringtochar(np.array(["x", "y", "z"], "S33"))
        for i, (conn, kind) in enumerate(((hexa, "HEX8"), (wedge, "WEDGE6")), start=1):
            v = d.createVariable(f"connect{i}", "i4", (f"num_el_in_blk{i}", f"num_nod_per_el{i}"))
            v[:] = conn
            v.elem_type = kind
        names = ["U_X", "U_Y", "U_Z", "T"]
        nv = d.createVariable("name_nod_var", "S1", ("num_nod_var", "len_name"))
        nv[:] = netCDF4.stringtochar(np.array(names, "S33"))
        for j, vals in enumerate([pts[:, 0], pts[:, 1], pts[:, 2], 10 + pts[:, 0]], start=1):
            d.createVariable(f"vals_nod_var{j}", "f8", ("time_step", "num_nodes"))[0, :] = vals
        ev = d.createVariable("name_elem_var", "S1", ("num_elem_var", "len_name"))
        ev[:] = netCDF4.stringtochar(np.array(["P"], "S33"))
        d.createVariable("elem_var_tab", "i4", ("num_el_blk", "num_elem_var"))[:] = [[1], [1]]
        d.createVariable("vals_elem_var1eb1", "f8", ("time_step", "num_el_in_blk1"))[0, :] = [1]
        d.createVariable("vals_elem_var1eb2", "f8", ("time_step", "num_el_in_blk2"))[0, :] = [3]
    return pts


def test_exodus_blocks_join_and_carry_their_variables(tmp_path):
    path = tmp_path / "two.exo"
    pts = _write_exodus(path)
    mesh, rep = read_mesh_report(path)
    assert rep["reader"].startswith("Exodus II via netCDF4")
    assert rep["cells_in_file"] == {"hexahedron": 1, "wedge": 1} and mesh.n_cells == 9
    assert mesh.n_points == 10 and sorter.Topology(mesh).n_interior == 6 + 2 + 2
    assert np.allclose(mesh.fields["U_magnitude"], np.linalg.norm(pts, axis=1))
    assert np.allclose(mesh.fields["T"], 10 + pts[:, 0])
    assert mesh.fields["P"][0] == 1 and mesh.fields["P"][8] == 3     # hexa only, wedge only
    assert 1 < mesh.fields["P"][1] < 3                              # shared: volume-weighted
    pytest.importorskip("vtkmodules")
    from tetsprite.sorter.readers.build import build_mesh
    from tetsprite.sorter.readers.vtk_reader import read_vtk
    other, rep2 = build_mesh(read_vtk(str(path)), str(path))       # blocks re-joined by node id
    assert other.n_cells == 9 and other.n_points == 10 and rep2["merged_points"] == 0
    assert sorter.Topology(other).n_interior == 10 and set(other.fields) == set(mesh.fields)
