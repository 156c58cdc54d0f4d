"""Transfer-function edits in the viewer's terms (no GL, no trame).

The page's colour-opacity editor (trame-color-opacity-editor, the editor of
ParaView and Tomviz) holds two lists of nodes in field units::

    color_nodes   = [[s, [r, g, b]], ...]     r, g, b in [0, 1]
    opacity_nodes = [[s, a], ...]             a in [0, 1]

:func:`tf_from_nodes` turns them into a
:class:`~tetsprite.renderer.transfer.TransferFunction`: control points at
every node of either list, colour and opacity each interpolated linearly
between their own nodes (held outside them), and extinction
``tau = a * tau_max`` per unit length.  :func:`nodes_from_colormap` gives the
nodes of a preset (:data:`~tetsprite.renderer.transfer.COLORMAPS`) with an
opacity ramp, and :func:`histogram_nodes` the field's histogram drawn behind
the editor.
"""

import numpy as np

from ..renderer.transfer import TransferFunction

__all__ = ["tf_from_nodes", "nodes_from_colormap", "histogram_nodes", "default_tau_max",
           "clean_nodes"]


def default_tau_max(bounds, opacity=10.0):
    """Extinction of a fully opaque node: ``opacity`` / bounding-box diagonal
    (as ``tetsprite render`` does), for ``bounds`` (2, 3) float."""
    b = np.asarray(bounds, dtype=np.float64)
    return float(opacity) / (float(np.linalg.norm(b[1] - b[0])) or 1.0)


def clean_nodes(nodes, width):
    """Nodes ``[[s, value], ...]`` sorted by ``s``, finite, with repeated
    positions dropped -> (s (k,) float64, values (k, width) float64)."""
    s, v = [], []
    for node in nodes or ():
        try:
            pos = float(node[0])
            val = np.asarray(node[1], dtype=np.float64).reshape(width)
        except (TypeError, ValueError, IndexError):
            continue
        if np.isfinite(pos) and np.isfinite(val).all():
            s.append(pos)
            v.append(val)
    if not s:
        return np.zeros(0), np.zeros((0, width))
    s, v = np.array(s), np.array(v)
    order = np.argsort(s, kind="stable")
    s, v = s[order], v[order]
    keep = np.concatenate([[True], np.diff(s) > 0])
    return s[keep], v[keep]


def _interp(x, s, v):
    if len(s) == 1:
        return np.repeat(v, len(x), axis=0)
    return np.stack([np.interp(x, s, v[:, c]) for c in range(v.shape[1])], axis=-1)


def tf_from_nodes(color_nodes, opacity_nodes, tau_max, field_range):
    """The :class:`TransferFunction` of the editor's nodes.

    color_nodes : [[s, [r, g, b]], ...]; opacity_nodes : [[s, a], ...]
    tau_max : float >= 0, extinction (per unit length) of opacity 1
    field_range : (lo, hi), used when the nodes give fewer than two positions

    Malformed nodes are skipped; colours and opacities are clipped to [0, 1].
    """
    lo, hi = (float(v) for v in field_range)
    cs, cv = clean_nodes(color_nodes, 3)
    os_, ov = clean_nodes(opacity_nodes, 1)
    if not len(cs):
        cs, cv = np.array([lo]), np.ones((1, 3))
    if not len(os_):
        os_, ov = np.array([lo]), np.zeros((1, 1))
    s = np.union1d(cs, os_)
    if len(s) < 2:
        lo, hi = min(lo, s[0]), max(hi, s[0])
        s = np.array([lo, hi if hi > lo else lo + 1.0])
    rgb = np.clip(_interp(s, cs, cv), 0.0, 1.0)
    tau = np.clip(_interp(s, os_, ov)[:, 0], 0.0, 1.0) * max(float(tau_max), 0.0)
    return TransferFunction(s, rgb, tau)


def nodes_from_colormap(name, field_range, n=8, opacity=(0.0, 1.0)):
    """Editor nodes of colormap ``name`` over ``field_range`` (lo, hi): ``n``
    colour nodes and a linear opacity ramp from ``opacity[0]`` to
    ``opacity[1]`` -> (color_nodes, opacity_nodes)."""
    lo, hi = (float(v) for v in field_range)
    if not hi > lo:
        hi = lo + 1.0
    preset = TransferFunction.from_colormap(name, field_range=(lo, hi), n=int(n), opacity="flat")
    color = [[float(a), [float(c) for c in col]] for a, col in zip(preset.s, preset.rgb)]
    a0, a1 = (float(v) for v in opacity)
    return color, [[lo, a0], [hi, a1]]


def histogram_nodes(values, bins=64):
    """The field's histogram as editor nodes ``[[s, count / max_count], ...]``
    (one per bin centre) for ``values`` (n,) float."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not v.size:
        return []
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        return [[lo, 1.0]]
    counts, edges = np.histogram(v, bins=int(bins), range=(lo, hi))
    centres = (edges[:-1] + edges[1:]) / 2
    peak = max(int(counts.max()), 1)
    return [[float(c), float(k) / peak] for c, k in zip(centres, counts)]
