"""The ``vtk`` wheel -> RawMesh: legacy and XML VTK (appended data, pieces,
multi-block, structured grids) and Exodus II.  Optional dependency."""

import contextlib
import os
import warnings

import numpy as np

from ..cells import VTK_TYPE_NAMES
from ..errors import MeshFileError
from . import IO_HINT, CellBlock, RawMesh, one_line
from .cell_counts import NODE_COUNTS, kind_for_count, mismatch_note
from .isolate import can_isolate, run_isolated
from .vtk_checks import check_vtk_legacy, check_vtk_xml

__all__ = ["read_vtk", "EXODUS_EXTS", "dataset_to_raw"]

EXODUS_EXTS = (".e", ".ex2", ".exo", ".exii", ".gen")

def _import():
    """The VTK classes we use, by name, or None without the ``vtk`` wheel."""
    try:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkLogger, vtkOutputWindow, vtkStringOutputWindow
        from vtkmodules.vtkFiltersCore import vtkAppendFilter
        from vtkmodules.vtkIOExodus import vtkExodusIIReader
        from vtkmodules.vtkIOLegacy import vtkDataSetReader
        from vtkmodules.vtkIOXML import vtkXMLGenericDataObjectReader
    except ImportError:
        return None
    return {"vtk_to_numpy": vtk_to_numpy, "vtkLogger": vtkLogger,
            "vtkOutputWindow": vtkOutputWindow, "vtkStringOutputWindow": vtkStringOutputWindow,
            "vtkAppendFilter": vtkAppendFilter, "vtkExodusIIReader": vtkExodusIIReader,
            "vtkDataSetReader": vtkDataSetReader,
            "vtkXMLGenericDataObjectReader": vtkXMLGenericDataObjectReader}


@contextlib.contextmanager
def _captured(v):
    """Route VTK's error output into a string instead of the terminal."""
    prev, level = v["vtkOutputWindow"].GetInstance(), v["vtkLogger"].GetCurrentVerbosityCutoff()
    win = v["vtkStringOutputWindow"]()
    v["vtkOutputWindow"].SetInstance(win)
    v["vtkLogger"].SetStderrVerbosity(v["vtkLogger"].VERBOSITY_OFF)
    try:
        yield win
    finally:
        v["vtkOutputWindow"].SetInstance(prev)
        v["vtkLogger"].SetStderrVerbosity(level)


def _first_error(text):
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for i, ln in enumerate(lines):
        if ln.startswith("ERROR") and i + 1 < len(lines):
            msg = lines[i + 1]
            return msg.split("): ", 1)[-1]
    return None


def _kind(path):
    ext = os.path.splitext(path)[1].lower()
    return "exodus" if ext in EXODUS_EXTS else "legacy" if ext == ".vtk" else "xml"


def _reader(v, path, kind):
    if kind == "exodus":
        r = v["vtkExodusIIReader"]()
        r.SetFileName(path)
        r.UpdateInformation()
        r.SetGenerateImplicitNodeIdArray(1)
        r.SetGenerateObjectIdCellArray(0)
        r.ApplyDisplacementsOff()
        for obj in (r.NODAL, r.ELEM_BLOCK):
            r.SetAllArrayStatus(obj, 1)
        return r, "vtk ExodusII"
    if kind == "legacy":
        r = v["vtkDataSetReader"]()
        r.SetFileName(path)
        r.ReadAllScalarsOn()
        r.ReadAllVectorsOn()
        r.ReadAllNormalsOn()
        r.ReadAllTensorsOn()
        r.ReadAllFieldsOn()
        return r, "vtk legacy"
    r = v["vtkXMLGenericDataObjectReader"]()
    r.SetFileName(path)
    return r, "vtk XML"


def _leaves(obj, v):
    if obj is None:
        return []
    if obj.IsA("vtkDataSet"):
        return [obj]
    out = []
    if obj.IsA("vtkCompositeDataSet"):
        it = obj.NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            d = it.GetCurrentDataObject()
            if d is not None and d.IsA("vtkDataSet"):
                out.append(d)
            it.GoToNextItem()
    return out


