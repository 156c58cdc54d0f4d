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
#: compared instead (the row's ``table``).
_TABLE_REQUEST = ("name", "axis", "table_axis", "length_axis")


def _settings(row, convex):
    """The settings that decide what a row computes, the table request left out.
    On a convex mesh the exact sort runs the MPVO sort and nothing else
    (``Sorter.sort``: a convex piece needs no boundary edges), so both sorts
    count as one there."""
    out = {k: v for k, v in row["options"].items() if k not in _TABLE_REQUEST}
    if convex and out.get("sort") == "exact":
        out["sort"] = "mpvo"
    return out


def default_twins(rows, convex=False):
    """Names of the rows that are the default's twins: the same table built
    (resolution, scalar axis, length axis and lengths: the row's ``table``),
    every other setting the same or running the same code on this mesh (the
    MPVO sort for the exact one on a ``convex`` mesh), and so the same image
    (same error).  Their frame times differ from the default's by measurement
    noise only, so they are shown but neither dominate the default nor count
    as faster."""
    d = next((r for r in rows if r["axis"] == "default"), None)
    if d is None:
        return set()
    same = _settings(d, convex)
    return {r["name"] for r in rows if r is not d and r.get("table") == d.get("table")
            and _settings(r, convex) == same
            and r.get("rmse_255") == d.get("rmse_255") and r.get("max_255") == d.get("max_255")}
