"""The ``tetsprite`` command line: ``info``, ``sort``, ``render``, ``bench``, ``demo``.

``info`` and ``sort`` need only the sorter (never OpenGL); ``render`` and
``demo`` import GL when they run.  Every subcommand lives in its own module
with ``add_parser(subparsers)`` and ``run(args)``.  Errors print one line
(``--debug`` shows the traceback) and exit 1; usage errors exit 2.
"""

import argparse
import logging
import sys

from .._version import __version__
from . import bench, demo, info, render, sort, view
from .args import join_negative_values

__all__ = ["main", "build_parser"]

_COMMANDS = (info, sort, render, bench, demo, view)


def build_parser():
    p = argparse.ArgumentParser(prog="tetsprite", description=(
        "Direct volume rendering of tetrahedral meshes: exact visibility sort (OpenCL) "
        "and point-sprite projected tetrahedra (OpenGL, headless EGL)."))
    p.add_argument("--version", action="version", version=f"tetsprite {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more messages (-vv: debug)")
    p.add_argument("-q", "--quiet", action="store_true", help="only errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in _COMMANDS:
        module.add_parser(sub)
    return p


def _configure_logging(args):
    level = logging.ERROR if args.quiet else (logging.WARNING, logging.INFO,
                                              logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="tetsprite: %(message)s", stream=sys.stderr)
    logging.getLogger("tetsprite").setLevel(level)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(join_negative_values(argv))
    _configure_logging(args)
    try:
        return args.func(args) or 0
    except KeyboardInterrupt:
        print("tetsprite: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"tetsprite: error: {msg}", file=sys.stderr)
        return 1
