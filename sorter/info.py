"""Facts about a mesh for ``tetsprite info``: counts, fields, boundary, convexity."""

import numpy as np

from .topology import Topology

__all__ = ["mesh_info", "format_info"]


def mesh_info(mesh, topo=None):
    """A dict of facts about ``mesh`` (a TetMesh): cells, points, fields with
    ranges, bounding box, boundary faces, flipped/dropped cells, and from the
    boundary surface (a ``trimesh.Trimesh``) its components, whether it is
    convex and its volume against its convex hull's."""
    topo = topo or Topology(mesh)
    info = {
        "cells": mesh.n_cells, "points": mesh.n_points,
        "bounds": mesh.bounds.tolist(),
        "fields": {k: (float(v.min()), float(v.max())) for k, v in mesh.fields.items()},
        "interior_faces": topo.n_interior, "boundary_faces": len(topo.boundary),
        "flipped": mesh.n_flipped, "dropped_degenerate": mesh.n_dropped,
        "topology_bytes_per_tet": topo.nbytes / mesh.n_cells,
    }
    try:
        import trimesh
    except ImportError:
        info["convex"] = None
        return info
    surf = trimesh.Trimesh(mesh.local_points, topo.boundary_triangles(), process=False)
    surf.merge_vertices()
    info["components"] = int(surf.body_count)
    info["convex"] = bool(surf.is_convex)
    try:
        hull = surf.convex_hull.volume
        info["volume_over_hull"] = float(abs(surf.volume) / hull) if hull > 0 else None
    except Exception:  # a degenerate hull (flat mesh) has no volume ratio
        info["volume_over_hull"] = None
    return info


def format_info(path, info):
    """Human-readable lines of :func:`mesh_info`."""
    lo, hi = info["bounds"]
    out = [f"{path}",
           f"  cells            {info['cells']:,} tetrahedra",
           f"  points           {info['points']:,}",
           f"  bounding box     [{lo[0]:.6g}, {lo[1]:.6g}, {lo[2]:.6g}] .. "
           f"[{hi[0]:.6g}, {hi[1]:.6g}, {hi[2]:.6g}]",
           f"  faces            {info['interior_faces']:,} interior, "
           f"{info['boundary_faces']:,} boundary",
           f"  flipped cells    {info['flipped']:,} (re-oriented)",
           f"  degenerate cells {info['dropped_degenerate']:,} (dropped)"]
    if info.get("convex") is not None:
        ratio = info.get("volume_over_hull")
        r = f", volume / hull volume {ratio:.3f}" if ratio is not None else ""
        out.append(f"  boundary         {'convex' if info['convex'] else 'not convex'}, "
                   f"{info['components']} component(s){r}")
    if info["fields"]:
        for k, (a, b) in info["fields"].items():
            out.append(f"  field            {k}: point, range [{a:.6g}, {b:.6g}]")
    else:
        out.append("  fields           none")
    out.append(f"  topology         {info['topology_bytes_per_tet']:.1f} B/tet")
    return out
