"""Visibility orders on hand-built and generated meshes, both backends."""
import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import twin

VIEWS = [(0, 0, -1), (0, 0, 1), (1, 0, 0), (0, -1, 0), (1, 1, 0), (1, 1, 1), (-1, 2, 0.5),
         (0.3, -0.7, 0.2)]


def two_tets():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
    return sorter.TetMesh(pts, [[0, 1, 2, 3], [1, 2, 3, 4]])


def test_two_tets_by_hand(backend):
    topo = sorter.Topology(two_tets())
    s = sorter.Sorter(topo, backend=backend)
    # the shared face is x + y + z = 1; cell 0 holds the origin
    assert s.sort(view_dir=(1, 1, 1)).order.tolist() == [0, 1]
    assert s.sort(view_dir=(-1, -1, -1)).order.tolist() == [1, 0]
    assert s.sort(eye=(-1, -1, -1)).order.tolist() == [0, 1]
    assert s.sort(eye=(2, 2, 2)).order.tolist() == [1, 0]
    # the face seen exactly edge-on imposes nothing: both in the first level
    res = s.sort(view_dir=(1, -1, 0))
    assert res.n_levels == 1 and sorted(res.order.tolist()) == [0, 1]
    assert res.order.dtype == np.int32 and res.level_starts.dtype == np.int64


def test_five_tet_cube_by_hand(backend):
    pts, tets = sorter.grid_tets(1, scheme=5)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    s = sorter.Sorter(topo, backend=backend)
    centre = 4  # the central tet is the fifth of the template
    for v in VIEWS:
        res = s.sort(view_dir=v)
        assert sorter.check_order(topo, res.order, view_dir=v) == 0
        # any view through the cube crosses the central tet between corner tets
        # it shares a face with, unless the faces are edge-on
    res = s.sort(view_dir=(1, 1, 1))
    lv = [sorted(res.order[a:b].tolist()) for a, b in zip(res.level_starts[:-1], res.level_starts[1:])]
    assert [centre] in lv and lv[0] != [centre] and lv[-1] != [centre]


def test_grid_2x2x2_levels_are_antichains(backend):
    pts, tets = sorter.grid_tets(2, scheme=5)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    s = sorter.Sorter(topo, backend=backend)
    for v in VIEWS:
        res = s.sort(view_dir=v)
        assert sorter.check_order(topo, res.order, view_dir=v) == 0
        assert res.level_starts[0] == 0 and res.level_starts[-1] == topo.n_cells
        assert (np.diff(res.level_starts) > 0).all()
        level = np.empty(topo.n_cells, int)
        for k, (a, b) in enumerate(zip(res.level_starts[:-1], res.level_starts[1:])):
            level[res.order[a:b]] = k
        # cells of one level never constrain each other: every edge goes to a later level
        dec = twin.decide64(topo, np.arange(topo.n_interior), sorter.Orthographic(tuple(v)))
        la, lb = level[topo.a], level[topo.b]
        assert (la[dec == 1] < lb[dec == 1]).all() and (lb[dec == -1] < la[dec == -1]).all()


def test_back_to_front_and_visibility_order(backend):
    pts, tets = sorter.grid_tets(3, scheme=6)
    v = (0.2, -0.5, 1.0)
    f2b = sorter.visibility_order(pts, tets, view_dir=v, backend=backend)
    b2f = sorter.visibility_order(pts, tets, view_dir=v, back_to_front=True, backend=backend)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    assert sorter.check_order(topo, f2b, view_dir=v) == 0
    assert sorter.check_order(topo, b2f, view_dir=v, back_to_front=True) == 0
    assert sorter.check_order(topo, b2f, view_dir=v) > 0


def test_timings_and_result_fields(backend):
    pts, tets = sorter.grid_tets(4)
    res = sorter.Sorter(sorter.TetMesh(pts, tets), backend=backend).sort(eye=(3, 2, 1))
    assert set(res.timings) >= {"orient", "successors", "bfs", "total"}
    assert all(t >= 0 for t in res.timings.values())
    assert res.released == 0 and res.backend == backend


