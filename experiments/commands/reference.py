"""`sweep reference CONFIG`: run a sweep (finished points are reused) and compare its metrics with the
committed reference table; `--update` rewrites the reference and prints what changed; `--spread N` also
reruns the sweep over N sampling seeds and sets the tolerances from the measured spread."""

from __future__ import annotations

import argparse
import datetime as dt

from ..errors import ConfigError
from ..overrides import parse_sets


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reference", help="compare a sweep with its stored reference metrics (or update them)",
                       description=__doc__)
    p.add_argument("config", help="experiment YAML file")
    p.add_argument("--profile", metavar="P", default="quick", help="profile (default quick)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--out", metavar="DIR", help="results directory (default results/<name>-<profile>)")
    p.add_argument("--jobs", "-j", type=int, default=1, metavar="N")
    p.add_argument("--update", action="store_true", help="write the new table as the reference")
    p.add_argument("--spread", type=int, default=0, metavar="N",
                   help="with --update: run N seeds and derive the tolerances (4 sigma of the seed spread)")
    p.set_defaults(func=main)


def run_and_table(config: str, profile: str | None, sets: dict, out: str | None, jobs: int):
    from ..config import load_plan
    from ..summary import table
    from ..sweep import run_sweep

    plan = load_plan(config, profile=profile, sets=sets)
    out_dir = out or plan.default_out()
    run_sweep(plan, out_dir, jobs=jobs, executor="local", address=None, only={}, retry_failed=False)
    return plan, table(out_dir)


def main(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from .. import reference as ref

    if args.spread and not args.update:
        raise ConfigError("--spread needs --update", where="--spread")
    console = Console()
    sets = parse_sets(args.sets)
    plan, summary = run_and_table(args.config, args.profile, sets, args.out, args.jobs)
    aliases = plan.aliases
    new = ref.trim(summary, aliases)
    name = ref.reference_name(plan.name, args.profile)
    path = ref.reference_path(plan.name, args.profile)
    old = ref.read_reference(path) if path.is_file() or not args.update else None
    if args.update and args.spread > 1:
        spread_sets = dict(sets, repeats=args.spread)
        spread_plan, runs = run_and_table(args.config, args.profile, spread_sets,
                                          str(plan.default_out()) + "-spread", args.jobs)
        tol, per_point = ref.spread_tolerances(runs, spread_plan.aliases)
        source = (f"4 x the seed-to-seed standard deviation over {args.spread} sampling seeds, per point in "
                  f"{ref.per_point_path(plan.name, args.profile).name} (here the largest over the points), "
                  f"measured {dt.date.today().isoformat()}")
        ref.write_tolerances(name, tol, source)
        per_point.to_csv(ref.per_point_path(plan.name, args.profile), index=False)
        console.print(f"tolerances for {name} written to {ref.REFERENCE_DIR / ref.TOLERANCE_FILE}")
    tolerances = ref.load_tolerances(name)
    per_point = ref.read_per_point(plan.name, args.profile)
    diff = ref.compare(new, old, aliases, tolerances, per_point) if old is not None else None
    if diff is not None and len(diff):
        t = Table(title=f"{name}: differences from {path}")
        for c in diff.columns:
            t.add_column(c)
        for _, r in diff.iterrows():
            t.add_row(*[f"{v:.6g}" if isinstance(v, float) else str(v) for v in r.values],
                      style=None if r["ok"] else "red")
        console.print(t)
    elif diff is not None:
        console.print(f"{name}: identical to the reference {path}")
    if args.update:
        path.parent.mkdir(parents=True, exist_ok=True)
        new.to_csv(path, index=False)
        console.print(f"reference written: {path}")
        return 0
    bad = int((~diff["ok"]).sum()) if diff is not None and len(diff) else 0
    console.print(f"{bad} metric(s) out of tolerance" if bad else "all metrics within tolerance")
    return 1 if bad else 0
