"""The ``tetsprite`` command line: ``info``, ``sort``, ``render``, ``bench``, ``demo``.

``info`` and ``sort`` need only the sorter (never OpenGL); ``render`` and
``demo`` import GL when they run.  Every subcommand lives in its own module
with ``add_parser(subparsers)`` and ``run(args)``.  Errors print one line
(``--debug`` shows the traceback) and exit 1; usage errors (argparse's, and
:class:`~tetsprite.errors.UsageError`: conflicting options, an output that is
an input) exit 2 with nothing written.  The files a command reads (its
``mesh`` and a ``--tf`` file) are protected: no output may replace them.
"""

import argparse
import logging
import os
import sys

from .._version import __version__
from ..errors import UsageError
from ..output import check_outputs, protect_inputs
from . import bench, demo, info, render, sort, view
from .args import join_negative_values

__all__ = ["main", "build_parser"]

_COMMANDS = (info, sort, render, bench, demo, view)

#: Options naming files a command reads: never overwritten by its output.
_INPUT_OPTIONS = ("mesh", "tf")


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
    inputs = [p for p in (getattr(args, k, None) for k in _INPUT_OPTIONS)
              if isinstance(p, str) and os.path.isfile(p)]
    try:
        with protect_inputs(*inputs):
            check_outputs([getattr(args, "output", None)])
            return args.func(args) or 0
    except UsageError as exc:
        if args.debug:
            raise
        print(f"tetsprite {args.command}: error: {_first_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tetsprite: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        print(f"tetsprite: error: {_first_line(exc)}", file=sys.stderr)
        return 1


def _first_line(exc):
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
