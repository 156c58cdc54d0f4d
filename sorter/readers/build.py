"""RawMesh -> TetMesh: volume cells to tetrahedra, repairs, fields, report.

Steps, in order (each counted in the report):

1. keep the volume cells; 2-D/1-D/0-D cells are ignored, cell types we cannot
   split (polyhedra, Lagrange cells) are listed as unsupported;
2. higher-order cells are linearised (or ``tetra10`` subdivided);
3. points no volume cell uses are left out;
4. points closer than ``merge_tol`` times the bounding-box diagonal are merged
   (coordinates rounded to that grid; field values averaged);
5. cells are split into tetrahedra (:func:`sorter.cells.split_cells`);
   tetrahedra of collapsed cells that repeat a vertex are left out;
6. :class:`~sorter.mesh.TetMesh` flips inverted tetrahedra and drops (or
   refuses) zero-volume ones;
7. faces shared by three or more tetrahedra are split off (every cell beyond
   the two that lie on opposite sides of the face gets its own copy of its
   points) or refused;
8. point fields are carried over, cell fields averaged to the points weighted
   by volume, vectors expanded into ``<name>_magnitude`` and ``<name>_x..``.
"""

import numpy as np

from ..cells import (FACES, VOLUME_TYPES, is_volume_kind, linearise, split_cells,
                     subdivide_tetra10)
from ..errors import (DegenerateCellError, EmptyMeshError, IndexRangeError, MeshError,
                      MeshFileError, NonFiniteError, NonManifoldError)
from ..mesh import TetMesh, signed_volumes
from .fields import expand_fields
from .repair import (detach_cells, merge_points, non_manifold_faces, shared_collapsed_faces,
                     triangle_hint)

__all__ = ["build_mesh"]

_SPLITTABLE = frozenset(["tetra", "voxel", *FACES])


def _tetmesh(path, points, tets):
    try:
        return TetMesh(points, tets, drop_degenerate=True)
    except EmptyMeshError:
        raise EmptyMeshError(f"{path}: all {len(tets):,} tetrahedra have zero volume") from None
    except MeshError as exc:
        raise type(exc)(f"{path}: {exc}") from None


