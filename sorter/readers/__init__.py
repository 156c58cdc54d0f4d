"""File readers behind :func:`sorter.io.read_mesh`.

Each reader turns one file into a :class:`RawMesh` — points, cell blocks and
data arrays as the file holds them, nothing converted yet — or raises
:class:`~sorter.errors.MeshFileError` with a one-line reason.

``meshio_reader``  meshio (VTK, Gmsh, MEDIT, Exodus, AVS UCD, ...), first choice
``vtk_reader``     the ``vtk`` wheel (legacy/XML VTK incl. appended data and
                   pieces, Exodus II), optional: ``pip install tetsprite[io]``
``exodus``         Exodus II through netCDF4, optional
``plot3d``         PLOT3D structured grids and q files (our own reader)
``small_formats``  KVSML and HAVS ``.off`` tetrahedra (our own readers)
``vtk_checks``     declared sizes checked before VTK's C++ readers see a file
``isolate``        VTK's readers run in a forked child: a crash is an error
``build``          RawMesh -> tetrahedra, repairs and a report
``repair``         merging points, non-manifold faces, diagonal hints
``fields``         file arrays -> scalar point fields
``cell_counts``    each cell's id count checked against its declared type

Only regular files are read (:func:`regular_file`), never more than their size.
"""

import errno
import os
import stat
from dataclasses import dataclass, field as _field

import numpy as np

from ..errors import MeshFileError

__all__ = ["RawMesh", "CellBlock", "IO_HINT", "one_line", "regular_file"]

#: The install hint for the optional readers.
IO_HINT = "pip install tetsprite[io]"


def one_line(text, limit=300):
    """``text`` on one line (whitespace collapsed), cut to ``limit`` characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[:limit - 3] + "..."


_KINDS = ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a named pipe"), (stat.S_ISSOCK, "a socket"))


def regular_file(path, what="mesh file"):
    """The size in bytes of ``path``, a regular file (symbolic links followed).

    Raises MeshFileError, one line, for a missing file, a dangling link, a
    link loop, a directory, or anything else that is not a regular file
    (a device such as ``/dev/zero``, a named pipe): those are never opened,
    so reading can neither hang nor grow without bound.
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise MeshFileError(f"{path}: symbolic link loop") from None
        if exc.errno == errno.ENOENT and os.path.islink(path):
            raise MeshFileError(f"{path}: symbolic link to a missing file "
                                f"({os.readlink(path)})") from None
        if exc.errno == errno.ENOENT:
            raise MeshFileError(f"{path}: no such file") from None
        raise MeshFileError(f"{path}: cannot open it: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise MeshFileError(f"{path}: is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a regular file")
        raise MeshFileError(f"{path}: is {kind}, not a {what}; copy the data to a file first")
    return st.st_size


@dataclass
class CellBlock:
    """Cells of one type.

    kind : str, meshio's type name (``"hexahedron"``, ``"triangle"``, ...)
    conn : (k, nv) int64 vertex ids in VTK node order, or None for cells we
        only count (polyhedra, polygons, Lagrange cells)
    rows : (k,) int64, the position of each cell in the file's cell order
        (the index into :attr:`RawMesh.cell_data` arrays)
    """
    kind: str
    conn: object
    rows: np.ndarray

    @property
    def count(self):
        return len(self.rows)


@dataclass
class RawMesh:
    """A mesh file's content, as read.

    points : (n, 3) float64
    blocks : list of CellBlock
    point_data : dict str -> (n,) or (n, c) array
    cell_data : dict str -> (N,) or (N, c) array over the file's N cells
    reader : str, what read it (for the report)
    notes : list of str, what the reader noticed
    meta : dict, reader-specific facts (time steps, freestream values, ...)
    """
    points: np.ndarray
    blocks: list
    point_data: dict = _field(default_factory=dict)
    cell_data: dict = _field(default_factory=dict)
    reader: str = ""
    notes: list = _field(default_factory=list)
    meta: dict = _field(default_factory=dict)

    @property
    def n_cells(self):
        return sum(b.count for b in self.blocks)

    def type_counts(self):
        """dict type name -> number of cells, in first-seen order."""
        out = {}
        for b in self.blocks:
            out[b.kind] = out.get(b.kind, 0) + b.count
        return out
