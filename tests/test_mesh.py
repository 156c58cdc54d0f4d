import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter.mesh import signed_volumes

P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
T = np.array([[0, 1, 2, 3], [1, 2, 3, 4]])


def test_orients_positively_and_counts_flips():
    tets = np.array([[0, 2, 1, 3], [1, 2, 3, 4]])     # first is negative
    mesh = sorter.TetMesh(P, tets)
    assert mesh.n_flipped == 1
    assert (signed_volumes(mesh.points, mesh.tets) > 0).all()
    assert sorted(mesh.tets[0]) == [0, 1, 2, 3]


def test_inputs_are_not_modified_and_outputs_read_only():
    pts, tets = P.copy(), np.array([[0, 2, 1, 3], [1, 2, 3, 4]])
    f = np.arange(5.0)
    mesh = sorter.TetMesh(pts, tets, fields={"f": f})
    assert (tets == [[0, 2, 1, 3], [1, 2, 3, 4]]).all() and (pts == P).all()
    with pytest.raises(ValueError):
        mesh.tets[0, 0] = 3
    with pytest.raises(ValueError):
        mesh.fields["f"][0] = 1


def test_recentres_in_float64_and_keeps_offset():
    pts = P * 1e-3 + 1e6
    mesh = sorter.TetMesh(pts, T)
    assert np.allclose(mesh.offset, 1e6 + 0.5e-3)
    assert np.allclose(mesh.local_points + mesh.offset, pts, rtol=0, atol=1e-9)
    assert np.abs(mesh.local_points).max() <= 0.5e-3 + 1e-9   # ulp of 1e6 is 1.2e-10


@pytest.mark.parametrize("points, tets, err, words", [
    (np.zeros((5, 2)), T, sorter.ShapeError, "(n, 3)"),
    (P, T[:, :3], sorter.ShapeError, "(m, 4)"),
    (P, T.astype(float) + 0.5, sorter.ShapeError, "integer"),
    (np.array(["a"] * 15).reshape(5, 3), T, sorter.ShapeError, "float"),
    (P, np.array([[0, 1, 2, 5]]), sorter.IndexRangeError, "cell 0"),
    (P, np.array([[0, 1, 2, 3], [0, 1, -1, 3]]), sorter.IndexRangeError, "cell 1"),
    (np.vstack([P[:4], [np.nan, 0, 0]]), T, sorter.NonFiniteError, "point 4"),
    (np.vstack([P[:4], [np.inf, 0, 0]]), T, sorter.NonFiniteError, "point 4"),
    (P, np.array([[0, 1, 2, 3], [1, 1, 2, 4]]), sorter.DegenerateCellError, "cell 1"),
    (np.vstack([P[:4], [0.5, 0.5, 0]]), np.array([[0, 1, 2, 3], [0, 1, 2, 4]]),
     sorter.DegenerateCellError, "cell 1"),
    (np.zeros((0, 3)), np.zeros((0, 4), int), sorter.EmptyMeshError, "empty"),
    (P, np.zeros((0, 4), int), sorter.EmptyMeshError, "0 cells"),
])
def test_bad_input_raises_named_error(points, tets, err, words):
    with pytest.raises(err) as info:
        sorter.TetMesh(points, tets)
    assert words in str(info.value)
    assert isinstance(info.value, sorter.MeshError) and isinstance(info.value, ValueError)


def test_drop_degenerate_counts_and_maps_back():
    pts = np.vstack([P, [0.5, 0.5, 0]])
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 5], [1, 2, 3, 4], [2, 2, 3, 4]])
    mesh = sorter.TetMesh(pts, tets, drop_degenerate=True)
    assert mesh.n_dropped == 2 and mesh.n_cells == 2
    assert mesh.kept_cells.tolist() == [0, 2]


def test_field_errors():
    with pytest.raises(sorter.FieldError, match="one value per point"):
        sorter.TetMesh(P, T, fields={"f": np.zeros(4)})
    with pytest.raises(sorter.NonFiniteError, match="field 'f'"):
        sorter.TetMesh(P, T, fields={"f": [0, 1, np.inf, 2, 3]})
    mesh = sorter.TetMesh(P, T, fields={"f": np.arange(5)})
    with pytest.raises(sorter.FieldError, match="fields: f"):
        mesh.field("g")


def test_non_manifold_face_names_face_and_cells():
    pts = np.vstack([P[:4], [0.2, 0.2, -1], [0.3, 0.3, -2]])
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]])
    mesh = sorter.TetMesh(pts, tets)
    with pytest.raises(sorter.NonManifoldError) as info:
        sorter.Topology(mesh)
    msg = str(info.value)
    assert "[0, 1, 2]" in msg and "cells [0, 1, 2]" in msg
