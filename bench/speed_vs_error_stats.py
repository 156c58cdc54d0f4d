"""How far the speed-vs-error benchmark's frame times can be trusted: a
bootstrap interval of each configuration's frame time against the default's,
and which configurations dominate the default by more than the noise
(:mod:`tetsprite.bench.speed_vs_error`).

Frames on this shared two-core machine vary by +-20 % from one run to the next
(llvmpipe's threads and the main thread share the cores), so two medians of a
few runs can differ by 10 % or more for the very same work.  The benchmark
therefore keeps every timed run: the sort runs of all methods take turns in
rounds, the render runs of all configurations too, and run ``k`` of one is
paired with run ``k`` of another (same round, close in time).  The interval
below resamples whole rounds, the same rounds for both sides, so that load
falling on a round cancels in the ratio.
"""

from typing import Dict, Optional, Sequence, Tuple

import numpy as np

__all__ = ["N_BOOT", "LEVEL", "frame_ratio_ci", "verdict", "pool_same_code", "compare_to_default",
           "dominating"]

#: Bootstrap resamples per interval.
N_BOOT = 2000
#: Confidence level of the intervals (two-sided percentile interval).
LEVEL = 0.95


def _medians(samples: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Median of ``samples`` over each row of round indices ``idx`` (n_boot, n)
    -> (n_boot,) float64; zeros when there are no samples (a sort that costs
    nothing, such as the mesh order)."""
    if samples.size == 0:
        return np.zeros(idx.shape[0])
    return np.median(samples[idx], axis=1)


def frame_ratio_ci(sort_x: Sequence[float], render_x: Sequence[float],
                   sort_d: Sequence[float], render_d: Sequence[float],
                   n_boot: int = N_BOOT, level: float = LEVEL,
                   seed: int = 0) -> Tuple[float, float, float]:
    """Frame-time ratio of a configuration X to the default D and its bootstrap
    percentile interval.

    sort_x, sort_d : (n_s,) seconds, the runs of the two sort methods, run
        ``k`` of both in the same round (empty for a sort that costs nothing);
    render_x, render_d : (n_r,) seconds, the render runs, paired by round.

    A frame is median(sort) + median(render), as in the report.  Each
    resample draws rounds with replacement, the same rounds for X and D.
    Returns (ratio of the medians, low, high), floats.
    """
    sx, sd = np.asarray(sort_x, np.float64), np.asarray(sort_d, np.float64)
    rx, rd = np.asarray(render_x, np.float64), np.asarray(render_d, np.float64)
    if rx.shape != rd.shape or rx.ndim != 1 or rx.size == 0:
        raise ValueError(f"render runs must be paired 1-D arrays, got {rx.shape} and {rd.shape}")
    for a in (sx, sd):
        if a.ndim != 1 or (a.size and a.size != max(sx.size, sd.size)):
            raise ValueError(f"sort runs must be paired 1-D arrays (or empty), got {sx.shape} "
                             f"and {sd.shape}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    fx = (np.median(sx) if sx.size else 0.0) + np.median(rx)
    fd = (np.median(sd) if sd.size else 0.0) + np.median(rd)
    rng = np.random.default_rng(seed)
    n_s = max(sx.size, sd.size)
    i_r = rng.integers(0, rx.size, size=(n_boot, rx.size))
    i_s = rng.integers(0, n_s, size=(n_boot, n_s)) if n_s else np.zeros((n_boot, 1), np.int64)
    bx = _medians(sx, i_s) + _medians(rx, i_r)
    bd = _medians(sd, i_s) + _medians(rd, i_r)
    ratios = bx / bd
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(ratios, [tail, 100.0 - tail])
    return float(fx / fd), float(lo), float(hi)


def verdict(lo: float, hi: float) -> str:
    """"faster" when the whole interval of X / default is below 1, "slower"
    when it is above 1, otherwise "same" (within the noise)."""
    if hi < 1.0:
        return "faster"
    if lo > 1.0:
        return "slower"
    return "same"


def pool_same_code(runs: Dict[str, Sequence[float]], orders: Dict[str, np.ndarray],
                   names: Sequence[str]) -> Optional[list]:
    """Runs of sort methods that execute the same code (``names``, e.g. the
    exact and the MPVO sort on a convex mesh, where ``Sorter.sort`` adds no
    boundary edges), pooled round by round: the mean of the methods' run ``k``
    for each round ``k`` (list of floats), or None when the methods' results
    ``orders`` differ (arrays compared whole: the caller passes what must be
    equal, e.g. the levels of each order; then they did not run the same
    code, and stay apart)."""
    names = [n for n in names if n in runs]
    if len(names) < 2:
        return None
    first = np.asarray(orders[names[0]])
    if any(not np.array_equal(first, np.asarray(orders[n])) for n in names[1:]):
        return None
    k = min(len(runs[n]) for n in names)
    return [float(np.mean([runs[n][i] for n in names])) for i in range(k)]


def compare_to_default(rows: Sequence[dict], sort_runs: Dict[str, Sequence[float]],
                       seed: int = 0) -> None:
    """Set ``row["vs_default"] = {"ratio", "lo", "hi", "verdict"}`` on every row
    but the default's: its frame time over the default's with the bootstrap
    interval of :func:`frame_ratio_ci`, from the row's ``render_runs`` and the
    runs of its sort method in ``sort_runs``.  Rows without runs are left alone."""
    d = next((r for r in rows if r["axis"] == "default"), None)
    if d is None or not d.get("render_runs"):
        return
    sort_of = lambda r: r["options"]["sort"]       # noqa: E731
    for r in rows:
        if r is d or not r.get("render_runs"):
            continue
        ratio, lo, hi = frame_ratio_ci(sort_runs.get(sort_of(r), []), r["render_runs"],
                                       sort_runs.get(sort_of(d), []), d["render_runs"], seed=seed)
        r["vs_default"] = {"ratio": ratio, "lo": lo, "hi": hi, "verdict": verdict(lo, hi)}


def dominating(rows: Sequence[dict], peers: Sequence[dict] = ()) -> list:
    """The rows (not the default's twins) and measured peers that dominate the
    default by the medians -- frame time and RMSE no worse, one of them better
    -- as [{"name", "ratio", "lo", "hi", "verdict", "rmse_255", "measurably"}],
    where ``measurably`` is True when the row is faster beyond the noise (its
    whole interval below 1) at no more RMSE.  Peers run in their own
    processes, unpaired with the default's rounds: no interval (None), never
    ``measurably``."""
    d = next((r for r in rows if r["axis"] == "default"), None)
    if d is None:
        return []
    out = []
    for r in list(rows) + [p for p in peers if "skipped" not in p]:
        if r is d or r.get("twin"):
            continue
        t, e = r["frame_s"], r["rmse_255"]
        if t <= d["frame_s"] and e <= d["rmse_255"] and (t < d["frame_s"] or e < d["rmse_255"]):
            v = r.get("vs_default", {})
            out.append({"name": r["name"], "ratio": v.get("ratio", t / d["frame_s"]),
                        "lo": v.get("lo"), "hi": v.get("hi"), "verdict": v.get("verdict"),
                        "rmse_255": e, "measurably": v.get("verdict") == "faster"})
    return out
