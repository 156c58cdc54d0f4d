"""The root of tetsprite's exceptions.

Every error tetsprite raises on purpose derives from :class:`TetspriteError`,
so ``except tetsprite.TetspriteError`` catches bad meshes and files
(:class:`~tetsprite.sorter.errors.MeshError`, also a ``ValueError``), missing
OpenCL devices and kernel build failures
(:class:`~tetsprite.sorter.errors.NoDeviceError`,
:class:`~tetsprite.sorter.errors.KernelBuildError`) and the OpenGL side
(:class:`~tetsprite.renderer.context.GLUnavailableError`,
:class:`~tetsprite.renderer.context.GLError`), and nothing else.
"""

__all__ = ["TetspriteError", "UsageError"]


class TetspriteError(Exception):
    """Base class of every exception tetsprite raises on purpose."""


class UsageError(TetspriteError, ValueError):
    """The request itself is wrong (conflicting options, an output that is an
    input): the command line exits with status 2, as for argparse's usage errors."""
