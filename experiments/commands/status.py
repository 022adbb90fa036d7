"""`sweep status DIR [--verify]`: how far a sweep got (counts per status and one row per point).

Finished points are checked against their DONE record (file sizes and modification times; with
`--verify` the sha256 of every file too); a point that fails the check is shown as `damaged`, with the
reason, and `sweep run` redoes it."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("status", help="show the state of a sweep directory", description=__doc__)
    p.add_argument("dir", metavar="DIR", help="sweep results directory")
    p.add_argument("--verify", action="store_true",
                   help="also compare the checksum of every file of every finished point (reads them all)")
    p.set_defaults(func=main)


def damaged_points(sweep_dir: str, meta: dict, *, full: bool = False) -> dict[str, str]:
    """{point key: what is wrong} for the finished points whose files no longer match their DONE record."""
    from .. import points

    out = {}
    for p in meta["points"]:
        problem = points.damage(points.point_dir(sweep_dir, p["key"]), full=full)
        if problem is not None:
            out[p["key"]] = problem
    return out


def report_damaged(damaged: dict[str, str], meta: dict, console) -> None:
    labels = {p["key"]: ", ".join(f"{k}={v}" for k, v in p["values"].items()) for p in meta["points"]}
    for key, problem in damaged.items():
        console.print(f"[red]damaged[/] point {key} ({labels.get(key, '')}): {problem}; `sweep run` redoes it",
                      highlight=False, soft_wrap=True)


def main(args: argparse.Namespace) -> int:
    from ..progress import final_table, make_console
    from ..summary import DAMAGED, FIXED, TRAILING, load_meta, table

    meta = load_meta(args.dir)
    df = table(args.dir, meta)
    damaged = damaged_points(args.dir, meta, full=args.verify)
    df.loc[df["point"].isin(list(damaged)), "status"] = DAMAGED
    console = make_console(stderr=False)
    counts = df["status"].value_counts().to_dict()
    console.print(f"[bold]{meta['name']}[/] ({args.dir}): {len(df)} points; "
                  + ", ".join(f"{k} {v}" for k, v in counts.items()), highlight=False)
    report_damaged(damaged, meta, console)
    metric_cols = [c for c in df.columns if c not in (*meta["aliases"], *FIXED, *TRAILING)]
    final_table(df, meta["aliases"], metric_cols[:6], console)
    return 1 if damaged else 0
