"""Face matching: which cell slots share a face, without an indirect sort.

Face ``j`` of a cell is the face opposite its vertex ``j``; a slot record is
``4 * cell + j``.  Two records match when their faces have the same vertex
triple.  Sorting the records by their triple with ``argsort``/``lexsort``
(an indirect, comparison-based sort over 4m records) is the slow and
memory-hungry way; here the records are sorted *by value*:

1. each face's sorted triple ``lo < mid < hi`` becomes a key packed above
   the record's ``rb`` bits into one uint64.  Where the mesh's index spread
   (the largest ``hi - lo`` of a cell) leaves room, the key is the triple
   itself (``lo``, ``mid - lo``, ``hi - lo``); otherwise ``lo`` followed by a
   hash of the exact remainder ``(mid - lo, hi - lo)``, or a hash of all
   three for the largest meshes;
2. the 4m packed values are sorted in place (numpy's vectorised value sort,
   an order of magnitude faster than an indirect sort of the same keys): on
   ``T`` threads, a selection first splits them around ``T - 1`` order
   statistics, then each part is sorted on its own thread;
3. records with equal keys are now adjacent.  A run of one record is a
   boundary face (its triple is unique); a run of two is an interior face
   (with a hashed key, only once the two triples are compared exactly, from
   the cells); every other run -- unequal triples in a run of two, runs of
   three or more -- is settled exactly by a lexicographic sort of just those
   records' triples.

A hash only groups; every match it suggests is verified on the vertex ids,
so the result is exact whatever the hash does.  Keys led by ``lo`` keep the
verification's reads local: records sort by their face's smallest vertex.

Work is done in blocks of ``BLOCK`` records, small enough for a block's
temporaries to stay in the caches (each numpy pass then runs several times
faster than over blocks of millions), spread over threads
(:mod:`.workers`); every block writes only its own records, and the sorted
values are matched in one chunk per thread, each starting at a run, so the
result is the same whatever the threads.
"""

from typing import NamedTuple, Tuple

import numpy as np

from .constants import FACE_VERTS
from .workers import filled, map_blocks, threads

__all__ = ["match_faces", "BLOCK"]

#: Records processed per block (per thread): small enough for a block's
#: temporaries to stay in the caches.
BLOCK = 1 << 18

# Held at the peak of match_faces, per cell: the packed records (32 B), the
# partner array (16 B) and, for meshes whose index spread leaves no room for
# the exact key, the faces' exact remainders (16 or 32 B); blocks add a
# constant (a few MB per thread).

_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xBF58476D1CE4E5B9)
_M3 = np.uint64(0x94D049BB133111EB)
_MULTS = (_M1, _M2, _M3)


def _sort3(a, b, c):
    """Element-wise sorted (lo, mid, hi) of three integer arrays."""
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    mid = a ^ b ^ c ^ lo ^ hi        # the one left when lo and hi are taken out
    return lo, mid, hi


def _sorted_triples(tets: np.ndarray, rec: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lo, mid, hi) int64 vertex ids of the faces of slot records ``rec`` (any order)."""
    out = np.empty((3, len(rec)), dtype=np.int64)
    slot = rec & 3
    for j in range(4):
        sel = np.flatnonzero(slot == j)
        if len(sel):
            rows = np.take(tets, rec[sel] >> 2, axis=0)
            out[:, sel] = _slot_triples(rows, j)
    return out[0], out[1], out[2]


def _slot_triples(tets: np.ndarray, j: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lo, mid, hi) vertex ids (the dtype of ``tets``) of face ``j`` of every cell."""
    fv = FACE_VERTS[j]
    return _sort3(tets[:, fv[0]], tets[:, fv[1]], tets[:, fv[2]])


def _hash(*cols: np.ndarray) -> np.ndarray:
    """(k,) uint64 mix of integer columns, to be read from its top bits: one
    column times an odd constant (Fibonacci hashing), several combined and
    run through a splitmix64-style finaliser."""
    with np.errstate(over="ignore"):
        h = cols[0].astype(np.uint64)
        h *= _M1
        if len(cols) == 1:
            return h
        for col, mult in zip(cols[1:], _MULTS[1:]):
            t = col.astype(np.uint64)
            t *= mult
            h ^= t
        h ^= h >> np.uint64(31)
        h *= _M2
        h ^= h >> np.uint64(29)
        h *= _M3
        h ^= h >> np.uint64(32)
    return h


def _unsigned(x: np.ndarray, dtype) -> np.ndarray:
    """Non-negative integers ``x`` as ``dtype`` (a view where the widths agree)."""
    return x.view(dtype) if x.dtype.itemsize == np.dtype(dtype).itemsize else x.astype(dtype)


def _bits(x: int) -> int:
    return max(1, int(x).bit_length())


