"""Regenerate the README's measured tables from ``bench/results/*.json``.

The README marks each generated block::

    <!-- bench:sort_throughput:table -->
    ...generated, replaced on every run...
    <!-- /bench -->

``sort_throughput`` names the results file (and the benchmark module of
:mod:`tetsprite.bench` that made it), ``table`` the block; the module's
``readme_block(doc, key)`` turns the results document into Markdown.  Run
``python -m tetsprite.bench.readme README.md`` (``make bench`` does);
``--check`` only reports blocks that are out of date (exit 1).
"""

import argparse
import importlib
import pathlib
import re
import sys

from . import report, results_dir
from ..output import write_text

__all__ = ["regenerate", "main"]

_BLOCK = re.compile(r"(<!-- bench:(\w+):(\w+) -->\n)(.*?)(<!-- /bench -->)", re.S)


def regenerate(text, results=None):
    """``text`` with every marked block regenerated; returns (text, names of
    blocks that changed, problems)."""
    folder = pathlib.Path(results) if results else results_dir()
    changed, problems = [], []

    def fill(m):
        head, name, key, old, tail = m.groups()
        try:
            doc = report.load(folder / f"{name}.json")
            module = importlib.import_module(f"{__package__}.{name}")
            body = module.readme_block(doc, key).rstrip() + "\n"
        except (ValueError, ImportError, AttributeError, KeyError) as exc:
            problems.append(f"{name}:{key}: {exc}")
            return m.group(0)
        if body != old:
            changed.append(f"{name}:{key}")
        return head + body + tail

    return _BLOCK.sub(fill, text), changed, problems


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("readme", nargs="?", default="README.md")
    p.add_argument("--results", help="folder of the results files (default bench/results)")
    p.add_argument("--check", action="store_true", help="report out-of-date blocks, write nothing")
    a = p.parse_args(argv)
    path = pathlib.Path(a.readme)
    text, changed, problems = regenerate(path.read_text(), a.results)
    for msg in problems:
        print(f"readme: cannot generate {msg}", file=sys.stderr)
    if a.check:
        for c in changed:
            print(f"readme: out of date: {c}")
        return 1 if changed or problems else 0
    if changed:
        write_text(path, text)
    print(f"readme: {len(changed)} block(s) regenerated in {path}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
