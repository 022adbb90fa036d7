"""`sweep plot DIR`: draw a stored sweep: one PNG per metric against the swept axes and a contact sheet of
the recorded snapshots, written next to DIR/summary.csv.

    sweep plot results/youngs_modulus
    sweep plot results/particle_count-quick --no-sheet
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="figures of a stored sweep (metrics against axes, snapshot sheet)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", metavar="DIR", help="sweep directory (written by `sweep run`)")
    p.add_argument("--no-sheet", action="store_true", help="metric figures only, no snapshot contact sheet")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..figures import describe, plot_sweep

    paths = plot_sweep(args.dir, sheet=not args.no_sheet)
    print(describe(paths))
    return 0
