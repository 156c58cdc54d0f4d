"""``tetsprite bench``: run one of the benchmarks of :mod:`tetsprite.bench`."""

import argparse
import importlib

__all__ = ["add_parser", "run", "BENCHES"]

#: Subcommand name -> module of tetsprite.bench (each has ``main(argv)``).
BENCHES = {"sort": "sort_throughput", "render": "render_throughput",
           "speed-vs-error": "speed_vs_error", "real-meshes": "real_meshes",
           "time-series": "time_series", "viewer-latency": "viewer_latency",
           "pyvista": "pyvista_side_by_side", "termination": "termination",
           "distributed": "distributed", "scale": "scale", "sort-load": "sort_load",
           "release-cost": "release_cost", "integration-speed": "integration_speed",
           "order-memory": "order_memory"}


def add_parser(sub):
    b = sub.add_parser("bench", help="run a benchmark (writes bench/results/ in a checkout)",
                       description="Run one benchmark; `tetsprite bench NAME --help` lists its "
                                   "options.")
    b.add_argument("which", choices=sorted(BENCHES), help="the benchmark")
    b.add_argument("rest", nargs=argparse.REMAINDER, help="arguments of the benchmark")
    b.set_defaults(func=run)
    return b


def run(args):
    module = importlib.import_module(f"tetsprite.bench.{BENCHES[args.which]}")
    try:
        return int(module.main(list(args.rest)) or 0)
    except SystemExit as exc:          # argparse inside the benchmark (--help, usage errors)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
