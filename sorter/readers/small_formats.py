"""Two small tetrahedral formats no library reads (our own readers).

HAVS ``.off`` (the format of the HAVS volume renderer): a line ``nv nt``,
then ``nv`` lines ``x y z s`` and ``nt`` lines ``i j k l`` (0-based).  The
fourth column becomes the point field ``value``.

KVSML (``.kvsml``, KVS's XML): an ``UnstructuredVolumeObject`` of
``tetrahedra`` or ``hexahedra`` whose ``Coord``, ``Connection`` and ``Value``
``DataArray``\\ s are inline or in external files (``ascii``: numbers
separated by spaces or commas; ``binary``: raw little-endian).  The node
values become the point field ``value`` (``value_magnitude`` and components
when ``veclen > 1``).

Declared counts are checked against the file sizes before anything is read.
"""

import os
import re
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import MeshFileError
from . import CellBlock, RawMesh, one_line, regular_file

__all__ = ["read_havs", "read_kvsml", "looks_like_havs"]

_HEAD = re.compile(rb"\A\s*(\d+)\s+(\d+)\s*\n")


def looks_like_havs(path):
    """True when the file starts with a line of two counts."""
    with open(path, "rb") as f:
        return _HEAD.match(f.read(64)) is not None


def _numbers(text, path, what):
    try:
        return np.array(text.replace(b",", b" ").split(), dtype=np.float64)
    except ValueError as exc:
        raise MeshFileError(f"{path}: {what} holds something that is not a number: "
                            f"{one_line(exc, 80)}") from None


def read_havs(path):
    """Read a HAVS ``.off`` tetrahedral mesh.

    Returns
    -------
    RawMesh with one ``tetra`` block and point data ``value`` (n,) float64.
    """
    with open(path, "rb") as f:
        data = f.read()
    m = _HEAD.match(data)
    if m is None:
        raise MeshFileError(f"{path}: not a HAVS .off file (no 'nv nt' first line)")
    nv, nt = int(m.group(1)), int(m.group(2))
    if 8 * nv + 8 * nt > len(data):  # at least "x y z s\n" and "i j k l\n"
        raise MeshFileError(f"{path}: declares {nv:,} points and {nt:,} cells, more than "
                            f"its {len(data):,} bytes can hold")
    vals = _numbers(data[m.end():], path, "the body")
    if len(vals) != 4 * nv + 4 * nt:
        raise MeshFileError(f"{path}: {len(vals):,} numbers after the header, "
                            f"{4 * nv + 4 * nt:,} expected for {nv:,} points and {nt:,} cells")
    pts = vals[:4 * nv].reshape(nv, 4)
    cells = vals[4 * nv:].reshape(nt, 4)
    if not np.all(np.mod(cells, 1) == 0):
        raise MeshFileError(f"{path}: cell vertex indices that are not integers")
    return RawMesh(points=pts[:, :3].copy(),
                   blocks=[CellBlock("tetra", cells.astype(np.int64), np.arange(nt))],
                   point_data={"value": pts[:, 3].copy()}, reader="HAVS .off (tetsprite)")


_KVS_TYPES = {"tetrahedra": ("tetra", 4), "hexahedra": ("hexahedron", 8),
              "quadratic tetrahedra": ("tetra10", 10),
              "quadratic hexahedra": ("hexahedron20", 20)}
_KVS_DTYPES = {"float": "<f4", "double": "<f8", "char": "i1", "uchar": "u1", "short": "<i2",
               "ushort": "<u2", "int": "<i4", "uint": "<u4", "long": "<i8", "ulong": "<u8"}


def _array(path, node, count, what):
    """The values of a KVSML DataArray element: (count,) float64."""
    if node is None:
        raise MeshFileError(f"{path}: no DataArray for {what}")
    fmt, src = node.get("format", "ascii"), node.get("file")
    if src:
        src = os.path.join(os.path.dirname(path), src)
        if not os.path.exists(src) and not os.path.islink(src):
            raise MeshFileError(f"{path}: the {what} file {src} is missing")
        size = regular_file(src, f"{what} data file")
        if (count > size) if fmt == "ascii" else (count * 1 > size):
            raise MeshFileError(f"{path}: {what} declares {count:,} values, more than "
                                f"{os.path.basename(src)}'s {size:,} bytes hold")
        with open(src, "rb") as f:
            raw = f.read()
    else:
        raw = (node.text or "").encode()
    if fmt == "binary":
        dt = np.dtype(_KVS_DTYPES.get(node.get("type", "float"), "<f4"))
        if len(raw) != count * dt.itemsize:
            raise MeshFileError(f"{path}: {what} holds {len(raw):,} bytes, "
                                f"{count * dt.itemsize:,} expected")
        vals = np.frombuffer(raw, dt).astype(np.float64)
    else:
        vals = _numbers(raw, path, what)
    if len(vals) != count:
        raise MeshFileError(f"{path}: {what} holds {len(vals):,} values, {count:,} expected")
    return vals


def read_kvsml(path):
    """Read a KVSML unstructured volume (tetrahedra or hexahedra).

    Returns
    -------
    RawMesh with one cell block and point data ``value`` when present.
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise MeshFileError(f"{path}: not readable XML: {one_line(exc, 120)}") from None
    obj = root.find(".//UnstructuredVolumeObject")
    if obj is None:
        kinds = sorted({o.get("type", "?") for o in root.iter("Object")}) or ["none"]
        raise MeshFileError(f"{path}: holds no unstructured volume (KVSML objects: "
                            f"{', '.join(kinds)})")
    ctype = obj.get("cell_type", "tetrahedra")
    if ctype not in _KVS_TYPES:
        raise MeshFileError(f"{path}: KVSML cell type {ctype!r} is not supported "
                            f"(supported: {', '.join(_KVS_TYPES)})")
    kind, nv = _KVS_TYPES[ctype]
    node, cell = obj.find("Node"), obj.find("Cell")
    try:
        n = int(node.get("nnodes"))
        m = int(cell.get("ncells"))
    except (AttributeError, TypeError, ValueError):
        raise MeshFileError(f"{path}: Node nnodes or Cell ncells missing or not a count") from None
    if n < 0 or m < 0:
        raise MeshFileError(f"{path}: negative counts ({n} nodes, {m} cells)")
    xyz = _array(path, node.find("Coord/DataArray"), 3 * n, "Coord").reshape(n, 3)
    conn = _array(path, cell.find("Connection/DataArray"), nv * m, "Connection")
    if not np.all(np.mod(conn, 1) == 0):
        raise MeshFileError(f"{path}: Connection holds indices that are not integers")
    point_data = {}
    value = node.find("Value")
    if value is not None and value.find("DataArray") is not None:
        try:
            veclen = int(value.get("veclen", "1"))
        except ValueError:
            raise MeshFileError(f"{path}: Value veclen is not a count") from None
        if not 1 <= veclen <= 64:
            raise MeshFileError(f"{path}: Value veclen {veclen} out of range")
        v = _array(path, value.find("DataArray"), veclen * n, "Value")
        point_data["value"] = v if veclen == 1 else v.reshape(n, veclen)
    return RawMesh(points=xyz, blocks=[CellBlock(kind, conn.astype(np.int64).reshape(m, nv),
                                                 np.arange(m))],
                   point_data=point_data, reader="KVSML (tetsprite)")
