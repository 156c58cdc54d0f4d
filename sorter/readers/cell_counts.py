"""A cell's point-id count against its declared type, on every reader path.

A file may declare a type whose node count differs from the ids it lists (a
20-node hexahedron written with the linear hexahedron type).  Cut into
chunks of the declared size, such cells give the wrong geometry without any
error.  Each reader checks the count of every cell: a count that is the node
count of a type of the same family (hexahedron: 8, 20, 24, 27; tetra: 4, 10;
wedge: 6, 12, 15, 18; pyramid: 5, 13, 14) is read as that type (and then
linearised to its corners, as such cells are); any other count is refused
with a message naming the file, the cell and both counts.

``meshio`` keeps no per-cell counts of VTK XML and legacy 5.x files: it takes
the ids of each cell from the end of its range.  :func:`checked_meshio_vtk`
checks them at the one place meshio sees them.
"""

import contextlib
import sys

import numpy as np

from ..cells import LINEAR_OF, NODES
from ..errors import MeshFileError

__all__ = ["NODE_COUNTS", "kind_for_count", "check_block", "checked_meshio_vtk",
           "mismatch_note"]

#: Fixed node counts of the cell types (linear and higher-order).
NODE_COUNTS = dict(NODES, vertex=1, pixel=4, tetra10=10, hexahedron20=20, hexahedron24=24,
                   hexahedron27=27, wedge12=12, wedge15=15, wedge18=18, pyramid13=13,
                   pyramid14=14, line3=3, line4=4, triangle6=6, triangle7=7, quad8=8, quad9=9,
                   quad6=6)

_FAMILY = {}
for _k, _n in NODE_COUNTS.items():
    _FAMILY.setdefault(LINEAR_OF.get(_k, _k), {})[_n] = _k
_FAMILY["voxel"] = {8: "voxel"}


def kind_for_count(kind, count):
    """The type of ``kind``'s family with ``count`` nodes, or None."""
    return _FAMILY.get(LINEAR_OF.get(kind, kind), {}).get(int(count))


def mismatch_note(n, kind, count, as_kind):
    return (f"{n:,} cells declared {kind} ({NODE_COUNTS[kind]} nodes) list {count} point ids: "
            f"read as {as_kind}")


def _refuse(path, row, kind, count):
    return MeshFileError(
        f"{path}: file cell {int(row)} is declared {kind} ({NODE_COUNTS[kind]} nodes) but "
        f"lists {int(count)} point ids; fix the cell's type or its ids")


def check_block(path, kind, conn, rows, notes):
    """``(kind, conn)`` of a block whose cells all list ``conn.shape[1]`` ids:
    as declared when the count fits, else the type of the family that has
    that many nodes (noted); MeshFileError when none has."""
    expected = NODE_COUNTS.get(kind)
    if expected is None or conn.ndim != 2 or conn.shape[1] == expected:
        return kind, conn
    as_kind = kind_for_count(kind, conn.shape[1])
    if as_kind is None:
        raise _refuse(path, rows[0] if len(rows) else 0, kind, conn.shape[1])
    notes.append(mismatch_note(len(conn), kind, conn.shape[1], as_kind))
    return as_kind, conn


@contextlib.contextmanager
def checked_meshio_vtk(path, notes):
    """Within the block, meshio's VTK readers (XML and legacy 5.x) check the
    id count of every cell against its type (see the module docstring)."""
    try:
        from meshio import _vtk_common as common
    except ImportError:
        yield
        return
    original = common.vtk_cells_from_data
    to_meshio = common.vtk_to_meshio_type
    to_vtk = common.meshio_to_vtk_type

    def checked(connectivity, offsets, types, cell_data_raw):
        offsets = np.asarray(offsets)
        types = np.asarray(types).copy()
        sizes = np.diff(np.concatenate([[0], offsets]))
        for t in np.unique(types):
            kind = to_meshio.get(int(t))
            expected = NODE_COUNTS.get(kind)
            if expected is None:
                continue
            rows = np.flatnonzero(types == t)
            wrong = rows[sizes[rows] != expected]
            for count in np.unique(sizes[wrong]):
                sel = wrong[sizes[wrong] == count]
                as_kind = kind_for_count(kind, count)
                if as_kind is None or as_kind not in to_vtk:
                    raise _refuse(path, sel[0], kind, count)
                types[sel] = to_vtk[as_kind]
                notes.append(mismatch_note(len(sel), kind, int(count), as_kind))
        return original(connectivity, offsets, types, cell_data_raw)

    users = [m for name, m in list(sys.modules.items())
             if name.startswith("meshio.") and getattr(m, "vtk_cells_from_data", None) is original]
    for m in users:
        m.vtk_cells_from_data = checked
    try:
        yield
    finally:
        for m in users:
            m.vtk_cells_from_data = original
