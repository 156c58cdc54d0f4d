"""Exodus II through netCDF4 -> RawMesh.  Optional dependency (netCDF4).

Reads the coordinates (``coord`` or ``coordx/y/z``), every element block
(``connect<i>`` with its ``elem_type``), nodal variables (``vals_nod_var`` or
``vals_nod_var<j>``) and element variables (``vals_elem_var<j>eb<i>``) at
one time step (the first by default; :func:`exodus_times` lists them).  Variables named ``<base>_X, _Y, _Z`` become one vector.
"""

import os

import numpy as np

from ..errors import MeshFileError
from . import IO_HINT, CellBlock, RawMesh, one_line

__all__ = ["read_exodus", "check_exodus", "exodus_times"]

# Exodus element family (prefix of elem_type) -> {nodes per element: meshio type}
_FAMILIES = {
    "TET": ("tetra", 4, {4: "tetra", 10: "tetra10"}),
    "HEX": ("hexahedron", 8, {8: "hexahedron", 20: "hexahedron20", 27: "hexahedron27"}),
    "WEDGE": ("wedge", 6, {6: "wedge", 15: "wedge15", 18: "wedge18"}),
    "PYRA": ("pyramid", 5, {5: "pyramid", 13: "pyramid13", 14: "pyramid14"}),
}
_SURFACE = {"TRI": "triangle", "QUAD": "quad", "SHELL": "quad", "BEAM": "line",
            "BAR": "line", "TRUSS": "line", "EDGE": "line", "SPHERE": "vertex",
            "CIRCLE": "vertex", "POINT": "vertex", "NSIDED": "polygon", "NFACED": "polyhedron"}


def _names(ds, var):
    if var not in ds.variables:
        return []
    import netCDF4
    raw = ds.variables[var][:]
    return [str(s).strip() for s in netCDF4.chartostring(raw)]


def _pad4(n):
    return (n + 3) // 4 * 4


def _classic_size(ds):
    """The least size in bytes of a classic (CDF-1/CDF-2) netCDF file with the
    schema of ``ds``: its header, written out, plus all variable data.  A file
    shorter than that is truncated (netCDF reads the missing data as zeros)."""
    offset = 8 if ds.file_format == "NETCDF3_64BIT_OFFSET" else 4

    def name(s):
        return 4 + _pad4(len(s.encode()))

    def atts(obj):
        n = 8
        for a in obj.ncattrs():
            v = obj.getncattr(a)
            size = len(v.encode()) if isinstance(v, str) else np.asarray(v).nbytes
            n += name(a) + 8 + _pad4(size)
        return n

    head = 8 + 8 + sum(name(d) + 4 for d in ds.dimensions) + atts(ds) + 8
    fixed = rec = 0
    nrec = 0
    for v in ds.variables.values():
        head += name(v.name) + 4 + 4 * len(v.dimensions) + atts(v) + 8 + offset
        dims = [ds.dimensions[d] for d in v.dimensions]
        per = int(np.prod([len(d) for d in dims if not d.isunlimited()], dtype=np.float64))
        per *= v.dtype.itemsize
        if dims and dims[0].isunlimited():
            rec += _pad4(per)
            nrec = len(dims[0])
        else:
            fixed += _pad4(per)
    return head + fixed + nrec * rec


class _Guard:
    """Refuses truncated classic files and variables larger than the file."""

    def __init__(self, path, ds):
        self.path, self.ds = path, ds
        self.limit = None
        if ds.file_format in ("NETCDF3_CLASSIC", "NETCDF3_64BIT_OFFSET"):
            size, need = os.path.getsize(path), _classic_size(ds)
            if size < need:
                raise MeshFileError(f"{path}: truncated: {size:,} bytes, its header "
                                    f"declares at least {need:,}")
        if ds.file_format.startswith("NETCDF3"):
            self.limit = os.path.getsize(path) + 1024

    def read(self, name, index=None):
        var = self.ds.variables[name]
        size = int(np.prod(var.shape, dtype=np.float64)) * var.dtype.itemsize
        if self.limit is not None and size > self.limit:
            raise MeshFileError(f"{self.path}: variable {name!r} declares {var.shape} values, "
                                f"more than the file's {self.limit - 1024:,} bytes hold")
        return np.asarray(var[:] if index is None else var[index])


def _kind(elem_type, nodes):
    t = elem_type.upper()
    for prefix, (linear, corners, known) in _FAMILIES.items():
        if t.startswith(prefix):
            if nodes in known:
                return known[nodes], nodes
            if nodes > corners:
                return linear, corners  # unknown higher order: corners only
            return None, 0
    for prefix, kind in _SURFACE.items():
        if t.startswith(prefix):
            return kind, 0
    return f"exodus_{elem_type or 'unknown'}", 0


def _vectors(fields):
    """Join scalars named ``<base>_X, _Y(, _Z)`` or ``<base>X, Y(, Z)`` into
    (n, 2 or 3) vectors named ``<base>``."""
    out = dict(fields)
    for name in list(fields):
        if name[-1:] not in "xX" or len(name) < 2 or name not in out:
            continue
        base, up = name[:-1], name[-1] == "X"
        y, z = base + ("Y" if up else "y"), base + ("Z" if up else "z")
        label = base[:-1] if base.endswith("_") else base
        if y not in out or not label or label in out:
            continue
        comps = [name, y] + ([z] if z in out else [])
        out[label] = np.column_stack([out.pop(c) for c in comps])
    return out


