"""`sweep collect DIR`: rebuild the metrics table from the point directories (refreshing DIR/summary.csv and
DIR/metrics.nc) and write it as csv, parquet or netcdf to --output, or print the csv."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ConfigError

DEFAULT_NAMES = {"parquet": "summary.parquet", "netcdf": "metrics.nc"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("collect", help="write or print the metrics table of a sweep", description=__doc__)
    p.add_argument("dir", metavar="DIR", help="sweep results directory")
    p.add_argument("--format", choices=("csv", "parquet", "netcdf"), default="csv",
                   help="csv (default), parquet (one row per point) or netcdf (the sweep axes as dimensions)")
    p.add_argument("--output", "-o", metavar="FILE",
                   help="file to write (default: print csv; parquet/netcdf go to DIR/summary.parquet, DIR/metrics.nc)")
    p.add_argument("--recompute-metrics", action="store_true",
                   help="evaluate the metrics again on every finished run.nc (after a metric changed); "
                        "no simulation is rerun")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..progress import make_console
    from ..status import DAMAGED
    from ..summary import dataset, load_meta, table, write_dataset, write_summary
    from .status import damaged_points, report

    meta = load_meta(args.dir)
    report(damaged_points(args.dir, meta), DAMAGED, meta, make_console(stderr=True))
    if args.recompute_metrics:
        from .. import points
        from ..runner import recompute_metrics

        n = sum(recompute_metrics(points.point_dir(args.dir, p["key"])) for p in meta["points"])
        print(f"metrics recomputed for {n} point(s)", file=sys.stderr)
    write_summary(args.dir, meta)
    df = table(args.dir, meta)
    out = Path(args.output) if args.output else None
    if out is None and args.format == "csv":
        df.to_csv(sys.stdout, index=False)
        return 0
    out = out or Path(args.dir) / DEFAULT_NAMES[args.format]
    if out.parent and not out.parent.exists():
        raise ConfigError(f"folder {out.parent} does not exist", where="--output")
    if args.format == "csv":
        df.to_csv(out, index=False)
    elif args.format == "parquet":
        df.to_parquet(out, index=False)
    else:
        write_dataset(dataset(args.dir, meta, df), out)
    print(out)
    return 0
