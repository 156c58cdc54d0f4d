"""Sort-last volume rendering over MPI: P ranks, one exact image.

The mesh is cut into P pieces by a k-d tree whose planes clip the cells they
cross exactly (:mod:`tetsprite.sorter.partition`, :mod:`tetsprite.sorter.clip`),
so the pieces are disjoint, convex where the mesh is, and ordered for any view
by the planes alone.  Each rank sorts and renders its own piece into a
full-viewport premultiplied image; the images are composited front to back
(:mod:`~tetsprite.distributed.composite`) and gathered on rank 0::

    from mpi4py import MPI
    from tetsprite import distributed
    res = distributed.render(MPI.COMM_WORLD, "mesh.vtu", field="T", size=(512, 512))
    if MPI.COMM_WORLD.rank == 0:
        image = res.image            # (512, 512, 4) float32, premultiplied

or from the command line: ``mpiexec -n 4 tetsprite render mesh.vtu --distributed``.
This package is the only part of tetsprite that imports mpi4py (extra ``mpi``).
"""

from .faults import DistributedError, MPIUnavailableError, RankFailedError, mpi_comm_world
from .pipeline import DistributedResult, RankStats, render

__all__ = ["render", "DistributedResult", "RankStats", "DistributedError",
           "MPIUnavailableError", "RankFailedError", "mpi_comm_world"]
