"""Facts about a mesh for ``tetsprite info``: counts, fields, boundary, convexity,
and (from :func:`sorter.io.read_mesh_report`) what the file held and what
reading it repaired."""

import numpy as np

from .mesh import signed_volumes
from .topology import Topology

__all__ = ["mesh_info", "format_info", "describe_file", "count_coincident"]


def count_coincident(points):
    """Points that repeat an earlier point's exact coordinates.

    points : (n, 3) float64 -> int
    """
    p = np.asarray(points)
    if len(p) < 2:
        return 0
    order = np.lexsort((p[:, 2], p[:, 1], p[:, 0]))
    q = p[order]
    return int((q[1:] == q[:-1]).all(axis=1).sum())


def mesh_info(mesh, topo=None):
    """A dict of facts about ``mesh`` (a TetMesh): cells, points, fields with
    ranges, bounding box, boundary faces, flipped/dropped cells, coincident
    points, and from the boundary surface (a ``trimesh.Trimesh``) its
    components, whether it is convex and its volume against its convex hull's."""
    topo = topo or Topology(mesh)
    info = {
        "cells": mesh.n_cells, "points": mesh.n_points,
        "bounds": mesh.bounds.tolist(),
        "fields": {k: mesh.field_range(k) for k in mesh.fields},
        "missing_values": {k: mesh.n_missing(k) for k in mesh.fields if mesh.n_missing(k)},
        "volume": float(np.abs(signed_volumes(mesh.local_points, mesh.tets)).sum() / 6.0),
        "interior_faces": topo.n_interior, "boundary_faces": len(topo.boundary),
        "flipped": mesh.n_flipped, "dropped_degenerate": mesh.n_dropped,
        "duplicate_points": count_coincident(mesh.points),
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


def _counts(d):
    return ", ".join(f"{c:,} {k}" for k, c in d.items()) or "none"


def _report_lines(rep):
    """Lines about the file and the repairs, from a read_mesh_report dict."""
    out = [f"  read by          {rep['reader']} in {rep.get('seconds', 0):.2f} s"]
    for why in rep.get("passed_over", []):
        out.append(f"  passed over      {why}")
    out.append(f"  file cells       {_counts(rep['cells_in_file'])}")
    out.append(f"  file points      {rep['points_in_file']:,}")
    for f in rep.get("fields_in_file", []):
        lo, hi = f["range"]
        rng = f"range [{lo:.6g}, {hi:.6g}]" if lo is not None else "no finite values"
        of = " of the magnitude" if f["range_of"] == "magnitude" else ""
        comp = "1 component" if f["components"] == 1 else f"{f['components']} components"
        out.append(f"  field            {f['name']}: {f['association']}, {comp}, {rng}{of}")
    if not rep.get("fields_in_file"):
        out.append("  fields           none in the file")
    for kind, (cells, tets) in rep.get("split", {}).items():
        out.append(f"  split            {cells:,} {kind} -> {tets:,} tetrahedra "
                   "(smallest-vertex diagonals)")
    if rep.get("linearised"):
        out.append(f"  linearised       {_counts(rep['linearised'])} (corner vertices)")
    if rep.get("subdivided"):
        out.append(f"  subdivided       {_counts(rep['subdivided'])} (8 tetrahedra each)")
    if rep.get("ignored_cells"):
        out.append(f"  ignored          {_counts(rep['ignored_cells'])} (not volume cells)")
    if rep.get("unsupported_cells"):
        out.append(f"  unsupported      {_counts(rep['unsupported_cells'])} (left out)")
    out.append(f"  duplicate points {rep['merged_points']:,} merged")
    if rep.get("unused_points"):
        out.append(f"  unused points    {rep['unused_points']:,} left out")
    out.append(f"  inverted cells   {rep['inverted_cells']:,} in the file")
    if rep.get("collapsed_cells"):
        out.append(f"  collapsed cells  {rep['collapsed_cells']:,} repeat a vertex "
                   f"({rep['collapsed_tets_dropped']:,} tetrahedra left out, "
                   f"{rep['cells_without_volume']:,} cells with none left)")
    nm = rep.get("non_manifold")
    if nm:
        out.append(f"  non-manifold     {len(nm['faces'])} faces shared by 3+ cells; file cells "
                   f"{nm['detached_cells']} split off ({nm['duplicated_points']} points copied)")
    else:
        out.append("  non-manifold     none")
    for n in rep.get("notes", []):
        out.append(f"  note             {n}")
    return out


def format_info(path, info, report=None):
    """Human-readable lines of :func:`mesh_info` (and of a read report)."""
    lo, hi = info["bounds"]
    out = [f"{path}"]
    if report is not None:
        out += _report_lines(report)
    out += [f"  cells            {info['cells']:,} tetrahedra",
            f"  points           {info['points']:,}",
            f"  volume           {info['volume']:.6g} (sum of the tetrahedra)",
            f"  bounding box     [{lo[0]:.6g}, {lo[1]:.6g}, {lo[2]:.6g}] .. "
            f"[{hi[0]:.6g}, {hi[1]:.6g}, {hi[2]:.6g}]",
            f"  faces            {info['interior_faces']:,} interior, "
            f"{info['boundary_faces']:,} boundary",
            f"  flipped cells    {info['flipped']:,} (re-oriented)",
            f"  degenerate cells {info['dropped_degenerate']:,} (dropped)",
            f"  coincident pts   {info.get('duplicate_points', 0):,} (in the mesh)"]
    if info.get("convex") is not None:
        ratio = info.get("volume_over_hull")
        r = f", volume / hull volume {ratio:.3f}" if ratio is not None else ""
        out.append(f"  boundary         {'convex' if info['convex'] else 'not convex'}, "
                   f"{info['components']} component(s){r}")
    if info["fields"]:
        label = "mesh field      " if report is not None else "field           "
        for k, (a, b) in info["fields"].items():
            nan = info.get("missing_values", {}).get(k, 0)
            rng = f"range [{a:.6g}, {b:.6g}]" if a == a else "no values (all NaN)"
            more = f", {nan:,} points NaN (rendered transparent)" if nan and a == a else ""
            out.append(f"  {label} {k}: point, {rng}{more}")
    else:
        out.append("  fields           none")
    out.append(f"  topology         {info['topology_bytes_per_tet']:.1f} B/tet")
    return out


def describe_file(path, drop_degenerate=True, **read_options):
    """Read ``path`` and return the lines ``tetsprite info`` prints.

    Parameters: ``read_options`` go to :func:`sorter.io.read_mesh_report`.
    Raises what reading raises (a one-line MeshError).
    """
    from .io import read_mesh_report
    mesh, rep = read_mesh_report(path, drop_degenerate=drop_degenerate, **read_options)
    return format_info(path, mesh_info(mesh), rep)
