"""tetsprite's sorter: exact visibility order of tetrahedral meshes.

>>> import sorter
>>> mesh = sorter.seismic_grid(8)
>>> res = sorter.Sorter(sorter.Topology(mesh), backend="numpy").sort(view_dir=(1, 2, 3))
>>> sorter.check_order(sorter.Topology(mesh), res.order, view_dir=(1, 2, 3))
0
"""

from .check import check_order
from .errors import (
    DegenerateCellError, EmptyMeshError, FieldError, IndexRangeError, KernelBuildError,
    MeshError, MeshFileError, NoDeviceError, NonFiniteError, NonManifoldError, ShapeError,
)
from .io import read_mesh, read_mesh_report
from .mesh import TetMesh
from .pixels import PixelGrid
from .samples import grid_tets, seismic_grid
from .sort import Sorter, SortResult, visibility_order
from .topology import Topology

__all__ = [
    "TetMesh", "Topology", "PixelGrid", "Sorter", "SortResult", "visibility_order", "check_order",
    "read_mesh", "read_mesh_report", "grid_tets", "seismic_grid",
    "MeshError", "ShapeError", "IndexRangeError", "NonFiniteError", "DegenerateCellError",
    "NonManifoldError", "EmptyMeshError", "FieldError", "MeshFileError", "NoDeviceError",
    "KernelBuildError",
]
