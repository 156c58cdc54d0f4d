"""``tetsprite render ... --distributed``: the render command on every MPI rank.

Started by ``mpiexec -n P tetsprite render MESH ... --distributed -o out.png``
(or ``out.npy``: the float32 premultiplied ``(h, w, 4)`` image).  Rank 0
reads the mesh and the options that depend on it (field, transfer function,
camera), every rank prints one line ``rank R/P: C cells, ...`` to stderr, and
rank 0 writes the output.  An error on any rank is every rank's error: all
exit with status 1 and that rank's message.
"""

import sys
import time

from ..cli.args import load_mesh, size
from .faults import agree, mpi_comm_world

__all__ = ["run_distributed"]


def _scene(args):
    """Rank 0: (mesh, field values, transfer function, camera) for ``args``."""
    from ..cli.render import camera_of, transfer_function
    mesh = load_mesh(args.mesh)
    name = args.field or (sorted(mesh.fields)[0] if mesh.fields else None)
    if name is None:
        raise ValueError(f"{args.mesh} has no point field to render")
    values = mesh.field(name)
    return mesh, values, transfer_function(args.tf, values, mesh), camera_of(args, mesh)


def _write(image, path, background):
    from ..output import write_npy
    from ..renderer.image import save_png
    if str(path).endswith(".npy"):
        write_npy(path, image.astype("float32"))
    else:
        save_png(image, path, background=background)


def run_distributed(args) -> int:
    """Run ``args`` (the render command's options) on every rank of MPI_COMM_WORLD."""
    from ..cli.render import renderer_options
    from .pipeline import render
    if args.orbit:
        raise ValueError("--orbit is not supported with --distributed; render one view per run")
    comm = mpi_comm_world()
    w, h = size(args.size)
    t0 = time.perf_counter()
    prep = agree(comm, "read", lambda: _scene(args) if comm.rank == 0 else None)
    t_read = time.perf_counter() - t0
    mesh, values, tf, cam = prep if comm.rank == 0 else (None,) * 4
    res = render(comm, mesh, values, tf, cam, (w, h), backend=args.backend,
                 renderer_options=renderer_options(args) or None)
    key = "read" if comm.rank == 0 else "wait"
    res.stats.timings[key] = res.stats.timings.get(key, 0.0) + t_read
    sys.stderr.write(res.stats.line() + "\n")     # one write: lines of ranks never interleave
    sys.stderr.flush()
    agree(comm, "write", lambda: _write(res.image, args.output, args.background)
          if comm.rank == 0 else None)
    if comm.rank == 0:
        print(f"{res.n_cells_input:,} tets on {comm.size} ranks ({res.n_cut:,} cut by the "
              f"k-d planes), {w}x{h} -> {args.output}; {res.method}, "
              f"{res.bytes_per_pixel:.1f} B/pixel exchanged")
    return 0
