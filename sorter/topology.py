"""Topology: the view-independent half of the sort, built once per mesh.

Face ``j`` of a cell is the face opposite its vertex ``j``.  Faces are matched
by their sorted vertex triple: two cells make an interior face, one a
boundary face, three or more a non-manifold face (an error naming it).
"""

from typing import Optional

import numpy as np

from .arrays import readonly
from .constants import FACE_VERTS
from .errors import NonManifoldError
from .face_match import match_faces
from .memory import check_memory
from .mesh import TetMesh
from .workers import filled, map_blocks, threads

__all__ = ["Topology", "FACE_VERTS"]

# A face whose normal direction is known to fewer digits than the float32
# fast path assumes (|e1| |e2| / |n| above this) always takes the float64 path.
_SLIVER_CONDITION = 1.0e6

# Interior faces whose float64 planes are computed at once (per thread):
# small enough for the block's temporaries to stay in the caches.
_PLANE_BLOCK = 1 << 16

# Slot records scanned at once (per thread) for the faces they own.
_RECORD_BLOCK = 1 << 18

#: Peak bytes per tetrahedron while the topology is built, beyond the mesh
#: (measured at 10^7 tets: see bench/results/scale.md).
TOPOLOGY_PEAK_BYTES = 120



def _owned(partner, s, e):
    """(k,) int32: the records in ``[s, e)`` that own their interior face
    (the smaller record of the pair), increasing."""
    own = np.flatnonzero(partner[s:e] > np.arange(s, e, dtype=np.int32))
    own += s
    return own.astype(np.int32)


# Slot record r = 4 cell + slot: vertex i of its face is tets.flat[r + _DELTA[i][slot]].
_DELTA = [np.ascontiguousarray(FACE_VERTS[:, i] - np.arange(4), dtype=np.int32)
          for i in range(3)]


def _face_vertex_columns(tets, rec):
    """The three (k,) vertex-id columns (dtype of ``tets``) of the faces of
    slot records ``rec`` (k,) int32, in :data:`FACE_VERTS` order."""
    flat = tets.reshape(-1)
    slot = rec & 3
    return [np.take(flat, np.take(d, slot) + rec) for d in _DELTA]


def _progress(enabled, total, desc):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # progress is a nicety, never a requirement
        return None
    return tqdm(total=total, desc=desc, unit="step", leave=False)


