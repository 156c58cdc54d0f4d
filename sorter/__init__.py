"""tetsprite's sorter: exact visibility order of tetrahedral meshes (no GL).

>>> from tetsprite import sorter
>>> mesh = sorter.seismic_grid(8)
>>> res = sorter.Sorter(sorter.Topology(mesh), backend="numpy").sort(view_dir=(1, 2, 3))
>>> sorter.check_order(sorter.Topology(mesh), res.order, view_dir=(1, 2, 3))
0

Usable with numpy alone; OpenCL (pyopencl, PoCL on a CPU) makes it fast.
This package never imports the renderer or OpenGL.
"""

if __name__ != "tetsprite.sorter":  # the folder is only ever loaded as part of tetsprite
    raise ImportError("this folder is the package tetsprite.sorter: import it as `tetsprite.sorter` "
                      "(in a source checkout, `make test` or `pip install -e .` installs it)")

from .check import check_order
from .errors import (
    DegenerateCellError, EmptyMeshError, FieldError, IndexRangeError, KernelBuildError,
    MeshError, MeshFileError, NoDeviceError, NonFiniteError, NonManifoldError, ShapeError,
)
from .io import read_mesh, read_mesh_report
from .mesh import TetMesh
from .samples import grid_tets, seismic_grid
from .sort import Sorter, SortResult, visibility_order
from .topology import Topology
from .view import Camera, LocalFrame, Orthographic, Perspective, PixelGrid, Projection

__all__ = [
    "TetMesh", "Topology", "PixelGrid", "Camera", "LocalFrame", "Projection", "Orthographic",
    "Perspective", "Sorter", "SortResult", "visibility_order", "check_order",
    "read_mesh", "read_mesh_report", "grid_tets", "seismic_grid",
    "MeshError", "ShapeError", "IndexRangeError", "NonFiniteError", "DegenerateCellError",
    "NonManifoldError", "EmptyMeshError", "FieldError", "MeshFileError", "NoDeviceError",
    "KernelBuildError",
]
