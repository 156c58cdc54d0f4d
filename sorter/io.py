"""read_mesh: mesh files of any common format -> TetMesh, with a report.

Readers are tried in turn until one returns volume cells:

=================================  ==================================================
VTK legacy ``.vtk``                meshio, then the ``vtk`` wheel
VTK XML ``.vtu``                   meshio, then ``vtk`` (appended raw data)
``.pvtu .vtm .vts .vtr .vti``      ``vtk``
Exodus II ``.e .ex2 .exo .gen``    meshio, then netCDF4 (our reader); ``vtk`` without it
Gmsh ``.msh``, MEDIT ``.mesh``     meshio
``.inp``                           meshio's Abaqus, then its AVS UCD reader
PLOT3D (``*xyz*.bin``, ``.x``...)  our reader (:mod:`sorter.readers.plot3d`)
KVSML ``.kvsml``, HAVS ``.off``    our readers (:mod:`sorter.readers.small_formats`)
anything else                      meshio by extension, then PLOT3D if it fits
=================================  ==================================================

A reader that silently drops cells (meshio skips VTK voxels) does not win
over one that reads them.  ``vtk`` and netCDF4 are optional
(``pip install tetsprite[io]``).  Every failure is a one-line
:class:`~sorter.errors.MeshFileError` naming the file and each reader's reason.
Cells are then split into tetrahedra and repaired (:mod:`sorter.readers.build`).
"""

import os
import time

from .errors import MeshError, MeshFileError
from .memory import check_memory, gib
from .readers import one_line, regular_file
from .cells import is_volume_kind
from .readers.build import build_mesh
from .readers.exodus import check_exodus, read_exodus
from .readers.meshio_reader import read_meshio
from .readers.plot3d import looks_like_plot3d, read_plot3d
from .readers.small_formats import looks_like_havs, read_havs, read_kvsml
from .readers.vtk_checks import check_vtk_legacy, check_vtk_xml
from .readers.vtk_reader import EXODUS_EXTS, read_vtk

__all__ = ["read_mesh", "read_mesh_report", "read_raw"]

#: Bytes of memory per byte of file a reader may hold (the bytes and the arrays).
READ_FACTOR = 2

_PLOT3D_EXTS = (".bin", ".xyz", ".x", ".q", ".g", ".grd", ".p3d")
_VTK_XML_ONLY = (".pvtu", ".vtm", ".vtmb", ".vts", ".vtr", ".vti", ".pvts", ".pvtr", ".pvti")


def _magic(path):
    with open(path, "rb") as f:
        return f.read(64)


def _chain(path):
    """[(label, callable)] readers to try, in order."""
    ext = os.path.splitext(path)[1].lower()
    head = _magic(path)
    netcdf = head[:3] == b"CDF" or head[:4] == b"\x89HDF"
    if ext in EXODUS_EXTS or netcdf:
        check_exodus(path)
        return [("meshio", lambda: read_meshio(path, "exodus")),
                ("netCDF4", lambda: read_exodus(path)),
                ("vtk", lambda: _vtk_exodus_without_netcdf(path))]
    if ext == ".vtk" or head.startswith(b"# vtk DataFile"):
        check_vtk_legacy(path)
        return [("meshio", lambda: read_meshio(path, "vtk")),
                ("vtk", lambda: read_vtk(path, "legacy"))]
    if ext == ".vtu":
        check_vtk_xml(path)
        return [("meshio", lambda: read_meshio(path, "vtu")),
                ("vtk", lambda: read_vtk(path, "xml"))]
    if ext in _VTK_XML_ONLY:
        return [("vtk", lambda: read_vtk(path, "xml"))]
    if ext == ".inp":
        return [("meshio", lambda: read_meshio(path)),
                ("meshio", lambda: read_meshio(path, "avsucd"))]
    if ext in _PLOT3D_EXTS:
        return [("PLOT3D", lambda: read_plot3d(path))]
    if ext == ".kvsml":
        return [("KVSML", lambda: read_kvsml(path))]
    if ext == ".off" and looks_like_havs(path):
        return [("HAVS", lambda: read_havs(path))]
    return [("meshio", lambda: read_meshio(path)),
            ("PLOT3D", lambda: _plot3d_if_it_fits(path))]


def _vtk_exodus_without_netcdf(path):
    """VTK's Exodus reader, only where netCDF4 is missing: VTK can crash on a
    damaged file that netCDF4 has already refused."""
    try:
        import netCDF4  # noqa: F401
    except ImportError:
        return read_vtk(path, "exodus")
    raise MeshFileError(f"{path}: not tried (netCDF4 refused the file)")


def _plot3d_if_it_fits(path):
    if not looks_like_plot3d(path):
        raise MeshFileError(f"{path}: not a PLOT3D file either")
    return read_plot3d(path)


def _has_volume(raw):
    return any(b.count and is_volume_kind(b.kind) for b in raw.blocks)


