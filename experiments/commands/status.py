"""`sweep status DIR`: how far a sweep got (counts per status and one row per point)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("status", help="show the state of a sweep directory", description=__doc__)
    p.add_argument("dir", metavar="DIR", help="sweep results directory")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..progress import final_table, make_console
    from ..summary import FIXED, TRAILING, load_meta, table

    meta = load_meta(args.dir)
    df = table(args.dir, meta)
    console = make_console(stderr=False)
    counts = df["status"].value_counts().to_dict()
    console.print(f"[bold]{meta['name']}[/] ({args.dir}): {len(df)} points; "
                  + ", ".join(f"{k} {v}" for k, v in counts.items()), highlight=False)
    metric_cols = [c for c in df.columns if c not in (*meta["aliases"], *FIXED, *TRAILING)]
    final_table(df, meta["aliases"], metric_cols[:6], console)
    return 0
