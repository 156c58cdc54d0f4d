"""Face matching by packed value sort: exact whatever the hash and the blocks.

The oracle is the plain dictionary of sorted vertex triples.  The hash is
replaced by weak ones (everything colliding, a few buckets) and the block
size by tiny ones, so runs that straddle blocks, runs the hash cannot split
and non-manifold faces are all exercised.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tetsprite.sorter import face_match
from tetsprite.sorter.constants import FACE_VERTS
from tetsprite.sorter.samples import grid_tets


def oracle(tets):
    faces = {}
    for c, t in enumerate(tets):
        for j in range(4):
            faces.setdefault(tuple(sorted(t[FACE_VERTS[j]].tolist())), []).append(4 * c + j)
    partner = np.full(4 * len(tets), -1)
    boundary, bad = [], []
    for recs in faces.values():
        if len(recs) == 1:
            boundary.append(recs[0])
        elif len(recs) == 2:
            partner[recs[0]], partner[recs[1]] = recs[1], recs[0]
        else:
            bad.append(sorted(recs))
    return partner, sorted(boundary), bad


def check(tets):
    partner, boundary, n_bad, first = face_match.match_faces(tets)
    want_p, want_b, want_bad = oracle(tets)
    assert partner.dtype == np.int32 and boundary.dtype == np.int32
    assert n_bad == len(want_bad)
    if n_bad:
        assert first.tolist() in want_bad
        return
    np.testing.assert_array_equal(partner, want_p)
    np.testing.assert_array_equal(boundary, want_b)


def weak_hash(*cols):
    return (sum(cols) % 5).astype(np.uint64) << np.uint64(61)


def constant_hash(*cols):
    return np.zeros(len(cols[0]), dtype=np.uint64)


MODES = ["exact", "prefix", "hash"]


random_tets = st.integers(1, 60).flatmap(
    lambda m: st.lists(st.lists(st.integers(0, 9), min_size=4, max_size=4, unique=True),
                       min_size=m, max_size=m))


@settings(max_examples=80, deadline=None)
@given(random_tets, st.sampled_from([None, weak_hash, constant_hash]),
       st.sampled_from([3, 8, 1 << 22]), st.sampled_from(MODES))
def test_matches_the_dictionary_oracle(cells, hash_fn, block, mode):
    tets = np.array(cells, dtype=np.int32)
    with pytest.MonkeyPatch.context() as mp:
        if hash_fn is not None:
            mp.setattr(face_match, "_hash", hash_fn)
        mp.setattr(face_match, "BLOCK", block)
        mp.setattr(face_match, "_choose_mode", lambda rb, vb, bb: mode)
        check(tets)


@pytest.mark.parametrize("hash_fn", [None, weak_hash])
@pytest.mark.parametrize("block", [7, 64, 1 << 22])
@pytest.mark.parametrize("mode", MODES)
def test_grid_interior_and_boundary(monkeypatch, hash_fn, block, mode):
    pts, tets = grid_tets(4, 3, 5)
    if hash_fn is not None:
        monkeypatch.setattr(face_match, "_hash", hash_fn)
    monkeypatch.setattr(face_match, "BLOCK", block)
    monkeypatch.setattr(face_match, "_choose_mode", lambda rb, vb, bb: mode)
    check(tets.astype(np.int32))


def test_layout_follows_the_index_spread():
    pts, tets = grid_tets(59)
    assert face_match._layout(tets).mode == "exact"
    wide = tets.astype(np.int64) * 200             # spread too wide for the triple itself
    assert face_match._layout(wide).mode == "prefix"
    huge = tets.astype(np.int64) * 9_000_001       # ids too wide for a prefix
    assert face_match._layout(huge).mode == "hash"
    check(wide[:3000])
    check(huge[:3000])


def test_vertex_ids_above_2_to_the_21():
    # ids beyond what a 63-bit packed triple could hold still match exactly
    pts, tets = grid_tets(3)
    tets = tets.astype(np.int64) * 1_000_003 + 7
    check(tets)


def test_one_face_of_three_cells_and_duplicate_cells():
    tets = np.array([[0, 1, 2, 3], [0, 1, 2, 4], [2, 1, 0, 5], [6, 7, 8, 9], [9, 8, 7, 6]])
    partner, boundary, n_bad, first = face_match.match_faces(tets)
    assert n_bad == 1 and first.tolist() == [3, 7, 11]
