"""``tetsprite info``'s facts: describe_file on every file with volume cells,
mesh_info, and format_info with and without a read report."""
import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.testing import data_file
from tetsprite.sorter.info import count_coincident, describe_file, format_info, mesh_info

VOLUME_FILES = [
    "bluntfin/bluntfinxyz.bin", "can/can.vtu", "comb/comb_tets.vtu", "comb/combxyz.bin",
    "disk_out_ref/disk_out_ref.ex2", "hexa/hexa.vtk", "mixed_small/CylinderLinear.vtk",
    "mixed_small/PentaHexa.vtk", "mixed_small/tetraMesh.vtk", "mixed_small/uGridEx.vtk",
    "post_vtk/post.vtk", "sfepy/cube_cylinder.mesh", "sfepy/elbow.mesh",
    "sfepy/matrix_fiber.mesh", "sfepy/perfusion_micro3d.mesh", "sfepy/piezo_mesh_micro.vtk",
    "sfepy/wheelset.vtk", "skfem_msh/box.msh", "skfem_msh/cuubat.msh",
    "skfem_msh/quadratic_sphere_tet.msh", "spx/spx.inp", "spx/spx.kvsml", "spx/spx_havs.off",
    "vtk_cells/Hexahedron.vtu",
    "vtk_cells/Pyramid.vtu", "vtk_cells/Tetra.vtu", "vtk_cells/Voxel.vtu", "vtk_cells/Wedge.vtu",
]


def _line(lines, label):
    hits = [ln for ln in lines if ln.startswith(f"  {label}")]
    assert hits, f"no {label!r} line in:\n" + "\n".join(lines)
    return hits


@pytest.mark.parametrize("rel", VOLUME_FILES)
def test_info_of_every_file_with_volume_cells(rel):
    lines = describe_file(data_file(rel))
    assert lines[0] == str(data_file(rel))
    for label in ("read by", "file cells", "file points", "cells", "points", "faces",
                  "boundary ", "flipped cells", "degenerate cells", "duplicate points",
                  "inverted cells", "non-manifold"):
        _line(lines, label)
    assert "boundary" in _line(lines, "faces")[0]
    assert ("convex" in _line(lines, "boundary ")[0]
            and "component(s), volume / hull volume" in _line(lines, "boundary ")[0])


def test_info_shows_types_fields_and_repairs():
    lines = describe_file(data_file("disk_out_ref/disk_out_ref.ex2"))
    text = "\n".join(lines)
    assert "file cells       7,472 hexahedron" in text
    assert "split            7,472 hexahedron -> 44,832 tetrahedra" in text
    assert "field            Temp: point, 1 component, range [293.15, 913.15]" in text
    assert "field            V: point, 3 components, range [0, 22.4188] of the magnitude" in text
    assert "passed over      meshio: " in text and "KeyError" in text
    assert "boundary         not convex, 1 component(s), volume / hull volume 0.78" in text
    lines = describe_file(data_file("post_vtk/post.vtk"))
    assert "88 merged" in _line(lines, "duplicate points")[0]
    lines = describe_file(data_file("mixed_small/PentaHexa.vtk"))
    text = "\n".join(lines)
    assert "60 penta_prism, 150 hexa_prism" in text and "field            scalar1: cell" in text
    assert "collapsed cells  42" in text and "150 in the file" in _line(lines, "inverted cells")[0]
    lines = describe_file(data_file("spx/spx.inp"))
    assert "1 (dropped)" in _line(lines, "degenerate cells")[0]
    lines = describe_file(data_file("mixed_small/uGridEx.vtk"))
    assert "(not volume cells)" in _line(lines, "ignored")[0]
    assert "13 left out" in _line(lines, "unused points")[0]


def test_info_of_unreadable_files_raises_one_line():
    for rel in ("mixed_small/blow.vtk", "spx/spx_coord.dat"):
        with pytest.raises(sorter.MeshFileError) as err:
            describe_file(data_file(rel))
        assert "\n" not in str(err.value)


def test_mesh_info_counts_and_convexity():
    pts, tets = sorter.grid_tets(3)
    mesh = sorter.TetMesh(pts, tets, fields={"x": pts[:, 0]})
    info = mesh_info(mesh)
    assert info["convex"] and info["components"] == 1
    assert info["volume_over_hull"] == pytest.approx(1.0)
    assert info["duplicate_points"] == 0 and info["cells"] == len(tets)
    lines = format_info("grid", info)                        # no report: the short form
    assert f"  cells            {len(tets):,} tetrahedra" in lines
    assert any(ln.startswith("  field            x: point, range") for ln in lines)
    assert not any(ln.startswith("  read by") for ln in lines)


def test_count_coincident():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0]], float)
    assert count_coincident(p) == 3 and count_coincident(p[:1]) == 0