def build_mesh(raw, path, field=None, drop_degenerate=False, merge_tol=1e-10,
               non_manifold="split", quadratic="linear"):
    """Tetrahedralize and repair a :class:`~sorter.readers.RawMesh`.

    Parameters
    ----------
    raw : RawMesh
    path : str, named in every message
    field, drop_degenerate : see :func:`sorter.io.read_mesh`
    merge_tol : float or None, relative merge distance (None or 0: no merging)
    non_manifold : ``"split"`` or ``"error"``
    quadratic : ``"linear"`` (corner vertices) or ``"subdivide"`` (tetra10
        into 8 tetrahedra; other types are linearised)

    Returns
    -------
    (TetMesh, report dict)
    """
    if non_manifold not in ("split", "error"):
        raise ValueError(f"non_manifold must be 'split' or 'error', got {non_manifold!r}")
    if quadratic not in ("linear", "subdivide"):
        raise ValueError(f"quadratic must be 'linear' or 'subdivide', got {quadratic!r}")
    n_file = len(raw.points)
    rep = {"file": path, "reader": raw.reader, "points_in_file": n_file,
           "cells_in_file": raw.type_counts(), "ignored_cells": {}, "unsupported_cells": {},
           "linearised": {}, "subdivided": {}, "split": {}, "notes": list(raw.notes)}
    rep.update({k: v for k, v in raw.meta.items() if k in ("time_steps", "freestream",
                                                           "layout", "q", "dims")})
    vol = []
    for b in raw.blocks:
        if b.conn is not None and b.kind in VOLUME_TYPES and b.count:
            vol.append(b)
        elif is_volume_kind(b.kind):
            rep["unsupported_cells"][b.kind] = rep["unsupported_cells"].get(b.kind, 0) + b.count
        elif b.count:
            rep["ignored_cells"][b.kind] = rep["ignored_cells"].get(b.kind, 0) + b.count
    if not vol:
        held = ", ".join(f"{c:,} {k}" for k, c in raw.type_counts().items() if c) or "no cells"
        what = ("only cell types that cannot be split" if rep["unsupported_cells"]
                else "no tetrahedra or other volume cells")
        raise MeshFileError(f"{path}: holds {what} ({held}; {n_file:,} points)")
    if rep["ignored_cells"]:
        rep["notes"].append("2-D, 1-D and vertex cells ignored: " + ", ".join(
            f"{c:,} {k}" for k, c in rep["ignored_cells"].items()))

    # -- 2. linearise / subdivide; index checks ----------------------------------------
    pieces = []  # (kind, conn, rows)
    for b in vol:
        conn = b.conn
        if conn.size and (conn.min() < 0 or conn.max() >= n_file):
            bad = np.flatnonzero(((conn < 0) | (conn >= n_file)).any(axis=1))
            raise IndexRangeError(
                f"{path}: {len(bad)} {b.kind} cells refer to points outside 0..{n_file - 1} "
                f"(first: file cell {int(b.rows[bad[0]])} = {conn[bad[0]].tolist()})")
        if b.kind == "tetra10" and quadratic == "subdivide":
            t, parent = subdivide_tetra10(conn)
            pieces.append(("tetra", t, b.rows[parent]))
            rep["subdivided"]["tetra10"] = rep["subdivided"].get("tetra10", 0) + b.count
            continue
        kind, c = linearise(b.kind, conn)
        if kind != b.kind:
            rep["linearised"][b.kind] = rep["linearised"].get(b.kind, 0) + b.count
        pieces.append((kind, c, b.rows))
    if rep["linearised"]:
        rep["notes"].append("higher-order cells linearised to their corner vertices: " + ", ".join(
            f"{c:,} {k}" for k, c in rep["linearised"].items()))

    # -- 3./4. used points, finiteness, merging ----------------------------------------
    mark = np.zeros(n_file, dtype=bool)
    for _, c, _ in pieces:
        mark[c.ravel()] = True
    used = np.flatnonzero(mark)
    rep["unused_points"] = int(n_file - len(used))
    pts = raw.points[used]
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise NonFiniteError(f"{path}: {int(bad.sum())} points used by cells have NaN or "
                             f"infinite coordinates (first: file point {int(used[i])})")
    if merge_tol:
        first, inv = merge_points(pts, merge_tol)
    else:
        first, inv = np.arange(len(pts)), np.arange(len(pts))
    rep["merged_points"] = int(len(pts) - len(first))
    remap = np.full(n_file, -1, dtype=np.int64)
    remap[used] = inv
    point_src = used[first]          # file point of each mesh point (before detaching)
    group = (used, inv)              # to average point data over merged groups
    points = raw.points[point_src]

    # -- 5. split ----------------------------------------------------------------------
    tets, tet_row, collapsed_cells, collapsed_tets = [], [], 0, 0
    hint = triangle_hint(pieces, remap)
    steiner, forced = [], 0
    for kind, c, rows in pieces:
        g = remap[c]
        if kind not in _SPLITTABLE:
            raise MeshFileError(f"{path}: cannot split {kind} cells")
        sp = split_cells(kind, g, hint=hint, steiner_base=len(points) + len(steiner))
        steiner += [np.unique(g[i]) for i in sp.steiner]
        forced += sp.n_forced
        if kind != "tetra":
            s = np.sort(g, axis=1)
            collapsed_cells += int((s[:, 1:] == s[:, :-1]).any(axis=1).sum())
            d = rep["split"].setdefault(kind, [0, 0])
            d[0] += len(g)
            d[1] += len(sp.tets)
        collapsed_tets += sp.n_collapsed
        tets.append(sp.tets)
        tet_row.append(rows[sp.cell])
    rep["forced_diagonals"], rep["steiner_points"] = forced, len(steiner)
    if forced:
        rep["notes"].append(f"{forced} quad faces split along the diagonal of a triangle face "
                            "lying on them (a tetrahedron, wedge or pyramid glued onto half "
                            "a quad) instead of the smallest-vertex one")
    if steiner:
        points = np.concatenate([points, [points[v].mean(axis=0) for v in steiner]])
        rep["notes"].append(f"{len(steiner)} cells split around an added centre point "
                            "(fields interpolated there)")
    tets, tet_row = np.concatenate(tets), np.concatenate(tet_row)
    all_rows = np.concatenate([rows for _, _, rows in pieces])
    rep["volume_cells"] = int(len(all_rows))
    rep["collapsed_cells"] = collapsed_cells
    rep["collapsed_tets_dropped"] = collapsed_tets
    has_tets = np.zeros(raw.n_cells, dtype=bool)
    has_tets[tet_row] = True
    rep["cells_without_volume"] = int(len(all_rows) - has_tets.sum())
    shared = shared_collapsed_faces(pieces, remap)
    rep["shared_collapsed_faces"] = [
        {"points": [int(point_src[v]) for v in f], "cells": c} for f, c in shared]
    if shared:
        rep["notes"].append(
            f"{len(shared)} faces of the input cells are shared by three or more cells, all "
            "collapsed (they repeat a vertex: " + "; ".join(
                f"{len(c)} cells list face {[int(point_src[v]) for v in f]}" for f, c in shared[:3])
            + "): they vanish in the split into tetrahedra")
    if len(tets) == 0:
        raise EmptyMeshError(f"{path}: all {len(all_rows):,} volume cells are collapsed "
                             "(they repeat vertices until no tetrahedron is left)")

    # -- 6. TetMesh: orientation, degenerate tetrahedra ------------------------------
    mesh = _tetmesh(path, points, tets)
    if mesh.n_dropped and not drop_degenerate:
        gone = np.setdiff1d(np.arange(len(tets)), mesh.kept_cells)
        r = int(tet_row[gone[0]])
        raise DegenerateCellError(
            f"{path}: {len(gone):,} cells have zero volume or repeat a vertex (first: "
            f"file cell {r}, points {[int(point_src[v]) for v in tets[gone[0]]]}); pass "
            "drop_degenerate=True to drop them")
    n_flipped, n_dropped = mesh.n_flipped, mesh.n_dropped
    tets, tet_row = tets[mesh.kept_cells], tet_row[mesh.kept_cells]
    cell_of_tet = tet_row
    # orientation of the input cells: the sum of their tets' signed volumes
    sv = signed_volumes(mesh.local_points, tets)
    rep["inverted_cells"] = int((np.bincount(tet_row, sv, minlength=raw.n_cells) < 0).sum())

    # -- 7. non-manifold faces ---------------------------------------------------------
    nm = non_manifold_faces(tets)
    rep["non_manifold"] = None
    group_src = np.arange(len(points))
    if nm:
        fv = [[int(point_src[v]) for v in f] for f, _ in nm]
        fc = [sorted({int(tet_row[t]) for t in ts}) for _, ts in nm]
        if non_manifold == "error":
            raise NonManifoldError(
                f"{path}: {len(nm)} faces are shared by three or more cells (first: face of "
                f"file points {fv[0]} is shared by file cells {fc[0]}); pass "
                "non_manifold='split' to split the extra cells off")
        tets, group_src, detached = detach_cells(points, tets, tet_row, nm)
        left = non_manifold_faces(tets)
        if left or not detached:       # nothing could be split off: say so, do not pretend
            f, ts = left[0] if left else nm[0]
            cells = sorted({int(tet_row[t]) for t in ts})
            raise NonManifoldError(
                f"{path}: {len(left or nm)} faces are shared by three or more cells that "
                f"cannot be split apart (first: face of file points "
                f"{[int(point_src[group_src[v]]) for v in f]} is shared by file cells {cells}, "
                "which overlap there); fix the cells in the file")
        mesh = _tetmesh(path, points[group_src], tets)
        cell_of_tet = tet_row[mesh.kept_cells]
        rep["non_manifold"] = {"faces": fv, "cells": fc, "handling": "split off",
                               "detached_cells": detached,
                               "duplicated_points": int(len(group_src) - len(points))}
        rep["notes"].append(f"{len(nm)} faces shared by three or more cells: file cells "
                            f"{detached} split off with their own copies of their points")
    rep["flipped_tets"], rep["degenerate_dropped"] = n_flipped, n_dropped
    rep["tets"], rep["points"] = mesh.n_cells, mesh.n_points

    # -- 8. fields ---------------------------------------------------------------------
    rep["point_map"], rep["file_cell"] = remap, cell_of_tet
    expand_fields(mesh, raw, rep, path, field, group, group_src, cell_of_tet, steiner)
    return mesh, rep
