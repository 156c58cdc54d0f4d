"""Checks of VTK files before VTK reads them.

VTK's readers trust the sizes a file declares: a count of 10^12 points ends
in ``std::bad_alloc``, a shifted block of appended data in a segfault.  These
checks refuse, with a one-line MeshFileError, files whose declared counts
cannot fit in their size, and (XML) files whose appended blocks overlap or
run past the end of the appended section; parallel files (``.pvtu``) have
each piece checked.  They are cheap and partial: the reader itself still
runs isolated (:mod:`sorter.readers.isolate`).
"""

import base64
import binascii
import os
import re

import numpy as np

from ..errors import MeshFileError
from . import regular_file

__all__ = ["check_vtk_xml", "check_vtk_legacy"]

# compressed XML data may hold this many values per byte of file, at most
_RATIO = 64
_LEGACY = re.compile(rb"(?m)^[ \t]*(POINTS|CELLS|CELL_TYPES|POINT_DATA|CELL_DATA|POLYGONS|"
                     rb"VERTICES|LINES|TRIANGLE_STRIPS|DIMENSIONS|OFFSETS|CONNECTIVITY)"
                     rb"[ \t]+(-?\d+)(?:[ \t]+(-?\d+))?(?:[ \t]+(-?\d+))?")


def check_vtk_legacy(path):
    """Refuse legacy VTK files whose declared counts exceed what their size holds."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        buf = f.read()
    for m in _LEGACY.finditer(buf):
        key = m.group(1).decode()
        nums = [int(g) for g in m.groups()[1:] if g is not None]
        if key in ("OFFSETS", "CONNECTIVITY"):
            continue
        if any(n < 0 for n in nums):
            raise MeshFileError(f"{path}: {key} declares a negative count {nums}")
        if key == "DIMENSIONS":
            need = int(np.prod(nums, dtype=object))
            limit = 8 * size + 1_000_000
        else:
            need = max(nums) if key in ("CELLS", "POLYGONS", "VERTICES", "LINES",
                                        "TRIANGLE_STRIPS") else nums[0]
            need = 3 * need if key == "POINTS" else need
            limit = size
        if need > limit:
            raise MeshFileError(f"{path}: {key} declares {nums[0]:,} entries, more than "
                                f"its {size:,} bytes can hold")

_ATTR = re.compile(rb'(\w+)\s*=\s*"([^"]*)"')


def _attrs(tag):
    return {k.decode(): v.decode(errors="replace") for k, v in _ATTR.findall(tag)}


def _decoder(encoding, data):
    """A function (pos, nbytes) -> bytes of the appended section, or None past its end."""
    if encoding == "raw":
        def raw(pos, n):
            return data[pos:pos + n] if 0 <= pos and pos + n <= len(data) else None
        return raw

    def b64(pos, n):
        k = 4 * ((n + 2) // 3)
        chunk = data[pos:pos + k]
        if pos < 0 or len(chunk) < k:
            return None
        try:
            return base64.b64decode(chunk, validate=False)[:n]
        except (binascii.Error, ValueError):
            return None
    return b64


def _block_end(read, pos, hsize, htype, compressed, encoding):
    """End position (in the encoded section) of the block at ``pos``, or None."""
    if not compressed:
        h = read(pos, hsize)
        if h is None or len(h) < hsize:
            return None
        size = int(np.frombuffer(h, htype)[0])
        if encoding == "raw":
            return pos + hsize + size
        return pos + 4 * ((hsize + size + 2) // 3)
    h = read(pos, 3 * hsize)
    if h is None or len(h) < 3 * hsize:
        return None
    nb = int(np.frombuffer(h, htype, 1)[0])
    if nb > 1 << 32:
        return None
    full = read(pos, (3 + nb) * hsize)
    if full is None or len(full) < (3 + nb) * hsize:
        return None
    sizes = np.frombuffer(full, htype, nb, 3 * hsize).astype(np.float64)
    head, body = (3 + nb) * hsize, float(sizes.sum())
    if encoding == "raw":
        return pos + head + body
    return pos + 4 * ((head + 2) // 3) + 4 * ((body + 2) // 3)


_MAX_COMPONENTS = 100_000


def _count(path, attrs, key, size, default="0"):
    try:
        n = int(attrs.get(key, default))
    except ValueError:
        raise MeshFileError(f"{path}: {key}={attrs[key]!r} is not a count") from None
    if n < 0 or n > _RATIO * size + 1_000_000:
        raise MeshFileError(f"{path}: {key}={n:,} is more than its {size:,} bytes can hold")
    return n


def check_vtk_xml(path, _depth=0):
    """Refuse VTK XML files whose appended blocks do not fit (see module doc).

    Raises
    ------
    MeshFileError, one line, naming the array whose block does not fit.
    """
    with open(path, "rb") as f:
        buf = f.read()
    head = re.search(rb"<VTKFile[^>]*>", buf[:4096])
    if head is None:
        raise MeshFileError(f"{path}: not a VTK XML file (no <VTKFile> element)")
    top = _attrs(head.group(0))
    most = 0
    for piece in re.finditer(rb"<Piece[^>]*>", buf):
        a = _attrs(piece.group(0))
        for key in ("NumberOfPoints", "NumberOfCells", "NumberOfPolys", "NumberOfVerts"):
            n = _count(path, a, key, len(buf))
            most = max(most, n)
    for tag in re.finditer(rb"<P?DataArray[^>]*>", buf):
        a = _attrs(tag.group(0))
        comps = _count(path, a, "NumberOfComponents", len(buf), default="1")
        tuples = _count(path, a, "NumberOfTuples", len(buf))
        if comps > _MAX_COMPONENTS or comps * max(tuples, most) > _RATIO * len(buf) + 1_000_000:
            raise MeshFileError(f"{path}: DataArray {a.get('Name', '?')!r} declares "
                                f"{comps:,} components of {max(tuples, most):,} values, more "
                                f"than its {len(buf):,} bytes can hold")
    for piece in re.finditer(rb"<Piece[^>]*Source\s*=\s*\"([^\"]+)\"", buf):
        if _depth:
            break
        src = os.path.join(os.path.dirname(path), piece.group(1).decode(errors="replace"))
        if not os.path.exists(src) and not os.path.islink(src):
            raise MeshFileError(f"{path}: piece file {src} is missing")
        regular_file(src, "VTK piece file")
        check_vtk_xml(src, _depth + 1)
    app = re.search(rb"<AppendedData[^>]*>", buf)
    if app is None:
        return
    encoding = _attrs(app.group(0)).get("encoding", "raw")
    start = buf.find(b"_", app.end())
    end = buf.rfind(b"</AppendedData>")
    if start < 0 or end < start:
        raise MeshFileError(f"{path}: appended data is cut off (no </AppendedData>)")
    data = buf[start + 1:end]
    if encoding != "raw":
        data = data.rstrip()
    order = "<" if top.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
    hsize = 8 if top.get("header_type", "UInt32") == "UInt64" else 4
    htype = f"{order}u{hsize}"
    compressed = bool(top.get("compressor"))
    read = _decoder(encoding, data)
    blocks = []
    for tag in re.finditer(rb"<DataArray[^>]*>", buf[:app.start()]):
        a = _attrs(tag.group(0))
        if a.get("format") != "appended" or "offset" not in a:
            continue
        try:
            off = int(a["offset"])
        except ValueError:
            raise MeshFileError(f"{path}: DataArray {a.get('Name', '?')!r} has offset "
                                f"{a['offset']!r}") from None
        blocks.append((off, a.get("Name", "?")))
    blocks.sort()
    for i, (off, name) in enumerate(blocks):
        stop = _block_end(read, off, hsize, htype, compressed, encoding)
        limit = blocks[i + 1][0] if i + 1 < len(blocks) and blocks[i + 1][0] > off else len(data)
        if stop is None or stop > limit:
            past = "the next block" if limit < len(data) else "the end of the data"
            raise MeshFileError(f"{path}: the appended data block of array {name!r} (offset "
                                f"{off}) runs past {past}")
