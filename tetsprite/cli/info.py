"""``tetsprite info``: what a mesh file holds and what reading it repaired (no GL)."""

from .args import EMBEDDED, load_mesh

__all__ = ["add_parser", "run"]


def add_parser(sub):
    i = sub.add_parser("info", help="cells, points, fields, boundary, convexity of a mesh",
                       description="What a mesh file holds, what reading it repaired, and the "
                                   "mesh's boundary and convexity.")
    i.add_argument("mesh", help="mesh file (or 'seismic' for the embedded grid)")
    i.set_defaults(func=run)
    return i


def run(args):
    from ..sorter.info import describe_file, format_info, mesh_info
    if args.mesh in EMBEDDED:
        print("\n".join(format_info(args.mesh, mesh_info(load_mesh(args.mesh)))))
    else:
        print("\n".join(describe_file(args.mesh)))
    return 0
