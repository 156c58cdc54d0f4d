"""PLOT3D structured grids (and q solution files) -> RawMesh of hexahedra.

File naming: the grid ``<stem>xyz<ext>`` goes with the solution
``<stem>q<ext>`` (``combxyz.bin`` / ``combq.bin``), ``<name>.xyz``, ``.x``,
``.g`` or ``.grd`` with ``<name>.q``.  Either file may be given; the other is
found next to it.  A grid without a q file is read without fields.

Layout: detected from the file size, trying big- then little-endian, with
or without Fortran record markers, single- or multi-block (a leading block
count), float32 or float64, with or without an ``iblank`` int32 array.  The
grid must match its declared size exactly; a q file may carry trailing bytes
(reported).  Declared sizes are checked against the file size before anything
is allocated.

Grid: ``ni nj nk`` (int32), then ``x``, ``y``, ``z`` (``i`` fastest).  q:
``ni nj nk``, the freestream values ``mach, alpha, reynolds, time``, then
five arrays per point: density, momentum x/y/z, total energy.  Cell
``(i, j, k)`` is the hexahedron of points ``(i..i+1, j..j+1, k..k+1)`` in VTK
order; points with ``iblank == 0`` blank the cells around them.
"""

import os
import re

import numpy as np

from ..errors import MeshFileError
from . import CellBlock, RawMesh, regular_file

__all__ = ["read_plot3d", "plot3d_pair", "looks_like_plot3d"]

_GRID_EXT = (".xyz", ".x", ".g", ".grd")


def plot3d_pair(path):
    """(grid path, q path or None) for a grid or q file ``path``."""
    d, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    if ext.lower() == ".q":
        for e in _GRID_EXT:
            if os.path.exists(os.path.join(d, stem + e)):
                return os.path.join(d, stem + e), path
        return path, None
    if ext.lower() in _GRID_EXT:
        q = os.path.join(d, stem + ".q")
        return path, q if os.path.exists(q) else None
    low = stem.lower()
    if "xyz" in low:
        i = low.rfind("xyz")
        letter = "Q" if stem[i:i + 3].isupper() else "q"
        q = os.path.join(d, stem[:i] + letter + stem[i + 3:] + ext)
        return path, q if os.path.exists(q) else None
    for m in reversed(list(re.finditer("q", low))):
        letters = "XYZ" if stem[m.start()] == "Q" else "xyz"
        g = os.path.join(d, stem[:m.start()] + letters + stem[m.end():] + ext)
        if os.path.exists(g):
            return g, path
    return path, None


def _payload(buf, order):
    """Strip Fortran record markers if ``buf`` is a sequence of records; else None."""
    pos, parts, n = 0, [], len(buf)
    while pos < n:
        if pos + 4 > n:
            return None
        k = int(np.frombuffer(buf, dtype=order + "i4", count=1, offset=pos)[0])
        if k < 0 or pos + 8 + k > n:
            return None
        end = int(np.frombuffer(buf, dtype=order + "i4", count=1, offset=pos + 4 + k)[0])
        if end != k:
            return None
        parts.append(buf[pos + 4:pos + 4 + k])
        pos += 8 + k
    return b"".join(parts) if len(parts) >= 2 else None


def _header(buf, order, multi):
    """(dims list, header bytes) or None when the values are implausible."""
    if multi:
        if len(buf) < 4:
            return None
        nb = int(np.frombuffer(buf, order + "i4", 1)[0])
        if not 1 <= nb <= len(buf) // 12:
            return None
        off = 4
    else:
        nb, off = 1, 0
    if len(buf) < off + 12 * nb:
        return None
    dims = np.frombuffer(buf, order + "i4", 3 * nb, off).reshape(nb, 3).astype(np.int64)
    if (dims < 1).any() or (dims.prod(axis=1) > len(buf)).any():
        return None
    return [tuple(int(x) for x in r) for r in dims], off + 12 * nb


def _layouts(buf):
    for order in (">", "<"):
        for marked in (False, True):
            data = _payload(buf, order) if marked else buf
            if data is None:
                continue
            for multi in (False, True):
                h = _header(data, order, multi)
                if h is not None:
                    yield order, marked, multi, data, h[0], h[1]


def _read_grid(path):
    buf = _bytes(path)
    for order, marked, multi, data, dims, off in _layouts(buf):
        npts = sum(a * b * c for a, b, c in dims)
        for prec, iblank in ((4, False), (4, True), (8, False), (8, True)):
            if off + npts * (3 * prec + 4 * iblank) != len(data):
                continue
            blocks, pos = [], off
            for (a, b, c) in dims:
                n = a * b * c
                xyz = np.frombuffer(data, f"{order}f{prec}", 3 * n, pos).reshape(3, n).T
                pos += 3 * n * prec
                ib = None
                if iblank:
                    ib = np.frombuffer(data, order + "i4", n, pos)
                    pos += 4 * n
                blocks.append(((a, b, c), xyz.astype(np.float64), ib))
            layout = dict(order=order, marked=marked, multi=multi, prec=prec, iblank=iblank)
            return blocks, layout
    raise MeshFileError(f"{path}: not a PLOT3D grid file (no layout of big/little-endian, "
                        "single/multi-block, float32/64, iblank, record markers matches its "
                        f"{len(buf):,} bytes)")


def _bytes(path):
    size = regular_file(path, "PLOT3D file")
    with open(path, "rb") as f:
        return f.read(size)