def read_raw(path):
    """The file's content as read, before any conversion.

    Returns
    -------
    (RawMesh, list of str): the result, and the reasons of readers that
    failed or were passed over before it.

    Raises
    ------
    MeshFileError, one line: no such file, not a regular file (a device, a
    named pipe: never read), or no reader could read it.
    """
    path = os.fspath(path)
    size = regular_file(path)
    # the checks and readers hold the file's bytes and the arrays made from them
    check_memory(READ_FACTOR * size, f"reading {path} ({gib(size)})",
                 "use a machine with more memory")
    try:
        chain = _chain(path)  # also runs the checks that guard the C++ readers
    except MeshError as exc:
        why = one_line(str(exc).replace(f"{path}: ", ""), 240)
        raise MeshFileError(f"{path}: cannot read it ({why})") from None
    except OSError as exc:
        raise MeshFileError(f"{path}: cannot open it: {one_line(exc, 120)}") from None
    except Exception as exc:  # a check tripped over damage it does not name
        raise MeshFileError(f"{path}: damaged: {type(exc).__name__}: "
                            f"{one_line(exc, 120)}") from None
    results, reasons = [], []
    for label, read in chain:
        try:
            raw = read()
        except MemoryError:
            reasons.append(f"{label}: it declares more data than fits in memory")
            continue
        except (Exception, SystemExit) as exc:  # third-party readers raise anything
            msg = str(exc) if isinstance(exc, MeshError) else f"{type(exc).__name__}: {exc}"
            reasons.append(f"{label}: " + one_line(msg.replace(f"{path}: ", ""), 200))
            continue
        dropped = raw.meta.get("dropped_by_reader")
        if _has_volume(raw) and not dropped:
            return raw, reasons
        results.append(raw)
        if dropped:
            reasons.append(f"{label}: {dropped}")
    with_volume = [r for r in results if _has_volume(r)]
    if with_volume:
        return with_volume[0], reasons
    if results:
        return results[0], reasons
    raise MeshFileError(f"{path}: cannot read it ({'; '.join(reasons)})")


def read_mesh_report(path, field=None, drop_degenerate=False, *, merge_tol=1e-10,
                     non_manifold="split", quadratic="linear"):
    """Read a mesh file into a :class:`TetMesh` and say what was done to it.

    Parameters: as :func:`read_mesh`.

    Returns
    -------
    mesh : TetMesh
    report : dict with (among others) ``reader``, ``seconds``,
        ``points_in_file``, ``cells_in_file`` {type: count},
        ``fields_in_file`` [{name, association, components, range}],
        ``ignored_cells``, ``unsupported_cells``, ``linearised``, ``split``
        {type: [cells, tets]}, ``unused_points``, ``merged_points``,
        ``collapsed_cells``, ``collapsed_tets_dropped``, ``inverted_cells``,
        ``flipped_tets``, ``degenerate_dropped``, ``non_manifold`` (None or
        {faces, cells, handling, detached_cells}), ``shared_collapsed_faces``,
        ``forced_diagonals``, ``steiner_points``, ``tets``, ``points``,
        ``fields``, ``notes`` [str], ``passed_over`` [str], and two arrays:
        ``point_map`` (n_file,) int64, the mesh point of each file point (-1:
        unused), ``file_cell`` (m,) int64, the file cell of each tetrahedron.
    """
    t0 = time.perf_counter()
    path = os.fspath(path)
    raw, reasons = read_raw(path)
    try:
        mesh, rep = build_mesh(raw, path, field=field, drop_degenerate=drop_degenerate,
                               merge_tol=merge_tol, non_manifold=non_manifold,
                               quadratic=quadratic)
    except MemoryError:
        raise MeshFileError(f"{path}: its cells need more memory than there is") from None
    rep["passed_over"] = reasons
    rep["seconds"] = time.perf_counter() - t0
    return mesh, rep


def read_mesh(path, field=None, drop_degenerate=False, *, merge_tol=1e-10,
              non_manifold="split", quadratic="linear"):
    """Read the volume cells of a mesh file as tetrahedra.

    Tetrahedra are kept; hexahedra, voxels, wedges, pyramids and
    pentagonal/hexagonal prisms are split conformingly (smallest-vertex
    diagonals, :mod:`sorter.cells`); higher-order cells are linearised.

    Parameters
    ----------
    path : str or PathLike
    field : str, optional; keep only this field: a name of the mesh's
        fields (``"V_magnitude"``) or of a file array (``"V"`` keeps all of
        its fields).  Default: every field — point arrays, cell arrays
        averaged to the points, and for vectors ``<name>_magnitude`` and
        ``<name>_x, _y, _z``.
    drop_degenerate : bool; drop zero-volume tetrahedra instead of raising
        :class:`DegenerateCellError` (tetrahedra of collapsed non-tetrahedral
        cells that repeat a vertex are always dropped, and counted)
    merge_tol : float or None; merge points closer than this times the
        bounding-box diagonal (None or 0: keep duplicates)
    non_manifold : ``"split"`` (default: cells beyond two at a face shared by
        three or more get their own points) or ``"error"``
        (:class:`NonManifoldError`)
    quadratic : ``"linear"`` (default) or ``"subdivide"`` (``tetra10`` into 8)

    Returns
    -------
    TetMesh (see :func:`read_mesh_report` for what was done to it)

    Raises
    ------
    MeshFileError
        The file is missing or unreadable, or holds no volume cells (the
        message names the file and the cell types it does hold).
    DegenerateCellError, NonFiniteError, IndexRangeError, NonManifoldError, ...
        as :class:`TetMesh`, with the file named.
    """
    return read_mesh_report(path, field, drop_degenerate, merge_tol=merge_tol,
                            non_manifold=non_manifold, quadratic=quadratic)[0]
