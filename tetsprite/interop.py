"""Other libraries' mesh objects -> TetMesh (no GL).

:func:`as_mesh` takes what users of other tools already hold:

==============================  ===================================================
a path (str or PathLike)        :func:`read` (a time series gives its first step)
:class:`TetMesh`                itself
``meshio.Mesh``                 its cells, split into tetrahedra
a PyVista data set              ``UnstructuredGrid``, ``ImageData``,
                                ``StructuredGrid``, ``RectilinearGrid``,
                                ``MultiBlock``, ... (through VTK)
a VTK ``vtkDataSet``            the same (``vtkAppendFilter`` first)
:class:`TimeSeries`             its first step
==============================  ===================================================

Objects are recognised by the module their class comes from, so neither
PyVista nor VTK is imported unless the object is one of theirs.
Non-tetrahedral cells (hexahedra, voxels, wedges, pyramids, prisms) go
through the conforming splits of :mod:`tetsprite.sorter.cells`; cell data are
averaged to the points and vectors expanded, as for files
(:mod:`tetsprite.sorter.readers.build`).
"""

import os

__all__ = ["as_mesh", "read", "kind_of"]

#: The install hint for PyVista / VTK conversions.
VTK_HINT = "pip install tetsprite[io]"


def _modules(obj):
    return [c.__module__ or "" for c in type(obj).__mro__]


def kind_of(obj):
    """What ``obj`` is, without importing anything: ``"path"``, ``"tetmesh"``,
    ``"series"``, ``"meshio"``, ``"pyvista"``, ``"vtk"`` or None."""
    from .sorter.mesh import TetMesh
    from .sorter.series import TimeSeries
    if isinstance(obj, (str, os.PathLike)):
        return "path"
    if isinstance(obj, TetMesh):
        return "tetmesh"
    if isinstance(obj, TimeSeries):
        return "series"
    mods = _modules(obj)
    if any(m == "meshio" or m.startswith("meshio.") for m in mods):
        return "meshio"
    if any(m.startswith("pyvista") for m in mods):
        return "pyvista"
    if any(m.startswith(("vtkmodules", "vtk.")) or m == "vtk" for m in mods):
        return "vtk"
    return None


def read(path):
    """Read a mesh file (-> TetMesh) or a time series (-> TimeSeries).

    A time series is a ``.pvd`` or XDMF file, an Exodus II file with more
    than one time step, a glob pattern (``"run/step_*.vtu"``) or a list of
    files; anything else is read by :func:`tetsprite.sorter.read_mesh`
    (degenerate cells dropped).
    """
    from .sorter.io import read_mesh
    from .sorter.series import is_series, read_series
    if is_series(path):
        return read_series(path)
    return read_mesh(path, drop_degenerate=True)


def as_mesh(data, step=0):
    """``data`` (see the module's table) -> TetMesh.

    step : int, the step to take from a time series.

    Raises TypeError for anything else (naming what is accepted), and
    MeshFileError (naming the extra to install) when a conversion needs VTK
    and it is missing.
    """
    from .sorter.readers.build import build_mesh
    kind = kind_of(data)
    if kind == "path":
        data = read(data)
        kind = kind_of(data)
    if kind == "tetmesh":
        return data
    if kind == "series":
        return data.mesh(step)
    if kind == "meshio":
        from .sorter.readers.meshio_reader import meshio_to_raw
        where = "meshio.Mesh"
        return build_mesh(meshio_to_raw(data, where), where, drop_degenerate=True)[0]
    if kind in ("pyvista", "vtk"):
        from .sorter.readers.vtk_reader import dataset_to_raw
        where = f"{type(data).__name__} ({'PyVista' if kind == 'pyvista' else 'VTK'})"
        if not callable(getattr(data, "IsA", None)):
            raise TypeError(f"{where} is not a VTK data object; install the vtk wheel: "
                            f"`{VTK_HINT}`")
        if not (data.IsA("vtkDataSet") or data.IsA("vtkCompositeDataSet")):
            raise TypeError(f"{where} holds no cells tetsprite can render: pass a data set "
                            "(UnstructuredGrid, ImageData, StructuredGrid, ...)")
        return build_mesh(dataset_to_raw(data, where), where, drop_degenerate=True)[0]
    raise TypeError(
        f"cannot render a {type(data).__module__}.{type(data).__name__}: pass a file path, "
        "a TetMesh, a meshio.Mesh, a PyVista data set or a VTK vtkDataSet")
