"""Repairs on the way to tetrahedra: merging points, faces shared by three or
more cells, and the triangles that choose a quad's diagonal."""

import numpy as np

from ..cells import FACES, VOXEL_TO_HEX
from ..topology import FACE_VERTS

__all__ = ["groups", "merge_points", "non_manifold_faces", "shared_collapsed_faces",
           "triangle_hint", "detach_cells"]


def groups(cols):
    """Group equal rows of integer columns.

    cols : list of (r,) int64 arrays (lexicographic key, first column major)
    Returns (order (r,) int64 rows sorted by key, starts (g,) int64 index into
    ``order`` where each group of equal keys begins).
    """
    order = np.lexsort(cols[::-1])
    new = np.ones(len(order), dtype=bool)
    for c in cols:
        cs = c[order]
        new[1:] &= cs[1:] == cs[:-1]
    starts = np.flatnonzero(~np.concatenate([[False], new[1:]]))
    return order, starts


def merge_points(points, tol):
    """Group points that round to the same cell of a grid of size ``tol``
    times the bounding-box diagonal.

    Returns (representative (p,) int64 indices into ``points``, inverse (n,)
    int64 group of each point); groups are in order of their first point.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        h = tol * float(np.linalg.norm(hi - lo))
        if not np.isfinite(h) or h <= 0:   # one point, or a spread beyond float range
            return np.arange(len(points)), np.arange(len(points))
        key = np.round((points - 0.5 * (lo + hi)) / h).astype(np.int64)
    order, starts = groups([key[:, 0], key[:, 1], key[:, 2]])
    gid = np.zeros(len(points), dtype=np.int64)
    mark = np.zeros(len(order), dtype=np.int64)
    mark[starts] = 1
    gid[order] = np.cumsum(mark) - 1
    first = np.full(len(starts), len(points), dtype=np.int64)
    np.minimum.at(first, gid, np.arange(len(points)))
    rank = np.argsort(first, kind="stable")
    new_id = np.empty_like(rank)
    new_id[rank] = np.arange(len(rank))
    return first[rank], new_id[gid]


def non_manifold_faces(tets):
    """Faces shared by three or more tetrahedra.

    tets : (m, 4) int64 -> list of (sorted vertex triple, list of tet indices)
    """
    f = np.sort(tets[:, FACE_VERTS].reshape(-1, 3), axis=1)
    n = int(tets.max()) + 1
    if n < 2 ** 21:
        key = np.sort((f[:, 0] << 42) | (f[:, 1] << 21) | f[:, 2])
        if len(key) < 3 or not (key[2:] == key[:-2]).any():
            return []
    order, starts = groups([f[:, 0], f[:, 1], f[:, 2]])
    size = np.diff(np.append(starts, len(order)))
    out = []
    for s, c in zip(starts[size >= 3], size[size >= 3]):
        recs = np.sort(order[s:s + c])
        out.append((f[recs[0]].tolist(), (recs // 4).tolist()))
    return out


def shared_collapsed_faces(pieces, remap):
    """Faces of collapsed cells (faces that repeat a vertex) that three or more
    cells list: [(face vertex ids as listed, sorted file cell rows)]."""
    keys, rows = [], []
    for kind, c, r in pieces:
        if kind == "tetra":
            continue
        g = remap[c]
        if kind == "voxel":
            kind, g = "hexahedron", g[:, VOXEL_TO_HEX]
        s = np.sort(g, axis=1)
        bad = (s[:, 1:] == s[:, :-1]).any(axis=1)
        for f in FACES[kind]:
            fg = np.sort(g[bad][:, list(f)], axis=1)
            rep = (fg[:, 1:] == fg[:, :-1]).any(axis=1)
            k = np.full((int(rep.sum()), 6), -1, dtype=np.int64)
            k[:, :len(f)] = fg[rep]
            keys.append(k)
            rows.append(r[bad][rep])
    if not keys or not sum(len(k) for k in keys):
        return []
    keys, rows = np.concatenate(keys), np.concatenate(rows)
    order, starts = groups([keys[:, i] for i in range(6)])
    size = np.diff(np.append(starts, len(order)))
    out = []
    for st, n in zip(starts, size):
        cells = np.unique(rows[order[st:st + n]])
        if len(cells) >= 3:
            face = keys[order[st]]
            out.append((face[face >= 0].tolist(), cells.tolist()))
    return out


def triangle_hint(pieces, remap):
    """Sorted vertex triples of the triangle faces of tetrahedra, wedges and
    pyramids, when the mesh also has cells of another type; else None."""
    kinds = {k for k, _, _ in pieces}
    if len(kinds) < 2 or not kinds & {"tetra", "wedge", "pyramid"}:
        return None
    tri = {"tetra": ((1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1))}
    for k in ("wedge", "pyramid"):
        tri[k] = tuple(f for f in FACES[k] if len(f) == 3)
    out = []
    for kind, c, _ in pieces:
        for f in tri.get(kind, ()):
            t = np.sort(remap[c][:, list(f)], axis=1)
            out.append(t[(t[:, 1:] != t[:, :-1]).all(axis=1)])
    return np.concatenate(out) if out else None


def _side(points, face, tet):
    a, b, c = (points[i] for i in face)
    d = points[[v for v in tet if v not in face][0]]
    return np.sign(np.dot(np.cross(b - a, c - a), d - a))


def detach_cells(points, tets, tet_row, faces):
    """Split cells off at non-manifold faces.

    At each face shared by three or more tetrahedra, a cell that has a
    tetrahedron on each side of the face (the face is inside it) keeps it
    alone; otherwise the cell of the first tetrahedron and the first cell
    wholly on the other side keep it.  Every other cell there gets its own
    copies of all of its points.  A cell with two tetrahedra on one side of
    the face overlaps itself: the caller finds that face still shared.

    Parameters
    ----------
    points : (n, 3) float64
    tets : (m, 4) int64
    tet_row : (m,) int64, the file cell of each tetrahedron
    faces : output of :func:`non_manifold_faces`

    Returns
    -------
    tets : (m, 4) int64, renumbered
    src : (n + d,) int64, the original point of each point (copies at the end)
    detached : sorted list of int, the file cells split off
    """
    extra = set()
    for face, ts in faces:
        live = [t for t in ts if tet_row[t] not in extra]
        if len(live) <= 2:
            continue
        sides = {}                          # file cell -> sides of the face its tets lie on
        for t in live:
            sides.setdefault(int(tet_row[t]), []).append(_side(points, face, tets[t]))
        rows = list(sides)
        # a cell split by the face (one tetrahedron on each side) keeps it alone
        inner = next((r for r in rows if sorted(sides[r]) == [-1, 1]), None)
        if inner is not None:
            keep_rows = {inner}
        else:
            first = rows[0]
            s0 = sides[first][0]
            other = next((r for r in rows[1:] if set(sides[r]) == {-s0}), None)
            keep_rows = {first} | ({other} if other is not None else set())
        extra |= {r for r in rows if r not in keep_rows}
    detached = np.array(sorted(extra), dtype=np.int64)
    sel = np.flatnonzero(np.isin(tet_row, detached))
    n = len(points)
    key = tet_row[sel][:, None] * n + tets[sel]            # (cell, point) pairs
    uniq, local = np.unique(key, return_inverse=True)
    tets = tets.copy()
    tets[sel] = n + local.reshape(-1, 4)
    src = np.concatenate([np.arange(n), uniq % n])
    return tets, src, detached.tolist()
