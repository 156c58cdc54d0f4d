"""meshio -> RawMesh, with meshio's failures turned into one-line MeshFileErrors."""

import contextlib
import io
import os
import warnings

import numpy as np

from ..cells import WEDGE_FROM_MESHIO_VTK
from ..errors import MeshFileError
from . import CellBlock, RawMesh, one_line
from .cell_counts import check_block, checked_meshio_vtk

__all__ = ["read_meshio", "meshio_version", "meshio_to_raw"]

# meshio reorders wedges when it reads these formats (see cells.WEDGE_FROM_MESHIO_VTK)
_VTK_FORMATS = ("vtk", "vtu")


def meshio_version():
    import meshio
    return getattr(meshio, "__version__", "?")


def _format_of(path, file_format):
    if file_format:
        return file_format
    ext = os.path.splitext(path)[1].lower()
    return {".vtk": "vtk", ".vtu": "vtu"}.get(ext, ext.lstrip("."))


def read_meshio(path, file_format=None):
    """Read ``path`` with meshio.

    Parameters
    ----------
    path : str
    file_format : str or None, meshio's format name (None: by extension)

    Returns
    -------
    RawMesh, with ``meta["dropped_by_reader"]`` set when meshio said it skipped
    cells it cannot handle (the caller should then try another reader).

    Raises
    ------
    MeshFileError, one line: meshio is missing, or failed (any exception,
    including the SystemExit some of its readers raise).
    """
    try:
        import meshio
    except ImportError:
        raise MeshFileError(f"{path}: reading mesh files needs meshio: "
                            "`pip install meshio`") from None
    err = io.StringIO()
    notes = []
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), \
                warnings.catch_warnings(), checked_meshio_vtk(path, notes):
            warnings.simplefilter("ignore")
            m = meshio.read(path, file_format=file_format)
    except MeshFileError:
        raise
    except (Exception, SystemExit) as exc:
        text = str(exc) if str(exc) and str(exc) != "1" else err.getvalue()
        raise MeshFileError(f"{path}: as {file_format or 'its extension says'}: "
                            f"{type(exc).__name__}: {one_line(text, 160)}") from None
    said = err.getvalue()
    raw = meshio_to_raw(m, path, _format_of(path, file_format), notes)
    if "cannot handle" in said or "not supported" in said.lower():
        raw.meta["dropped_by_reader"] = one_line(said.replace("Warning:", ""), 160)
    return raw


def meshio_to_raw(m, where="meshio.Mesh", fmt=None, notes=None):
    """An in-memory ``meshio.Mesh`` -> RawMesh.

    where : str, named in messages; fmt : meshio's format name of the file it
    was read from (wedges read from VTK formats are put back into VTK's node
    order), or None for a mesh built in memory (meshio's own order, the one
    its VTK writers expect, is taken as VTK's after the same reordering).
    notes : list of str the reader's observations are appended to (each
    cell's id count is checked against its declared type).
    """
    notes = [] if notes is None else notes
    pts = np.asarray(m.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise MeshFileError(f"{where}: as {fmt or 'its extension says'}: points of "
                            f"shape {pts.shape}")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    blocks, row = [], 0
    for c in m.cells:
        data = c.data
        k = len(data)
        rows = np.arange(row, row + k, dtype=np.int64)
        row += k
        conn, kind = None, c.type
        if isinstance(data, np.ndarray) and data.ndim == 2:
            conn = data.astype(np.int64, copy=False)
            kind, conn = check_block(where, c.type, conn, rows, notes)
            if kind == "wedge" and (fmt is None or fmt in _VTK_FORMATS):
                conn = conn[:, WEDGE_FROM_MESHIO_VTK]
        blocks.append(CellBlock(kind, conn, rows))
    cell_data = {}
    for name, arrays in m.cell_data.items():
        try:
            parts = [np.asarray(a) for a in arrays]
            if len(parts) == len(blocks) and all(len(p) == b.count for p, b in zip(parts, blocks)):
                cell_data[name] = np.concatenate(parts) if parts else np.zeros(0)
        except ValueError:  # blocks with different component counts: not a field
            continue
    return RawMesh(points=pts, blocks=blocks,
                   point_data={k: np.asarray(v) for k, v in m.point_data.items()},
                   cell_data=cell_data, reader=f"meshio {meshio_version()} ({fmt or 'in memory'})",
                   notes=notes)