def check_exodus(path):
    """Refuse a truncated classic netCDF file before any reader sees it
    (netCDF reads missing data as zeros).  Does nothing without netCDF4."""
    try:
        import netCDF4
    except ImportError:
        return
    try:
        ds = netCDF4.Dataset(path, "r")
    except Exception:  # netCDF4 raises many kinds on damaged files: the readers will say
        return
    try:
        _Guard(path, ds)
    except MeshFileError:
        raise
    except Exception:  # a schema too odd to size: the readers will say
        pass
    finally:
        ds.close()


def exodus_times(path):
    """The time of each step of an Exodus II file: (k,) float64 (netCDF4)."""
    try:
        import netCDF4
    except ImportError:
        raise MeshFileError(f"{path}: reading Exodus II time steps needs netCDF4: "
                            f"`{IO_HINT}`") from None
    try:
        with netCDF4.Dataset(path, "r") as ds:
            ds.set_auto_mask(False)
            if "time_whole" in ds.variables:
                return np.asarray(_Guard(path, ds).read("time_whole"), dtype=np.float64).ravel()
            steps = len(ds.dimensions["time_step"]) if "time_step" in ds.dimensions else 0
            return np.arange(steps, dtype=np.float64)
    except MeshFileError:
        raise
    except Exception as exc:
        raise MeshFileError(f"{path}: cannot read its time steps: "
                            f"{type(exc).__name__}: {one_line(exc, 160)}") from None


def read_exodus(path, step=0):
    """Read an Exodus II file with netCDF4 (time step ``step``, default the first).

    Returns
    -------
    RawMesh

    Raises
    ------
    MeshFileError, one line: netCDF4 missing (naming the ``io`` extra), not a
    netCDF file, or required variables missing or inconsistent.
    """
    try:
        import netCDF4
    except ImportError:
        raise MeshFileError(f"{path}: reading Exodus II directly needs netCDF4: "
                            f"`{IO_HINT}`") from None
    try:
        ds = netCDF4.Dataset(path, "r")
    except Exception as exc:  # netCDF4 raises many kinds on damaged files
        raise MeshFileError(f"{path}: netCDF4 cannot open it: "
                            f"{type(exc).__name__}: {one_line(exc, 160)}") from None
    try:
        ds.set_auto_mask(False)
        return _read(path, ds, step)
    except MeshFileError:
        raise
    except Exception as exc:  # netCDF4 and numpy on a damaged file
        raise MeshFileError(f"{path}: not a readable Exodus II file: "
                            f"{type(exc).__name__}: {one_line(exc, 160)}") from None
    finally:
        ds.close()


def _read(path, ds, step=0):
    g, dims, var = _Guard(path, ds), ds.dimensions, ds.variables
    if "num_nodes" not in dims:
        raise MeshFileError(f"{path}: not an Exodus II file (no num_nodes dimension)")
    n = len(dims["num_nodes"])
    if "coord" in var:
        xyz = g.read("coord").astype(np.float64).T
    else:
        xyz = np.column_stack([g.read(f"coord{c}").astype(np.float64)
                               for c in "xyz" if f"coord{c}" in var])
    if xyz.shape[0] != n or xyz.shape[1] not in (2, 3):
        raise MeshFileError(f"{path}: coordinates have shape {xyz.shape}, expected ({n}, 3)")
    if xyz.shape[1] == 2:
        xyz = np.column_stack([xyz, np.zeros(n)])
    nblk = len(dims["num_el_blk"]) if "num_el_blk" in dims else 0
    blocks, notes, row = [], [], 0
    elem_names = _names(ds, "name_elem_var")
    cell_parts = {k: [] for k in elem_names}
    table = g.read("elem_var_tab") if "elem_var_tab" in var else None
    steps = len(dims["time_step"]) if "time_step" in dims else 0
    if steps and not 0 <= step < steps:
        raise MeshFileError(f"{path}: no time step {step} (it has {steps}: 0..{steps - 1})")
    for i in range(1, nblk + 1):
        cname = f"connect{i}"
        if cname not in var:
            continue
        conn = g.read(cname).astype(np.int64)
        if conn.ndim != 2:
            raise MeshFileError(f"{path}: {cname} has shape {conn.shape}")
        etype = getattr(var[cname], "elem_type", "")
        kind, use = _kind(etype, conn.shape[1])
        k = len(conn)
        rows = np.arange(row, row + k, dtype=np.int64)
        row += k
        if kind is None:
            notes.append(f"block {i}: {k} {etype} cells with {conn.shape[1]} nodes ignored")
            kind = f"exodus_{etype}"
        c = conn[:, :use] - 1 if use else None
        blocks.append(CellBlock(kind, c, rows))
        for j, name in enumerate(elem_names, start=1):
            vname = f"vals_elem_var{j}eb{i}"
            on = table is None or (table.shape[0] >= i and table.shape[1] >= j
                                   and table[i - 1, j - 1])
            if on and vname in var and steps:
                cell_parts[name].append(g.read(vname, step).astype(np.float64))
            else:
                cell_parts[name].append(np.full(k, np.nan))
    point_data = {}
    if steps:
        names = _names(ds, "name_nod_var")
        for j, name in enumerate(names, start=1):
            if "vals_nod_var" in var:
                point_data[name] = g.read("vals_nod_var", (step, j - 1)).astype(np.float64)
            elif f"vals_nod_var{j}" in var:
                point_data[name] = g.read(f"vals_nod_var{j}", step).astype(np.float64)
    cell_data = {k: np.concatenate(v) for k, v in cell_parts.items() if v}
    meta = {"time_steps": steps, "step": step}
    if steps > 1:
        notes.append(f"{steps} time steps: step {step} is read" if step
                     else f"{steps} time steps: the first is read")
    return RawMesh(points=xyz, blocks=blocks, point_data=_vectors(point_data),
                   cell_data=_vectors(cell_data),
                   reader=f"Exodus II via netCDF4 ({ds.file_format})", notes=notes, meta=meta)
