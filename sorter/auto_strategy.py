"""Strategy "auto": the search driver chosen view by view from measurement.

The owner-partitioned search (:mod:`tetsprite.sorter.owners`) is the fastest
driver on an idle 2-CU CPU device, but it needs both cores: while another
process holds one, each level waits for the descheduled worker or is run by
the other one, and it ran 3-5x slower than the one-worker search
(``"single"``).  :class:`StrategyChooser` keeps the driver that the last
measurements favour:

* it runs ``current`` (at first the first of ``strategies``, "owners");
* it probes the other driver on the next view when ``current`` was markedly
  slower than its own best (``slower``) on two views in a row (one slow view
  is often just a costlier view direction), or when the owner search
  reported on two views in a row that the other worker ran many of its level
  tasks (``stolen_max``: the share of level tasks taken over, from
  :attr:`OwnerSearch.last_stats`), and in any case every ``interval`` views
  (``probe_every``, doubled after each probe the current driver wins, up to
  ``probe_max``), so that it returns to the owner search when the machine
  frees up;
* after a probe it keeps whichever was faster: the probe against the
  cheaper of the current driver's last two views (it has to win by
  ``margin``), and takes the winner's time as its new reference.

All drivers give the same levels (the same cells in each level; only the
order within a level, among cells no constraint relates, may differ), so the
choice changes the time of a view, never what the order guarantees.  The cost of a view is its search's device seconds, or
what ``cost(strategy, seconds, stats)`` returns: the seam through which tests
inject timings without a loaded machine (``engine.bfs.chooser =
StrategyChooser(cost=...)`` on an :class:`~tetsprite.sorter.opencl.OpenCLEngine`
built with strategy "auto").  The driver of each view is
``SortResult.strategy``; each switch is logged at INFO level with the two
costs and the reason of the probe; :meth:`StrategyChooser.info` gives the state.
"""

import logging
import math
from typing import Callable, Optional, Sequence

__all__ = ["StrategyChooser"]

log = logging.getLogger(__name__)


class StrategyChooser:
    """Chooses between two search drivers from their measured costs.

    Parameters
    ----------
    strategies : the two drivers, the first one the initial choice
    probe_every, probe_max : views between probes of the other driver, at
        first and at most (the interval doubles after each probe lost).  At
        1M tets a lost probe under load cost 1.4x a view, and with probes at
        most 32 views apart the owner search came back 21 views after the
        load was gone (bench/results/sort_load.md): hence 16.
    slower : probe when a view costs more than ``slower`` x the current
        driver's best since its last confirmation
    stolen_max, stolen_slower : probe when the owner search's share of level
        tasks run by the other worker exceeds ``stolen_max`` and the view
        costs more than ``stolen_slower`` x that best
    margin : a probe replaces the current driver when it costs less than
        ``(1 - margin)`` x the current driver's last view
    cost : None, or callable(strategy, seconds, stats) -> float, the cost
        of a view (default: its seconds)

    Attributes
    ----------
    current : str, the driver in use
    switches : int, how many times ``current`` changed
    last_cost : {strategy: float}, the cost of each driver's last view
    """

    def __init__(self, strategies: Sequence[str] = ("owners", "single"), probe_every: int = 8,
                 probe_max: int = 16, slower: float = 1.5, stolen_max: float = 0.25,
                 stolen_slower: float = 1.15, margin: float = 0.05,
                 cost: Optional[Callable] = None) -> None:
        if len(strategies) != 2 or strategies[0] == strategies[1]:
            raise ValueError(f"StrategyChooser needs two different strategies, got {strategies!r}")
        self.strategies = tuple(strategies)
        self.current = self.strategies[0]
        self.probe_every, self.probe_max = int(probe_every), int(probe_max)
        self.slower, self.stolen_max, self.stolen_slower = slower, stolen_max, stolen_slower
        self.margin = margin
        self.cost = cost
        self.interval = self.probe_every
        self.countdown = self.interval
        self.switches = 0
        self.last_cost = {}
        self._recent = {}          # strategy -> its last two costs
        self._streak = 0           # views in a row the current driver was slow
        self._best = math.inf
        self._probe = None
        self.last_reason = "initial choice"

    def other(self, strategy: str) -> str:
        return self.strategies[1] if strategy == self.strategies[0] else self.strategies[0]

    def choose(self) -> str:
        """The driver to run for the next view."""
        return self._probe or self.current

    def record(self, strategy: str, seconds: float, stats: Optional[dict] = None) -> None:
        """Account for one search by ``strategy`` that took ``seconds``;
        ``stats``: the owner search's last_stats (levels, stolen) or None."""
        c = float(seconds if self.cost is None else self.cost(strategy, seconds, stats))
        self.last_cost[strategy] = c
        self._recent[strategy] = (self._recent.get(strategy, ())[-1:]) + (c,)
        if strategy == self._probe:
            self._finish_probe(strategy, c)
            return
        if strategy != self.current:
            return
        self._best = min(self._best, c)
        self.countdown -= 1
        stolen = _stolen_share(stats)
        slow = c > self.slower * self._best or (stolen > self.stolen_max
                                                 and c > self.stolen_slower * self._best)
        self._streak = self._streak + 1 if slow else 0
        if self._streak >= 2:
            self._start_probe(f"{strategy} {c * 1e3:.1f} ms against its best "
                              f"{self._best * 1e3:.1f} ms, the other worker running "
                              f"{stolen:.0%} of the level tasks")
        elif self.countdown <= 0:
            self._start_probe(f"every {self.interval} views")

    def _start_probe(self, reason):
        self._probe = self.other(self.current)
        self._streak = 0
        log.debug("search strategy auto: probing %s (%s)", self._probe, reason)
        self._why = reason

    def _finish_probe(self, probe, c):
        self._probe = None
        cur = self.current
        ref = min(self._recent.get(cur, (math.inf,)))
        if c < (1.0 - self.margin) * ref:
            self.current = probe
            self.switches += 1
            self.interval = self.probe_every
            self.last_reason = (f"{probe} {c * 1e3:.1f} ms against {cur} {ref * 1e3:.1f} ms "
                                f"(probed: {self._why})")
            log.info("search strategy auto: %s -> %s, %s", cur, probe, self.last_reason)
            self._best = c
        else:
            self.interval = min(2 * self.interval, self.probe_max)
            self._best = ref                 # the current driver's new reference
        self.countdown = self.interval

    def info(self) -> dict:
        """The state, for last_stats and logs: current, switches, last costs (s)."""
        return {"strategy": self.current, "switches": self.switches,
                "last_cost_s": dict(self.last_cost), "reason": self.last_reason,
                "next_probe_in": self.countdown if self._probe is None else 0}


def _stolen_share(stats):
    """Share of the owner search's level tasks run by the other worker."""
    if not stats or "stolen" not in stats:
        return 0.0
    return sum(stats["stolen"]) / (2.0 * max(int(stats.get("levels", 0)), 1))
