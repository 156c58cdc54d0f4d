"""Which configurations of the speed-vs-error benchmark are on the Pareto front
of (frame time, error), and which are the default's twins."""

import numpy as np

__all__ = ["pareto_front", "default_twins"]


def pareto_front(times, errors):
    """Indices of the points not dominated in (time, error), both minimised, by
    increasing time (then error, then index).  A point is dominated when another
    is no worse in both and better in one; equal points do not dominate each
    other, so ties are all on the front.  Non-finite points are never on it."""
    t = np.asarray(times, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"times and errors must be 1-D of one length, got {t.shape}, {e.shape}")
    ok = np.isfinite(t) & np.isfinite(e)
    front = []
    for i in np.flatnonzero(ok):
        others = ok.copy()
        others[i] = False
        dom = others & (t <= t[i]) & (e <= e[i]) & ((t < t[i]) | (e < e[i]))
        if not dom.any():
            front.append(int(i))
    return sorted(front, key=lambda i: (t[i], e[i], i))


#: Config fields that only name how a table is asked for; what was built is
#: compared instead (the row's ``table``).  The integration asked for
#: ("auto") is replaced by the one the scene took (the row's
#: ``integration``).
_TABLE_REQUEST = ("name", "axis", "table_axis", "length_axis", "integration")

#: Config fields that only choose how the cells that fit a sprite are drawn;
#: what was drawn is compared instead (the row's draw counts).
_FOOTPRINT_REQUEST = ("footprint", "hull_majority")

#: Row fields that say what a frame drew: cells as sprites, as quads, with the
#: hull footprint, and the draw calls.
_DRAW = ("n_sprites", "n_quads", "n_hull", "n_runs")


def _settings(row, convex, draw_same=False):
    """The settings that decide what a row computes, the table request left out,
    and the footprint request too when ``draw_same`` (the frame drew the same
    cells with the same footprints in the same draw calls).  On a convex mesh
    the exact sort runs the MPVO sort and nothing else (``Sorter.sort``: a
    convex piece needs no boundary edges), so both sorts count as one there."""
    skip = _TABLE_REQUEST + (_FOOTPRINT_REQUEST if draw_same else ())
    out = {k: v for k, v in row["options"].items() if k not in skip}
    out["integration"] = row.get("integration", row["options"].get("integration"))
    if convex and out.get("sort") == "exact":
        out["sort"] = "mpvo"
    return out


def _same_draw(row, default):
    """True when ``row`` drew what ``default`` drew (every :data:`_DRAW` count
    present in both and equal)."""
    return all(k in row and k in default and row[k] == default[k] for k in _DRAW)


def default_twins(rows, convex=False):
    """Names of the rows that are the default's twins: the same table built
    (resolution, scalar axis, length axis and lengths: the row's ``table``),
    every other setting the same or running the same code on this mesh (the
    MPVO sort for the exact one on a ``convex`` mesh; another footprint
    request that drew the same cells with the same footprints in the same
    draw calls, e.g. ``footprint="sprite"`` in a view where no cell is large
    enough for the hull), and so the same image (same error).  Their frame times differ from the default's by measurement
    noise only, so they are shown but neither dominate the default nor count
    as faster."""
    d = next((r for r in rows if r["axis"] == "default"), None)
    if d is None:
        return set()
    out = set()
    for r in rows:
        if r is d or r.get("table") != d.get("table"):
            continue
        same_draw = _same_draw(r, d)
        if (_settings(r, convex, same_draw) == _settings(d, convex, same_draw)
                and r.get("rmse_255") == d.get("rmse_255") and r.get("max_255") == d.get("max_255")):
            out.add(r["name"])
    return out