def _read_q(path, dims, layout):
    buf = _bytes(path)
    order = layout["order"]
    data = _payload(buf, order) if layout["marked"] else buf
    if data is None:
        raise MeshFileError(f"{path}: q file has no valid Fortran records like its grid")
    h = _header(data, order, layout["multi"])
    if h is None or h[0] != dims:
        got = h[0] if h else "unreadable"
        raise MeshFileError(f"{path}: q file dimensions {got} do not match the grid's {dims}")
    pos, prec, out = h[1], layout["prec"], []
    for (a, b, c) in dims:
        n = a * b * c
        need = pos + (4 + 5 * n) * prec
        if need > len(data):
            raise MeshFileError(f"{path}: q file is truncated: {len(data):,} bytes, "
                                f"{need:,} needed for {dims}")
        free = np.frombuffer(data, f"{order}f{prec}", 4, pos).astype(np.float64)
        q = np.frombuffer(data, f"{order}f{prec}", 5 * n, pos + 4 * prec).reshape(5, n)
        out.append((free, q.astype(np.float64)))
        pos += (4 + 5 * n) * prec
    return out, len(data) - pos


def _hexes(dims, base):
    a, b, c = dims
    i, j, k = np.meshgrid(np.arange(a - 1), np.arange(b - 1), np.arange(c - 1), indexing="ij")
    i, j, k = (x.ravel(order="F") for x in (i, j, k))

    def p(di, dj, dk):
        return base + (i + di) + a * ((j + dj) + b * (k + dk))
    return np.stack([p(0, 0, 0), p(1, 0, 0), p(1, 1, 0), p(0, 1, 0),
                     p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1)], axis=1)


def _plausible_head(path):
    """True when the first bytes of ``path`` can start a PLOT3D grid of its
    size (a block count and dimensions that fit): read before the whole file."""
    size = regular_file(path, "PLOT3D file")
    with open(path, "rb") as f:
        head = f.read(64)
    for order in (">", "<"):
        for start in (0, 4):              # without / with a Fortran record marker
            for multi in (False, True):
                off = start + 4 * multi
                if len(head) < off + 12:
                    continue
                ints = np.frombuffer(head, order + "i4", 3, off).astype(np.int64)
                nb = int(np.frombuffer(head, order + "i4", 1, start)[0]) if multi else 1
                if nb < 1 or 12 * nb > size or (ints < 1).any():
                    continue
                if off + 12 * int(np.prod(ints)) <= size:
                    return True
    return False


def looks_like_plot3d(path):
    """True when ``path`` has a PLOT3D grid or q layout (the first bytes are
    checked before the file is read)."""
    try:
        if not _plausible_head(path):
            return False
        _read_grid(plot3d_pair(path)[0])
        return True
    except (MeshFileError, OSError, ValueError):
        return False


def read_plot3d(path, q_path=None):
    """Read a PLOT3D grid (given either file of the pair, see the module doc).

    Returns
    -------
    RawMesh of hexahedra (points (n, 3) float64 of all blocks); point data
    ``density`` (n,), ``momentum`` (n, 3), ``energy`` (n,) when a q file is
    found; ``meta["freestream"]`` the q header ``(mach, alpha, re, time)``
    per block.

    Raises
    ------
    MeshFileError, one line, naming the file whose layout does not fit.
    """
    grid, q = plot3d_pair(path)
    if q_path is not None:
        q = q_path
    blocks, layout = _read_grid(grid)
    dims = [d for d, _, _ in blocks]
    pts = np.concatenate([x for _, x, _ in blocks])
    cells, base, notes = [], 0, []
    for d, x, ib in blocks:
        if min(d) < 2:
            notes.append(f"block {d} is flat (a dimension of 1): no volume cells")
        else:
            h = _hexes(d, base)
            if ib is not None:
                keep = ~(ib == 0)[h - base].any(axis=1)
                if not keep.all():
                    notes.append(f"{int((~keep).sum())} cells blanked by iblank")
                h = h[keep]
            cells.append(h)
        base += len(x)
    conn = np.concatenate(cells) if cells else np.zeros((0, 8), np.int64)
    raw = RawMesh(points=pts, blocks=[CellBlock("hexahedron", conn,
                                                np.arange(len(conn), dtype=np.int64))],
                  reader="PLOT3D (tetsprite)", notes=notes)
    kind = (f"{'big' if layout['order'] == '>' else 'little'}-endian, "
            f"{'multi' if layout['multi'] else 'single'}-block, float{layout['prec'] * 8}"
            f"{', iblank' if layout['iblank'] else ''}"
            f"{', record markers' if layout['marked'] else ', no record markers'}")
    raw.meta.update(grid=grid, q=q, dims=dims, layout=kind)
    if q is None:
        raw.notes.append("no q file found next to the grid: no fields")
        return raw
    sol, extra = _read_q(q, dims, layout)
    qq = np.concatenate([s for _, s in sol], axis=1)
    raw.point_data = {"density": qq[0], "momentum": qq[1:4].T.copy(), "energy": qq[4]}
    raw.meta["freestream"] = [dict(zip(("mach", "alpha", "re", "time"), f.tolist()))
                              for f, _ in sol]
    if extra:
        raw.notes.append(f"{extra} bytes after the q data ignored ({os.path.basename(q)})")
    return raw
