"""Named exceptions of the sorter.

Every failure a user can provoke with bad input raises a subclass of
:class:`MeshError` (a :class:`ValueError` and a
:class:`~tetsprite.TetspriteError`) whose message says what is wrong and
where (which cell, which face, which file) and how to fix it.
"""

from ..errors import TetspriteError


class MeshError(TetspriteError, ValueError):
    """Base class for invalid meshes and unreadable mesh files."""


class ShapeError(MeshError):
    """An array has the wrong shape or dtype."""


class IndexRangeError(MeshError):
    """A cell refers to a vertex index that is negative or out of range."""


class NonFiniteError(MeshError):
    """A coordinate (or field value) is NaN or infinite."""


class DegenerateCellError(MeshError):
    """A cell repeats a vertex or has zero volume."""


class NonManifoldError(MeshError):
    """A face is shared by three or more cells."""


class EmptyMeshError(MeshError):
    """The mesh has no points or no cells."""


class FieldError(MeshError):
    """A field is missing or does not have one value per point."""


class MeshFileError(MeshError):
    """A mesh file cannot be read, or holds no tetrahedral cells."""


class NoDeviceError(TetspriteError, RuntimeError):
    """``backend="opencl"`` was asked for but no OpenCL device is available."""


class KernelBuildError(TetspriteError, RuntimeError):
    """An OpenCL program failed to build (the message says which file and options)."""