class _Layout(NamedTuple):
    """How a face's triple and its record share the 64 bits of a value.

    mode ``exact``: ``lo | mid - lo | hi - lo | record`` (the triple itself,
    when the mesh's index spread leaves room: no verification needed);
    ``prefix``: ``lo | hash(mid, hi) | record`` (records sort by their face's
    smallest vertex; ``(mid, hi)`` kept exactly beside, by record, for the
    verification);
    ``hash``: ``hash(lo, mid, hi) | record``.
    """
    mode: str
    rb: int       # record bits
    vb: int       # bits of a vertex id
    bb: int       # bits of a face's index spread hi - lo


def _choose_mode(rb: int, vb: int, bb: int) -> str:
    room = 64 - rb - vb
    if 2 * bb <= room:
        return "exact"
    # a prefix key needs a few hash bits to split the faces that share their
    # smallest vertex (tens at most); below that, hash the whole triple
    return "prefix" if room >= 8 else "hash"


def _layout(tets: np.ndarray) -> _Layout:
    m = len(tets)
    workers = threads()
    step = BLOCK

    def block(s):
        c = [tets[s:s + step, k] for k in range(4)]
        hi = np.maximum(np.maximum(c[0], c[1]), np.maximum(c[2], c[3]))
        lo = np.minimum(np.minimum(c[0], c[1]), np.minimum(c[2], c[3]))
        top = int(hi.max())
        hi -= lo
        return int(hi.max()), top

    found = map_blocks(block, range(0, m, step), workers)
    spread, top = max(f[0] for f in found), max(f[1] for f in found)
    rb, vb, bb = _bits(4 * m - 1), _bits(top), _bits(spread)
    return _Layout(_choose_mode(rb, vb, bb), rb, vb, bb)


def _remainder(lo, mid, hi, lay: _Layout, out: np.ndarray) -> np.ndarray:
    """``(mid - lo) << bb | (hi - lo)`` into ``out`` (k,) uint32/uint64: with
    ``lo``, the exact triple of a face."""
    t = out.dtype.type
    np.left_shift(_unsigned(mid - lo, t), t(lay.bb), out=out)
    out |= _unsigned(hi - lo, t)
    return out


def _keys(lo, mid, hi, lay: _Layout, out: np.ndarray, rel=None) -> np.ndarray:
    """(k,) uint64 face keys in the top ``64 - rb`` bits of a value, into
    ``out``; a ``prefix`` key hashes ``rel``, the faces' remainders
    (:func:`_remainder`)."""
    u = np.uint64
    if lay.mode == "exact":
        np.left_shift(_unsigned(lo, u), u(lay.rb + 2 * lay.bb), out=out)
        d = _unsigned(mid - lo, u)
        d <<= u(lay.rb + lay.bb)
        out |= d
        d = _unsigned(hi - lo, u)
        d <<= u(lay.rb)
        out |= d
        return out
    if lay.mode == "prefix":
        np.right_shift(_hash(rel), u(lay.vb + lay.rb), out=out)
        out <<= u(lay.rb)
        d = _unsigned(lo, u)
        d <<= u(64 - lay.vb)
        out |= d
        return out
    np.right_shift(_hash(lo, mid, hi), u(lay.rb), out=out)
    out <<= u(lay.rb)
    return out


