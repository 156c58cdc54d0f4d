"""The mesh checks and the topology build on threads: the same bytes as one
thread, whatever the blocks.

Block sizes are made tiny so that every pass runs many blocks (and the face
matching's sorted values several chunks); the one-thread build is the oracle.
"""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import face_match, mesh as mesh_module, topology, workers
from tetsprite.sorter.samples import grid_tets


def small_blocks(monkeypatch):
    monkeypatch.setattr(face_match, "BLOCK", 64)
    monkeypatch.setattr(topology, "_PLANE_BLOCK", 50)
    monkeypatch.setattr(mesh_module, "_BLOCK", 40)


def build(pts, tets, threads, monkeypatch, **kw):
    monkeypatch.setenv("TETSPRITE_THREADS", str(threads))
    assert workers.threads() == threads
    mesh = sorter.TetMesh(pts, tets, **kw)
    return mesh, sorter.Topology(mesh, progress=False)


def same_topology(a, b):
    for name in ("owner", "nbr", "cface", "boundary", "plane32"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.n_slivers == b.n_slivers


@pytest.mark.parametrize("threads", [2, 3])
@pytest.mark.parametrize("mode", ["exact", "prefix", "hash"])
def test_threads_build_the_same_topology(monkeypatch, rng, threads, mode):
    small_blocks(monkeypatch)
    monkeypatch.setattr(face_match, "_choose_mode", lambda rb, vb, bb: mode)
    pts, tets = grid_tets(5, 4, 3)
    pts = pts + rng.uniform(-0.02, 0.02, pts.shape)          # no two planes alike
    tets = tets[rng.permutation(len(tets))]
    m1, one = build(pts, tets, 1, monkeypatch)
    mk, many = build(pts, tets, threads, monkeypatch)
    np.testing.assert_array_equal(m1.tets, mk.tets)
    np.testing.assert_array_equal(m1.flat_cells, mk.flat_cells)
    same_topology(one, many)
    # and the threaded build is right, not merely repeatable: every interior
    # face pairs two cells sharing three vertices, its normal out of a
    a, b = many.a, many.b
    shared = [len(set(x) & set(y)) for x, y in zip(mk.tets[a].tolist(), mk.tets[b].tolist())]
    assert set(shared) == {3}
    cen = mk.local_points[mk.tets].mean(axis=1)
    assert (np.einsum("ij,ij->i", many.plane32[:, :3], cen[b] - cen[a]) > 0).all()


def test_threads_drop_the_same_degenerate_cells(monkeypatch, rng):
    small_blocks(monkeypatch)
    pts, tets = grid_tets(4)
    tets = tets.copy()
    tets[::7, 1] = tets[::7, 0]                    # repeated vertices
    pts = pts.copy()
    m1, one = build(pts, tets, 1, monkeypatch, drop_degenerate=True)
    m3, three = build(pts, tets, 3, monkeypatch, drop_degenerate=True)
    assert m1.n_dropped == m3.n_dropped == len(tets[::7])
    np.testing.assert_array_equal(m1.kept_cells, m3.kept_cells)
    same_topology(one, three)


def test_degenerate_threshold_matches_its_definition(monkeypatch, rng):
    """|6V| <= tol L^3 with L^3 = L2 ** 1.5, decided the same on both sides of
    a tolerance placed in the middle of the cells' own ratios."""
    monkeypatch.setattr(mesh_module, "_BLOCK", 97)
    pts = rng.normal(size=(300, 3))
    tets = np.array([rng.choice(300, 4, replace=False) for _ in range(2000)])
    p = pts[tets]
    av = np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0],
                          np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])))
    l2 = np.max([((p[:, j] - p[:, i]) ** 2).sum(axis=1)
                 for i in range(4) for j in range(i + 1, 4)], axis=0)
    ratio = av / l2 ** 1.5
    for tol in (float(np.median(ratio)), float(ratio[17]), float(ratio[1234])):
        _, degenerate, _, _ = mesh_module._cell_checks(pts, tets, tol)
        want = av <= tol * l2 ** 1.5
        np.testing.assert_array_equal(degenerate, want)
        assert 0 < degenerate.sum() < len(tets)


def test_threads_find_the_same_non_manifold_face(monkeypatch):
    small_blocks(monkeypatch)
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 4], [2, 1, 0, 5], [6, 7, 8, 9], [9, 8, 7, 6]]
                    + [[10 + i, 11 + i, 12 + i, 13 + i] for i in range(0, 400, 4)])
    found = []
    for threads in (1, 2, 4):
        monkeypatch.setenv("TETSPRITE_THREADS", str(threads))
        partner, boundary, n_bad, first = face_match.match_faces(tets)
        found.append((partner, boundary, n_bad, first.tolist()))
    for partner, boundary, n_bad, first in found[1:]:
        np.testing.assert_array_equal(partner, found[0][0])
        np.testing.assert_array_equal(boundary, found[0][1])
        assert (n_bad, first) == (found[0][2], found[0][3]) == (1, [3, 7, 11])


def test_map_blocks_keeps_order_and_raises(monkeypatch):
    monkeypatch.setenv("TETSPRITE_THREADS", "3")
    assert workers.map_blocks(lambda s: s * s, range(10)) == [s * s for s in range(10)]

    def fail(s):
        if s == 5:
            raise ValueError("block 5")
        return s

    with pytest.raises(ValueError, match="block 5"):
        workers.map_blocks(fail, range(10))


def test_thread_count_comes_from_the_environment(monkeypatch, caplog):
    monkeypatch.setenv("TETSPRITE_THREADS", "5")
    assert workers.threads() == 5
    with caplog.at_level("WARNING", logger="tetsprite.sorter.workers"):
        for bad in ("zero", "0"):
            monkeypatch.setenv("TETSPRITE_THREADS", bad)
            assert 1 <= workers.threads() <= workers.MAX_THREADS
            workers.threads()
    said = [r.getMessage() for r in caplog.records]
    assert len(said) == 2 and "TETSPRITE_THREADS='zero' is not a positive integer" in said[0]


@pytest.mark.parametrize("n", [0, 5, 3 * (1 << 20) + 7])
def test_filled_covers_every_element(n):
    out = workers.filled(n, -1, 3)
    assert out.shape == (n,) and out.dtype == np.int32 and (out == -1).all()