def _as_ugrid(ds, v):
    if ds.IsA("vtkUnstructuredGrid"):
        return ds
    f = v["vtkAppendFilter"]()
    f.AddInputData(ds)
    f.Update()
    return f.GetOutput()


def _arrays(data, v):
    out = {}
    for i in range(data.GetNumberOfArrays()):
        a = data.GetArray(i)  # None for string / non-numeric arrays
        if a is None or not a.GetName():
            continue
        out[a.GetName()] = np.asarray(v["vtk_to_numpy"](a)).copy()
    return out


def _cell_types(ug, v):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            arr = ug.GetCellTypes()
            if arr is None or not hasattr(arr, "GetNumberOfTuples"):
                raise TypeError
        except TypeError:
            arr = ug.GetCellTypesArray()
    return np.asarray(v["vtk_to_numpy"](arr), dtype=np.int64)


def _blocks(ug, v, point_base, row_base, notes, path):
    n = ug.GetNumberOfCells()
    if n == 0:
        return []
    ca = ug.GetCells()
    conn = np.asarray(v["vtk_to_numpy"](ca.GetConnectivityArray()), dtype=np.int64)
    offs = np.asarray(v["vtk_to_numpy"](ca.GetOffsetsArray()), dtype=np.int64)
    types = _cell_types(ug, v)
    sizes = np.diff(offs)
    blocks = []
    for t in np.unique(types):
        rows = np.flatnonzero(types == t)
        kind = VTK_TYPE_NAMES.get(int(t), f"vtk_type_{int(t)}")
        nv = NODE_COUNTS.get(kind)
        if nv is None:  # polygons, polyhedra, Lagrange cells: counted only
            blocks.append(CellBlock(kind, None, rows + row_base))
            continue
        for count in np.unique(sizes[rows]):   # ids listed against the declared type
            sel = rows[sizes[rows] == count]
            as_kind = kind if count == nv else kind_for_count(kind, count)
            if as_kind is None:
                raise MeshFileError(
                    f"{path}: file cell {int(sel[0] + row_base)} is declared {kind} ({nv} "
                    f"nodes) but lists {int(count)} point ids; fix the cell's type or its ids")
            if as_kind != kind:
                notes.append(mismatch_note(len(sel), kind, int(count), as_kind))
            c = conn[offs[sel][:, None] + np.arange(int(count))] + point_base
            blocks.append(CellBlock(as_kind, c, sel + row_base))
    return blocks


def read_vtk(path, kind=None, isolate=None):
    """Read ``path`` with the ``vtk`` wheel.

    Parameters
    ----------
    path : str
    kind : ``"exodus"``, ``"legacy"`` (.vtk), ``"xml"`` (.vtu, .pvtu, .vtm,
        ...) or None (by extension)
    isolate : bool or None; read in a forked child so that a crash of VTK on
        a damaged file is an error, not the end of this process (default: on
        Linux)

    Returns
    -------
    RawMesh; points of all blocks/pieces concatenated (Exodus blocks are
    re-joined through their node ids).

    Raises
    ------
    MeshFileError, one line: vtk is not installed (naming the ``io`` extra),
    or its reader reported an error, or it read nothing.
    """
    v = _import()
    if v is None:
        raise MeshFileError(f"{path}: this file needs the optional VTK reader: `{IO_HINT}`")
    kind = kind or _kind(path)
    if kind == "xml":
        check_vtk_xml(path)
    elif kind == "legacy":
        check_vtk_legacy(path)
    if isolate is None:
        isolate = can_isolate()
    if isolate:
        return run_isolated(_read_here, (path, kind), path, "VTK")
    return _read_here(path, kind)


