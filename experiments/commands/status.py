"""`sweep status DIR [--verify]`: how far a sweep got (counts per status and one row per point).

Finished points are checked against their DONE record (file sizes and modification times; with
`--verify` the sha256 of every file too); a point that fails the check is shown as `damaged`, with the
reason, and `sweep run` redoes it. A finished point run by other code than this checkout's (its code
digest differs, see experiments.code_digest) is shown as `stale`; `sweep run` reruns it unless
`--keep-stale`. The exit code is 1 when any point is damaged or stale."""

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
            out[p["key"]] = f"{problem}; `sweep run` redoes it"
    return out


def stale_points(sweep_dir: str, meta: dict, code: str, skip: set[str]) -> dict[str, str]:
    """{point key: why} for the finished points (not in `skip`) that other code ran."""
    from .. import points

    out = {}
    for p in meta["points"]:
        pdir = points.point_dir(sweep_dir, p["key"])
        if p["key"] not in skip and points.read_done(pdir) is not None and points.stale(pdir, code):
            out[p["key"]] = (f"run by other code ({points.stored_code(pdir) or 'unknown code'}, now {code}); "
                             "`sweep run` reruns it (--keep-stale keeps it)")
    return out


def report(problems: dict[str, str], what: str, meta: dict, console) -> None:
    labels = {p["key"]: ", ".join(f"{k}={v}" for k, v in p["values"].items()) for p in meta["points"]}
    style = "red" if what == "damaged" else "yellow"
    for key, problem in problems.items():
        console.print(f"[{style}]{what}[/] point {key} ({labels.get(key, '')}): {problem}", highlight=False,
                      soft_wrap=True)


def main(args: argparse.Namespace) -> int:
    from ..code_digest import code_digest
    from ..progress import final_table, make_console
    from ..status import DAMAGED, STALE
    from ..summary import FIXED, TRAILING, load_meta, table

    meta = load_meta(args.dir)
    df = table(args.dir, meta)
    damaged = damaged_points(args.dir, meta, full=args.verify)
    stale = stale_points(args.dir, meta, code_digest(), set(damaged))
    df.loc[df["point"].isin(list(damaged)), "status"] = DAMAGED
    df.loc[df["point"].isin(list(stale)), "status"] = STALE
    console = make_console(stderr=False)
    counts = df["status"].value_counts().to_dict()
    console.print(f"[bold]{meta['name']}[/] ({args.dir}): {len(df)} points; "
                  + ", ".join(f"{k} {v}" for k, v in counts.items()), highlight=False)
    report(damaged, DAMAGED, meta, console)
    report(stale, STALE, meta, console)
    metric_cols = [c for c in df.columns if c not in (*meta["aliases"], *FIXED, *TRAILING)]
    final_table(df, meta["aliases"], metric_cols[:6], console)
    return 1 if damaged or stale else 0
