"""Real meshes from the shared collection: an order comes back and passes the
adjacency check (MPVO is exact only on convex meshes; these are not, so the
adjacency check is what holds here)."""
import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.testing import data_file

CASES = [
    ("comb/comb_tets.vtu", {}, 215_040),
    ("spx/spx.inp", {"drop_degenerate": True}, 12_935),
    ("bluntfin/bluntfin_tets.vtu", {"drop_degenerate": True}, None),
    ("post_vtk/post.vtk", {}, 8_750),
    ("skfem_msh/box.msh", {}, 1_105),
    ("sfepy/elbow.mesh", {}, 8_161),
]


@pytest.mark.parametrize("rel, kw, cells", CASES, ids=[c[0] for c in CASES])
def test_real_mesh_orders_pass_the_adjacency_check(rel, kw, cells, backend):
    mesh = sorter.read_mesh(data_file(rel), **kw)
    if cells is not None:
        assert mesh.n_cells == cells
    topo = sorter.Topology(mesh)
    s = sorter.Sorter(topo, backend=backend)
    lo, hi = mesh.bounds
    for view in (dict(view_dir=(0.3, -0.4, 0.85)), dict(eye=tuple(hi + (hi - lo)))):
        res = s.sort(**view)
        assert np.array_equal(np.sort(res.order), np.arange(mesh.n_cells))
        assert sorter.check_order(topo, res.order, **view) == 0


def test_spx_degenerate_first_cell_is_an_error_unless_dropped():
    path = data_file("spx/spx.inp")
    with pytest.raises(sorter.DegenerateCellError, match="spx.inp"):
        sorter.read_mesh(path)
    mesh = sorter.read_mesh(path, drop_degenerate=True)
    assert mesh.n_dropped == 1 and "density" in mesh.fields


def test_files_without_tetrahedra_say_what_they_hold():
    with pytest.raises(sorter.MeshFileError, match="no tetrahedra.*triangle"):
        sorter.read_mesh(data_file("mixed_small/blow.vtk"))
    with pytest.raises(sorter.MeshFileError, match="no such file"):
        sorter.read_mesh("/nonexistent/mesh.vtu")


def test_unreadable_file_names_the_file(tmp_path):
    p = tmp_path / "junk.vtu"
    p.write_text("this is not a mesh")
    with pytest.raises(sorter.MeshFileError, match="junk.vtu: cannot read it"):
        sorter.read_mesh(p)


def test_missing_field_is_named():
    with pytest.raises(sorter.MeshFileError, match="point fields: Pressure"):
        sorter.read_mesh(data_file("post_vtk/post.vtk"), field="Temperature")
