"""read_mesh: mesh files through meshio, with clear errors."""

import os

import numpy as np

from .errors import MeshFileError
from .mesh import TetMesh

__all__ = ["read_mesh"]


def _formats(path):
    """meshio formats to try, in order (None: meshio's choice by extension)."""
    if path.lower().endswith(".inp"):
        # .inp is Abaqus for meshio, and also AVS UCD (SPX): try both
        return [None, "avsucd"]
    return [None]


def read_mesh(path, field=None, drop_degenerate=False):
    """Read the tetrahedral cells of a mesh file (any format meshio reads).

    Parameters
    ----------
    path : str or PathLike
    field : str, optional; keep only this point field (default: every
        scalar point field, and the magnitude of each vector field as
        ``"<name>_magnitude"``)
    drop_degenerate : bool, passed to :class:`TetMesh`

    Returns
    -------
    TetMesh

    Raises
    ------
    MeshFileError
        The file is missing or unreadable, or holds no tetrahedra (the
        message names the file and the cell types it does hold).
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MeshFileError(f"{path}: no such file")
    try:
        import meshio
    except ImportError:
        raise MeshFileError("reading mesh files needs meshio: `pip install meshio`") from None
    m, errors = None, []
    for fmt in _formats(path):
        try:
            got = meshio.read(path, file_format=fmt)
        except (Exception, SystemExit) as exc:  # meshio raises many kinds (and exits on some)
            errors.append(f"{fmt or 'by extension'}: {type(exc).__name__}: {exc}")
            continue
        m = got
        if any(len(c.data) for c in got.cells):
            break
    if m is None:
        raise MeshFileError(f"{path}: cannot read it ({'; '.join(errors)})")
    blocks = [c.data for c in m.cells if c.type == "tetra"]
    if not blocks:
        kinds = ", ".join(f"{len(c.data)} {c.type}" for c in m.cells) or "no cells"
        raise MeshFileError(f"{path}: holds no tetrahedra ({kinds})")
    tets = np.concatenate(blocks).astype(np.int64)
    fields = {}
    for name, values in m.point_data.items():
        v = np.asarray(values, dtype=np.float64)
        if v.ndim == 2 and v.shape[1] == 1:
            v = v[:, 0]
        if v.ndim == 1:
            fields[name] = v
        elif v.ndim == 2:
            fields[f"{name}_magnitude"] = np.linalg.norm(v, axis=1)
    if field is not None:
        if field not in fields:
            have = ", ".join(sorted(fields)) or "none"
            raise MeshFileError(f"{path}: no point field {field!r} (point fields: {have})")
        fields = {field: fields[field]}
    try:
        return TetMesh(m.points[:, :3] if m.points.shape[1] >= 3 else m.points, tets,
                       fields=fields, drop_degenerate=drop_degenerate)
    except Exception as exc:
        raise type(exc)(f"{path}: {exc}") from None