def test_release_depth_key_is_the_centroid_depth_bit_for_bit():
    """The releases' depth key sums the corners itself: the same float64
    values as the depth of the corners' mean, in both projections."""
    from tetsprite.sorter.view import local_projection
    rng = np.random.default_rng(3)
    pts, tets = sorter.grid_tets(6)
    mesh = sorter.TetMesh(pts * rng.uniform(0.5, 3.0, 3) + rng.normal(size=pts.shape) * 0.01, tets)
    s = sorter.Sorter(mesh, backend="numpy")
    cells = rng.choice(len(tets), 200, replace=False)
    for args in ({"view_dir": (0.3, -0.5, 0.8)}, {"eye": (7.0, -3.0, 5.0)}):
        view = local_projection(mesh, args.get("view_dir"), args.get("eye"))
        want = view.depth(mesh.local_points[mesh.tets[cells]].mean(axis=1))
        assert np.array_equal(s._depth_key(view)(cells), want)


def test_bad_views():
    s = sorter.Sorter(two_tets(), backend="numpy")
    with pytest.raises(ValueError, match="exactly one"):
        s.sort()
    with pytest.raises(ValueError, match="exactly one"):
        s.sort(view_dir=(0, 0, 1), eye=(0, 0, 0))
    with pytest.raises(ValueError, match="zero vector"):
        s.sort(view_dir=(0, 0, 0))
    with pytest.raises(ValueError, match="finite"):
        s.sort(eye=(0, np.nan, 0))
    with pytest.raises(ValueError, match="3 numbers"):
        s.sort(view_dir=(1, 2))
    with pytest.raises(ValueError, match="backend"):
        sorter.Sorter(two_tets(), backend="cuda")


def test_check_order_rejects_non_permutations():
    topo = sorter.Topology(two_tets())
    with pytest.raises(ValueError, match="permutation"):
        sorter.check_order(topo, np.array([0, 0]), view_dir=(1, 1, 1))
    with pytest.raises(ValueError, match="shape"):
        sorter.check_order(topo, np.array([0]), view_dir=(1, 1, 1))
    assert sorter.check_order(topo, np.array([1, 0]), view_dir=(1, 1, 1)) == 1


def test_no_device_errors(monkeypatch, caplog):
    from tetsprite.sorter import device
    device.get_env.cache_clear()
    monkeypatch.setenv("TETSPRITE_OPENCL_DEVICE", "no-such-device-anywhere")
    try:
        with pytest.raises(sorter.NoDeviceError, match="pocl-binary-distribution"):
            sorter.Sorter(two_tets(), backend="opencl")
        with caplog.at_level("WARNING", logger="tetsprite"):
            s = sorter.Sorter(two_tets(), backend="auto")
        assert any("sorting with numpy" in r.getMessage() for r in caplog.records)
        assert s.backend == "numpy"
        assert s.sort(view_dir=(1, 1, 1)).order.tolist() == [0, 1]
    finally:
        monkeypatch.delenv("TETSPRITE_OPENCL_DEVICE")
        device.get_env.cache_clear()


def test_debug_mode_checks_invariants(backend):
    pts, tets = sorter.grid_tets(3)
    s = sorter.Sorter(sorter.TetMesh(pts, tets), backend=backend, debug=True)
    assert s.sort(view_dir=(1, 2, 3)).released == 0
    # a sabotaged successor table must be caught and the stage named
    from tetsprite.sorter.sort import SortResult
    bad = SortResult(np.zeros(len(tets), np.int32), np.array([0, len(tets)]), 0)
    with pytest.raises(AssertionError, match="permutation"):
        s._check_invariants(bad, (1, 2, 3), None)
    rev = s.sort(view_dir=(1, 2, 3))
    rev.order = rev.order[::-1].copy()
    with pytest.raises(AssertionError, match="constraints violated"):
        s._check_invariants(rev, (1, 2, 3), None)
