"""File data arrays -> scalar point fields of a TetMesh.

Point arrays are carried to the mesh points (averaged over merged points).
Cell arrays are averaged to the points, each tetrahedron weighted by its
volume: ``f(p) = sum_t |V_t| f(cell(t)) / sum_t |V_t|`` over the
tetrahedra ``t`` around ``p``.  An array of ``c >= 2`` components gives
``<name>_magnitude`` and ``<name>_x, _y, _z`` (``_0 .. _{c-1}`` beyond 3).
A cell array whose name a point array already has is renamed ``<name>_cell``.
NaN or infinite values become NaN (no value: rendered transparent) and the
field is kept; a field asked for by name that has no value anywhere is an
error.
"""

import numpy as np

from ..errors import MeshFileError, NonFiniteError

__all__ = ["expand_fields", "describe_array"]

_SKIP = ("gmsh:dim_tags", "ImplicitNodeId")


def _as_2d(a, n):
    a = np.asarray(a)
    if a.dtype.kind not in "biuf" or len(a) != n or a.ndim == 0:
        return None
    return a.reshape(n, -1).astype(np.float64)


def describe_array(name, where, a):
    """Report entry of one file array: name, association, components, range."""
    v = a.reshape(len(a), -1)
    c = v.shape[1]
    vals = np.linalg.norm(v, axis=1) if c > 1 else v[:, 0]
    fin = vals[np.isfinite(vals)]
    rng = [float(fin.min()), float(fin.max())] if len(fin) else [None, None]
    return {"name": name, "association": where, "components": int(c), "range": rng,
            "range_of": "magnitude" if c > 1 else "value",
            "non_finite": int(len(vals) - len(fin))}


def _names(name, c):
    if c == 1:
        return [name]
    sub = "xyz" if c <= 3 else [str(i) for i in range(c)]
    return [f"{name}_magnitude"] + [f"{name}_{s}" for s in sub[:c]]


def _columns(v):
    """(n, c) -> list of (n,) columns matching :func:`_names`."""
    if v.shape[1] == 1:
        return [v[:, 0]]
    return [np.linalg.norm(v, axis=1)] + [v[:, i] for i in range(v.shape[1])]


def expand_fields(mesh, raw, rep, path, field, group, group_src, cell_of_tet, extra=()):
    """Attach the fields of ``raw`` to ``mesh`` and describe them in ``rep``.

    Parameters
    ----------
    mesh : TetMesh (its fields are added here)
    raw : RawMesh
    rep : dict, gets ``fields_in_file``, ``fields`` and notes
    field : str or None, keep only this field (or the fields of this array)
    group : (used (u,) int64 file points, inv (u,) int64 merged point of each)
    group_src : (n,) int64, merged point of each mesh point
    cell_of_tet : (m,) int64, file cell row of each mesh tetrahedron
    extra : list of int64 arrays, merged points whose mean gives each added
        (centre) point, numbered after the merged points
    """
    used, inv = group
    n_file, n_rows = len(raw.points), raw.n_cells
    arrays, described = [], []
    for name, a in raw.point_data.items():
        v = _as_2d(a, n_file)
        if v is None or name in _SKIP:
            continue
        described.append(describe_array(name, "point", v))
        arrays.append((name, "point", v))
    point_names = {a[0] for a in arrays}
    for name, a in raw.cell_data.items():
        v = _as_2d(a, n_rows)
        if v is None or name in _SKIP:
            continue
        described.append(describe_array(name, "cell", v))
        arrays.append((name + "_cell" if name in point_names else name, "cell", v))
    rep["fields_in_file"] = described
    offered = [(name, where, v, _names(name, v.shape[1])) for name, where, v in arrays]
    if field is not None:
        offered = [o for o in offered if o[0] == field or field in o[3]]
        if not offered:
            pf = sorted(n for name, w, v in arrays if w == "point"
                        for n in _names(name, v.shape[1]))
            cf = sorted(n for name, w, v in arrays if w == "cell"
                        for n in _names(name, v.shape[1]))
            have = ", ".join(pf) or "none"
            more = f"; cell fields: {', '.join(cf)}" if cf else ""
            raise MeshFileError(f"{path}: no point field {field!r} (point fields: {have}{more})")
    counts = np.bincount(inv).astype(np.float64)
    if any(w == "cell" for _, w, _, _ in offered):
        p = mesh.local_points
        t = mesh.tets
        vol = np.abs(np.einsum("ij,ij->i", p[t[:, 1]] - p[t[:, 0]],
                               np.cross(p[t[:, 2]] - p[t[:, 0]], p[t[:, 3]] - p[t[:, 0]])))
        flat = t.ravel()
        wsum = np.bincount(flat, np.repeat(vol, 4), minlength=mesh.n_points)
        nsum = np.bincount(flat, minlength=mesh.n_points).astype(np.float64)
    averaged = []
    for name, where, v, names in offered:
        for sub, col in zip(names, _columns(v)):
            if field is not None and field != name and field != sub:
                continue
            if where == "point":
                merged = np.bincount(inv, col[used]) / counts
                if len(extra):
                    merged = np.concatenate([merged, [merged[v].mean() for v in extra]])
                values = merged[group_src]
            else:
                per_tet = np.repeat(col[cell_of_tet], 4)
                num = np.bincount(flat, np.repeat(vol, 4) * per_tet, minlength=mesh.n_points)
                plain = np.bincount(flat, per_tet, minlength=mesh.n_points)
                with np.errstate(invalid="ignore", divide="ignore"):
                    values = np.where(wsum > 0, num / wsum, plain / np.maximum(nsum, 1))
                averaged.append(sub)
            bad = ~np.isfinite(values)
            if bad.all() and field is not None:
                raise NonFiniteError(f"{path}: field {sub!r} has no value at any point "
                                     "(all NaN or infinite)")
            if bad.any():
                values = np.where(bad, np.nan, values)
                what = ("every point" if bad.all()
                        else f"{int(bad.sum()):,} of {len(values):,} points")
                rep["notes"].append(f"field {sub!r} is NaN or infinite at {what}: no value "
                                    "there (rendered transparent)")
            mesh.add_field(sub, values)
    if averaged:
        rep["notes"].append("cell fields averaged to the points (volume-weighted): "
                            + ", ".join(averaged))
    rep["fields"] = list(mesh.fields)
