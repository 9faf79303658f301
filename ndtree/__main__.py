"""Command line: ``python -m ndtree SUBCOMMAND [options]``.

Subcommands are listed in :data:`SUBCOMMANDS` as ``name -> (module, help)``.
Each module provides ``configure_parser(parser)``, which adds its options and
sets ``func`` (called with the parsed namespace, returning an exit status)
with ``parser.set_defaults(func=...)``.  To add a subcommand, write such a
module and add one line here; it is imported only when the parser is built.
"""
from __future__ import annotations

import argparse
import importlib
import sys

#: name -> (module path, one-line help)
SUBCOMMANDS = {
    "experiment": ("ndtree.experiment",
                   "Theorem 10: tree-triangulation length vs MST length, over d, n, "
                   "distributions and modes"),
    "compare3d": ("ndtree.experiment.compare3d",
                  "3-D: octree triangulations vs scipy Delaunay and pytetwild (fTetWild) on a "
                  "mesh's vertices"),
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m ndtree``, one subparser per :data:`SUBCOMMANDS` entry.

    Returns
    -------
    argparse.ArgumentParser
        A subcommand is required; each subcommand module's ``configure_parser``
        adds its options.
    """
    parser = argparse.ArgumentParser(
        prog="python -m ndtree",
        description="ndtree: balanced 2^d-trees, their conforming triangulations and "
                    "exact EMSTs (Eppstein, Approximating the Minimum Weight Steiner "
                    "Triangulation).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text)
        importlib.import_module(module).configure_parser(p)
    return parser


def main(argv=None) -> int:
    """Parse ``argv`` and run the chosen subcommand.

    Parameters
    ----------
    argv : list of str or None
        The arguments after ``python -m ndtree``; ``None``: ``sys.argv[1:]``.

    Returns
    -------
    int
        The subcommand's exit status.
    """
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