def _read_here(path, kind):
    v = _import()
    with _captured(v) as win:
        r, name = _reader(v, path, kind)
        r.Update()
        out = r.GetOutputDataObject(0)
        text = win.GetOutput()
        err = _first_error(text)
        if err is not None:
            raise MeshFileError(f"{path}: {name[4:]} reader: {one_line(err, 200)}")
        leaves = [_as_ugrid(d, v) for d in _leaves(out, v)]
    raw = _from_leaves(leaves, v, path, name)
    if name.endswith("ExodusII") and r.GetNumberOfTimeSteps() > 1:
        raw.meta["time_steps"] = int(r.GetNumberOfTimeSteps())
        raw.notes.append(f"{raw.meta['time_steps']} time steps: the first is read")
    return raw


def dataset_to_raw(obj, where="VTK data set"):
    """An in-memory VTK data object (a ``vtkDataSet``, a composite of them, or
    a PyVista data set, which is one) -> RawMesh; structured grids and image
    data become hexahedra and voxels (``vtkAppendFilter``)."""
    v = _import()
    if v is None:
        raise MeshFileError(f"{where}: converting VTK or PyVista data needs the vtk wheel: "
                            f"`{IO_HINT}`")
    leaves = [_as_ugrid(d, v) for d in _leaves(obj, v)]
    return _from_leaves(leaves, v, where, "vtk " + type(obj).__name__)


def _from_leaves(leaves, v, path, name):
    leaves = [u for u in leaves if u.GetNumberOfPoints() > 0]
    if not leaves:
        raise MeshFileError(f"{path}: {name[4:]} found no points in it")
    notes, blocks, pts, pdata, cdata = [], [], [], [], []
    exodus = name.endswith("ExodusII")
    base = row = 0
    for u in leaves:
        p = np.asarray(v["vtk_to_numpy"](u.GetPoints().GetData()), dtype=np.float64)
        pd, cd = _arrays(u.GetPointData(), v), _arrays(u.GetCellData(), v)
        blocks += _blocks(u, v, base, row, notes, path)
        pts.append(p)
        pdata.append(pd)
        cdata.append((cd, u.GetNumberOfCells()))
        base += len(p)
        row += u.GetNumberOfCells()
    points = np.concatenate(pts)
    point_data = _join(pdata, [len(p) for p in pts], notes, "point")
    cell_data = _join([c for c, _ in cdata], [k for _, k in cdata], notes, "cell")
    ids = point_data.pop("ImplicitNodeId", None)
    if exodus:  # VTK names the vector of U_X, U_Y, U_Z "U_": call it "U" as netCDF4 does
        point_data, cell_data = (
            {(k[:-1] if k.endswith("_") and a.ndim == 2 and a.shape[1] > 1 else k): a
             for k, a in d.items()} for d in (point_data, cell_data))
    if exodus and ids is not None and len(leaves) > 1:
        points, point_data, blocks = _rejoin(points, point_data, blocks, ids.astype(np.int64))
    return RawMesh(points=points, blocks=blocks, point_data=point_data, cell_data=cell_data,
                   reader=f"{name} (vtk {_version()})", notes=notes, meta={})


def _version():
    try:
        from vtkmodules.vtkCommonCore import vtkVersion
        return vtkVersion.GetVTKVersion()
    except ImportError:
        return "?"


def _join(dicts, counts, notes, where):
    """Concatenate per-block arrays; arrays missing from some blocks are dropped."""
    if len(dicts) == 1:
        return dicts[0]
    names = set().union(*dicts)
    out = {}
    for k in sorted(names):
        have = [d.get(k) for d in dicts]
        shapes = {a.shape[1:] for a in have if a is not None}
        if any(a is None for a, n in zip(have, counts) if n) or len(shapes) != 1:
            notes.append(f"{where} field {k!r} is not defined on every block: left out")
            continue
        out[k] = np.concatenate([a for a in have if a is not None])
    return out


def _rejoin(points, point_data, blocks, ids):
    """Blocks that list the same node (by id) share one point again."""
    uniq, first, inv = np.unique(ids, return_index=True, return_inverse=True)
    blocks = [CellBlock(b.kind, None if b.conn is None else inv[b.conn], b.rows) for b in blocks]
    return points[first], {k: a[first] for k, a in point_data.items()}, blocks
