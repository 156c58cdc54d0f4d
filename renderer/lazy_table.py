"""A pre-integration table whose texels are integrated when first read.

``Renderer(integration="auto")``, where it does not take the per-fragment
pieces for speed, probes the table on a few thousand of the scene's
segments (:mod:`~tetsprite.renderer.integration_choice`) before it decides
between the table and the pieces.  Those lookups read
a few texels of a few (s_front, s_back) pairs: 1-25 % of the pairs of the
speed-vs-error scenes' tables, and 2 of their 64-128 length layers each.
Building the whole table first spent 2-4 s on a deep narrow band, where the
pieces are then taken and the table thrown away.

:class:`LazyTable` has the table's axes (:func:`~.preintegration.plan_table`)
and integrates a pair's sub-steps (:func:`~.preintegration.pair_substeps`)
the first time one of its texels is read, then composites only the texels
asked for (:func:`~.preintegration.fill_texels`, the full build's float32
arithmetic).  Where the table is taken after all, its build starts from the
pairs already integrated (:meth:`LazyTable.known`), so the probe costs no
sub-step twice and the table is the one :func:`~.preintegration.preintegrate`
builds, bit for bit.
"""

import numpy as np

from .preintegration import (PreintegrationTable, TablePlan, build_table, fill_texels,
                             pair_substeps)

__all__ = ["LazyTable"]


class LazyTable(PreintegrationTable):
    """The table of ``plan`` for transfer function ``tf``, texels on demand.

    It has :class:`~.preintegration.PreintegrationTable`'s axes, ``shape``,
    :meth:`lookup` and :meth:`segment` (texel for texel the full table's, to
    float32 rounding), but no ``rgba``; :meth:`build` makes the full table.
    ``pairs_integrated``: the (s_front, s_back) pairs integrated so far.
    """

    def __init__(self, tf, plan: TablePlan):
        self.tf, self.plan = tf, plan
        self._set_axes(plan.res_l, plan.res_s, plan.s_range, plan.length_axis, plan.min_length,
                       plan.max_length, plan.scale, plan.axis, plan.knots, plan.clip)
        n_sub = plan.n_sub
        self._ids = np.zeros(0, np.int64)                 # pair ids, ascending
        self._depth = np.zeros((0, n_sub), np.float32)
        self._cavg = np.zeros((3, 0, n_sub), np.float32)

    @property
    def rgba(self):
        raise AttributeError("a LazyTable has no texel array; LazyTable.build() makes the table")

    @property
    def pairs_integrated(self) -> int:
        return len(self._ids)

    def _rows(self, ids):
        """Rows of the pairs ``ids`` (...) int64 in the integrated arrays,
        integrating those not seen yet."""
        new = np.setdiff1d(ids, self._ids)
        if len(new):
            depth, cavg = pair_substeps(self.tf, self.plan, new // self.res_s, new % self.res_s)
            ids_all = np.concatenate([self._ids, new])
            order = np.argsort(ids_all, kind="stable")
            self._ids = ids_all[order]
            self._depth = np.concatenate([self._depth, depth])[order]
            self._cavg = np.concatenate([self._cavg, cavg], axis=1)[:, order]
        return np.searchsorted(self._ids, ids)

    def _texels(self, iz, iy, ix):
        iz, iy, ix = np.broadcast_arrays(*(np.asarray(v, np.int64) for v in (iz, iy, ix)))
        rows = self._rows((iy * self.res_s + ix).ravel())
        out = fill_texels(self._depth[rows], self._cavg[:, rows], self.lengths[iz.ravel()])
        return out.reshape(iz.shape + (4,))

    def known(self):
        """``(ids (K,) int64 ascending, depth (K, n_sub) float32, cavg (3, K,
        n_sub) float32)``: the pairs integrated so far, for
        :func:`~.preintegration.build_table`."""
        return self._ids, self._depth, self._cavg

    def build(self) -> PreintegrationTable:
        """The full table, from the pairs integrated so far and the rest."""
        return build_table(self.tf, self.plan, self.known())