def _packed_records(tets: np.ndarray, lay: _Layout):
    """(4m,) uint64 ``key(face) | record`` for every slot record, and with a
    ``prefix`` layout also (4m,) uint32/uint64 by record: the face's exact
    ``(mid - lo) << bb | (hi - lo)``, what its key hashed (else None).

    Blocks of cells are spread over threads; block ``[s, s + k)`` writes
    values ``[4s, 4s + 4k)`` (slot-major within the block) and its own rows
    of the remainders, so the result does not depend on the threads.
    """
    m = len(tets)
    out = np.empty(4 * m, dtype=np.uint64)
    rel = None
    if lay.mode == "prefix":
        rel = np.empty((m, 4), dtype=np.uint32 if 2 * lay.bb <= 32 else np.uint64)
    workers = threads()
    step = max(1, BLOCK // 4)

    def block(s):
        cells = tets[s:s + step]
        k = len(cells)
        recs = np.arange(s, s + k, dtype=np.uint64) << np.uint64(2)
        for j in range(4):
            lo, mid, hi = _slot_triples(cells, j)
            h = out[4 * s + j * k:4 * s + (j + 1) * k]
            r = None
            if rel is not None:
                r = rel[s:s + k, j]
                _remainder(lo, mid, hi, lay, r)
            _keys(lo, mid, hi, lay, h, r)
            h |= recs
            recs += np.uint64(1)

    map_blocks(block, range(0, m, step), workers)
    return out, (None if rel is None else rel.reshape(-1))


def _sort(v: np.ndarray, workers: int) -> None:
    """Sort ``v`` (n,) uint64 in place: partitioned around ``workers - 1``
    order statistics (a selection, in place), then the parts sorted on
    threads."""
    n = len(v)
    if workers <= 1 or n < 2 * workers:
        v.sort()
        return
    kth = [(n * i) // workers for i in range(1, workers)]
    v.partition(kth)
    bounds = [0] + kth + [n]
    map_blocks(lambda i: v[bounds[i]:bounds[i + 1]].sort(), range(workers), workers)


def match_faces(tets: np.ndarray) -> Tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """Match the faces of ``tets`` (m, 4) int32 (vertex ids).

    Returns
    -------
    partner : (4m,) int32
        For each slot record ``4 * cell + slot`` the record sharing its face,
        -1 for a boundary face.
    boundary : (nb,) int32
        Boundary face records, increasing.
    n_bad : int
        Number of faces shared by three or more cells (0 for a manifold mesh).
    first_bad : (k,) int64
        The records of one such face, increasing (empty when ``n_bad == 0``).
    """
    m = len(tets)
    n = 4 * m
    lay = _layout(tets)
    v, rel = _packed_records(tets, lay)
    workers = threads() if n >= BLOCK else 1
    _sort(v, workers)
    partner = filled(n, -1, workers)
    # The sorted values in one chunk per thread, each chunk starting at a run
    # start (runs never straddle chunks); chunks write disjoint partners.
    cuts = [0]
    for i in range(1, workers):
        at = (n * i) // workers
        key = (v[at] >> np.uint64(lay.rb)) << np.uint64(lay.rb)
        cuts.append(max(cuts[-1], int(np.searchsorted(v, key, side="left"))))
    cuts.append(n)
    found = map_blocks(lambda i: _match_runs(v, rel, tets, lay, cuts[i], cuts[i + 1], partner),
                       range(workers), workers)
    boundary = [b for bnd, _ in found for b in bnd]
    left = [x for _, lft in found for x in lft]
    n_bad, first_bad = 0, np.empty(0, dtype=np.int64)
    if left:
        n_bad, first_bad = _settle(tets, np.concatenate(left), partner, boundary)
    boundary = np.sort(np.concatenate(boundary)).astype(np.int32)
    return partner, boundary, n_bad, first_bad


def _match_runs(v, rel, tets, lay, s, end, partner):
    """Pair the runs of equal keys in sorted values ``v[s:end]`` (``s`` and
    ``end`` run starts): partners written into ``partner``; returns the
    boundary records and the records left to :func:`_settle` (lists of
    int64 arrays)."""
    mask = np.uint64((1 << lay.rb) - 1)
    shift = np.uint64(lay.rb)
    boundary, left = [], []
    # Runs may straddle a block edge: each block ends at the last run start
    # it fully contains, the next one begins there.
    while s < end:
        e = min(end, s + BLOCK)
        while True:
            h = v[s:e] >> shift
            new = np.empty(len(h), dtype=bool)
            new[0] = True
            np.not_equal(h[1:], h[:-1], out=new[1:])
            starts = np.flatnonzero(new)
            if e == end or len(starts) > 1:
                break
            e = min(end, e + BLOCK)      # one run longer than a block
        del h
        if e < end:
            stop = starts[-1]          # the last run may continue past e
            starts = starts[:-1]
        else:
            stop = len(new)
        del new
        counts = np.diff(np.append(starts, stop))
        rec = np.bitwise_and(v[s:s + stop], mask).view(np.int64)   # < 2^31: same bits
        boundary.append(rec[starts[counts == 1]])
        two = starts[counts == 2]
        r1, r2 = rec[two], rec[two + 1]
        if lay.mode == "exact":
            same = None
        elif rel is not None:
            # lo is exact in the key (equal here): compare the rest exactly
            same = np.take(rel, r1) == np.take(rel, r2)
        else:
            t1, t2 = _sorted_triples(tets, r1), _sorted_triples(tets, r2)
            same = (t1[0] == t2[0]) & (t1[1] == t2[1]) & (t1[2] == t2[2])
        if same is not None and not same.all():
            boundary.append(r1[~same])
            boundary.append(r2[~same])
            r1, r2 = r1[same], r2[same]
        partner[r1] = r2
        partner[r2] = r1
        many = np.flatnonzero(counts >= 3)
        if len(many):
            run = np.repeat(starts[many], counts[many])
            run += np.arange(len(run)) - np.repeat(np.cumsum(counts[many]) - counts[many],
                                                   counts[many])
            left.append(rec[run])
        s += stop
    return boundary, left


def _settle(tets, rec, partner, boundary):
    """Match ``rec`` exactly by their triples (runs the hash could not split)."""
    lo, mid, hi = _sorted_triples(tets, rec)
    order = np.lexsort((rec, hi, mid, lo))
    rec, lo, mid, hi = rec[order], lo[order], mid[order], hi[order]
    new = np.ones(len(rec), dtype=bool)
    new[1:] = (lo[1:] != lo[:-1]) | (mid[1:] != mid[:-1]) | (hi[1:] != hi[:-1])
    starts = np.flatnonzero(new)
    counts = np.diff(np.append(starts, len(rec)))
    boundary.append(rec[starts[counts == 1]])
    two = starts[counts == 2]
    partner[rec[two]] = rec[two + 1]
    partner[rec[two + 1]] = rec[two]
    over = np.flatnonzero(counts > 2)
    if len(over):
        s, c = starts[over[0]], counts[over[0]]
        return len(over), np.sort(rec[s:s + c])
    return 0, np.empty(0, dtype=np.int64)
