"""tetsprite's benchmarks, importable as :mod:`tetsprite.bench`.

Each module has ``main(argv)`` and runs as ``tetsprite bench NAME`` or
``python -m tetsprite.bench.MODULE``: ``sort_throughput``, ``sort_load`` (the sort
while another process holds a core),
``render_throughput``, ``speed_vs_error``, ``real_meshes``, ``termination``
(early ray termination), ``scale`` (end to end up to 10^8 tets),
``release_cost`` (cycle releases), ``order_memory`` (where a sort's order
lands in host memory); ``vtk_peer``
runs VTK's mappers in a child process; ``kahn.c`` is the compiled
single-thread baseline.  Results go to ``bench/results/`` in a source
checkout and to ``./tetsprite-bench-results`` for an installed package
(``--out`` chooses); compiled baselines and cached references live in
:func:`cache_dir`.
"""

if __name__ != "tetsprite.bench":  # the folder is only ever loaded as part of tetsprite
    raise ImportError("this folder is the package tetsprite.bench: import it as `tetsprite.bench` "
                      "(in a source checkout, `make test` or `pip install -e .` installs it)")

import os
import pathlib

__all__ = ["HERE", "in_checkout", "results_dir", "cache_dir", "data_dir", "round_order"]

#: The folder of the benchmark modules.
HERE = pathlib.Path(__file__).resolve().parent


def in_checkout() -> bool:
    """True when the benchmarks run from a source checkout (editable install)."""
    return (HERE / "results").is_dir() and (HERE.parent / "setup.cfg").is_file()


def results_dir() -> pathlib.Path:
    """Default output folder: ``bench/results`` of a checkout, else
    ``./tetsprite-bench-results``."""
    return HERE / "results" if in_checkout() else pathlib.Path.cwd() / "tetsprite-bench-results"


def cache_dir() -> pathlib.Path:
    """Where compiled baselines and cached references go: ``$TETSPRITE_CACHE``,
    else ``bench/cache`` of a checkout, else ``~/.cache/tetsprite``."""
    env = os.environ.get("TETSPRITE_CACHE")
    if env:
        return pathlib.Path(env)
    if in_checkout():
        return HERE / "cache"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "tetsprite"


def data_dir() -> pathlib.Path:
    """The real-mesh collection: ``$TETSPRITE_DATA``, else ``../shared/data``
    beside a checkout."""
    env = os.environ.get("TETSPRITE_DATA")
    if env:
        return pathlib.Path(env)
    return HERE.parent.parent / "shared" / "data"


def round_order(n, k):
    """The order of round ``k`` over ``n`` measurements taken in turns: a
    permutation of 0..n-1 drawn from a generator seeded with ``k`` (the same
    for every run).  Each measurement meets different neighbours from round
    to round: with a fixed order every one follows the same one each time,
    and a predecessor that leaves the caches cold (or a periodic probe that
    lands on the same slot) biases it alone."""
    import numpy as np
    return [int(i) for i in np.random.default_rng(k).permutation(max(n, 0))]