class Topology:
    """Faces, interior face pairs, planes and boundary of a :class:`TetMesh`.

    Parameters
    ----------
    mesh : TetMesh
    progress : bool or None
        Show a progress bar; ``None`` shows one for meshes over 2M cells.

    The build's numpy passes run over cache-sized blocks on
    :func:`tetsprite.sorter.workers.threads` threads (``TETSPRITE_THREADS``);
    the arrays are the same whatever the number of threads.

    Attributes (all read-only numpy arrays)
    ----------
    mesh : TetMesh
    n_cells : int
    owner : (nf,) int32, ``(a << 2) | slot``: cell ``a`` and the slot of
        the face in ``a``; interior face ``f`` is shared by ``a`` and ``b``.
    plane32 : (nf, 4) float32, ``(n, d)`` for the float32 fast path; rows
        of zeros mark slivers that always take the float64 path.
    nbr : (m, 4) int32, neighbour across each slot, -1 on the boundary
    cface : (m, 4) int32, ``(face << 1) | side`` (side 1 when the cell is
        ``b``), -1 on the boundary
    boundary : (nb,) int32, boundary faces as ``(cell << 2) | slot``
    """

    def __init__(self, mesh: TetMesh, progress: Optional[bool] = None) -> None:
        if not isinstance(mesh, TetMesh):
            raise TypeError(f"Topology needs a sorter.TetMesh, got {type(mesh).__name__}")
        self.mesh = mesh
        self._convex = None
        m = self.n_cells = mesh.n_cells
        if m >= 2 ** 29:
            raise ValueError(f"meshes of {m} cells exceed the 2^29 cells of packed face owners")
        check_memory(TOPOLOGY_PEAK_BYTES * m, f"the topology of {m:,} tetrahedra",
                     "use a machine with more memory or a coarser mesh")
        if progress is None:
            progress = m > 2_000_000
        bar = _progress(progress, 4, "topology")
        tets = mesh.tets
        partner, boundary, n_bad, first_bad = match_faces(tets)
        if n_bad:
            self._raise_non_manifold(n_bad, first_bad)
        if bar: bar.update(2)
        # The neighbour across each slot: the partner's cell (-1 >> 2 == -1).
        nbr = partner >> 2
        workers = threads()
        # Each interior face once, from its smaller slot record: in blocks of
        # records over threads, each block's faces in increasing record order.
        n = 4 * m
        ra = np.concatenate(map_blocks(
            lambda s: _owned(partner, s, min(n, s + _RECORD_BLOCK)),
            range(0, n, _RECORD_BLOCK), workers))
        rb = np.take(partner, ra)
        # A face's plane and decision come from its owner a.  A cell flat to
        # rounding has no trustworthy inside: where it meets a proper cell,
        # the proper cell owns the face (its outward normal is the geometry).
        flat = mesh.flat_cells
        if flat.any():
            swap = flat[ra >> 2] & ~flat[rb >> 2]
            if swap.any():
                ra, rb = np.where(swap, rb, ra), np.where(swap, ra, rb)
                # Interior faces numbered in the order of their owner's slot
                # records, so a pass over the cells reads the face records
                # near-sequentially (a scatter and a scan, no sort).
                partner.fill(-1)
                partner[ra] = rb
                ra = np.flatnonzero(partner >= 0).astype(np.int32)
                rb = partner[ra]
        self.boundary = readonly(boundary)
        del partner, boundary
        if bar: bar.update(1)

        nf = len(ra)
        self.owner = readonly(ra)
        cface = filled(4 * m, -1, workers)
        fstep = max(1, -(-nf // workers))

        def faces(s):
            e = min(nf, s + fstep)
            fid = np.arange(2 * s, 2 * e, 2, dtype=np.int32)
            cface[ra[s:e]] = fid
            fid |= 1
            cface[rb[s:e]] = fid

        map_blocks(faces, range(0, nf, fstep), workers)
        self.nbr = readonly(nbr.reshape(m, 4))
        self.cface = readonly(cface.reshape(m, 4))
        del rb, nbr, cface
        self._planes(mesh.local_points, tets, ra, workers)
        if bar:
            bar.update(1)
            bar.close()

    def _raise_non_manifold(self, n_bad, rec):
        cells = (rec >> 2).tolist()
        cell, slot = cells[0], int(rec[0] & 3)
        verts = sorted(self.mesh.tets[cell][FACE_VERTS[slot]].tolist())
        raise NonManifoldError(
            f"{n_bad} faces are shared by three or more cells (first: face with "
            f"vertices {verts} is shared by cells {cells}); split the mesh into "
            "manifold pieces or remove the overlapping cells")

    def face_vertices(self, faces=None):
        """(k, 3) int32 vertex ids of interior faces (all, or the indices
        ``faces``), ordered so that ``(v1 - v0) x (v2 - v0)`` points out of
        ``a`` into ``b``."""
        own = self.owner if faces is None else self.owner[faces]
        out = np.empty((len(own), 3), dtype=np.int32)
        for i, col in enumerate(_face_vertex_columns(self.mesh.tets, own)):
            out[:, i] = col
        return out

    def face_geometry(self, faces=None):
        """Float64 geometry of interior faces (all, or the indices ``faces``).

        Returns ``p0, e1, e2`` (k, 3) float64 in the recentred frame: a vertex
        of the face and two edges from it, with ``e1 x e2`` pointing out of
        ``a`` into ``b``.
        """
        fv = self.face_vertices(faces)
        pts = self.mesh.local_points
        p0 = np.take(pts, fv[:, 0], axis=0)
        return p0, np.take(pts, fv[:, 1], axis=0) - p0, np.take(pts, fv[:, 2], axis=0) - p0

    def _planes(self, pts, tets, ra, workers):
        nf = len(ra)
        p32 = np.empty((nf, 4), dtype=np.float32)
        # coordinates as three columns: the cross product and norms as 1-D
        # arithmetic, no (k, 3) temporaries
        cols = [np.ascontiguousarray(pts[:, k]) for k in range(3)]
        step = _PLANE_BLOCK

        def block(s):
            i0, i1, i2 = _face_vertex_columns(tets, ra[s:s + step])
            p = [np.take(c, i0) for c in cols]
            e1 = [np.take(c, i1) - q for c, q in zip(cols, p)]
            e2 = [np.take(c, i2) - q for c, q in zip(cols, p)]
            n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                 e1[0] * e2[1] - e1[1] * e2[0]]
            nn = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            l1 = np.sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2])
            l2 = np.sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2])
            safe = np.maximum(nn, 1e-300)
            sliver = l1 * l2 / safe > _SLIVER_CONDITION
            out = p32[s:s + len(i0)]
            d = np.zeros(len(i0))
            for k in range(3):
                n[k] /= safe
                out[:, k] = n[k]
                d += n[k] * p[k]
            out[:, 3] = d
            out[sliver] = 0.0
            return int(sliver.sum())

        self.n_slivers = sum(map_blocks(block, range(0, nf, step), workers))
        self.plane32 = readonly(p32)

    # ------------------------------------------------------------------ queries
    @property
    def a(self):
        """(nf,) int32: the cell each interior face's normal points out of."""
        return self.owner >> 2

    @property
    def b(self):
        """(nf,) int32: the cell each interior face's normal points into."""
        return self.nbr.ravel()[self.owner]

    @property
    def n_interior(self):
        """Number of interior faces."""
        return len(self.owner)

    def boundary_triangles(self):
        """(nb, 3) int32 vertex ids of the boundary faces, outward oriented."""
        cell, slot = self.boundary >> 2, self.boundary & 3
        return self.mesh.tets[cell[:, None], FACE_VERTS[slot]]

    def boundary_cells(self):
        """(nb,) int32: the cell behind each boundary face."""
        return self.boundary >> 2

    @property
    def is_convex(self):
        """True when the cells fill their convex hull and their boundary is the
        hull's surface (one convex piece with no inner boundary: then MPVO
        alone is exact): summed cell volumes and boundary areas equal the
        hull's to 1e-10 and 1e-9.  Computed once (scipy's Qhull)."""
        if self._convex is None:
            from scipy.spatial import ConvexHull

            from .mesh import signed_volumes
            pts = self.mesh.local_points
            verts = np.unique(self.boundary_triangles())
            try:
                ch = ConvexHull(pts[verts])
            except Exception:  # flat or degenerate point sets have no hull volume
                self._convex = False
                return False
            vol = float(np.abs(signed_volumes(pts, self.mesh.tets)).sum()) / 6.0
            tri = pts[self.boundary_triangles()]
            area = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                              axis=1).sum())
            self._convex = bool(abs(vol - ch.volume) <= 1e-10 * ch.volume
                                and abs(area - ch.area) <= 1e-9 * ch.area)
        return self._convex

    @property
    def nbytes(self):
        """Bytes held by the topology arrays (the mesh not included)."""
        return sum(x.nbytes for x in (self.owner, self.plane32, self.nbr, self.cface,
                                      self.boundary))

    @property
    def device_nbytes(self):
        """Bytes of the arrays a sort needs on the device (plane32, owner, nbr, cface)."""
        return sum(x.nbytes for x in (self.owner, self.plane32, self.nbr, self.cface))

    def __repr__(self):
        return (f"Topology({self.n_cells} cells, {self.n_interior} interior faces, "
                f"{len(self.boundary)} boundary faces)")
