"""`sweep run CONFIG`: run an experiment's sweep (skipping complete points) and summarise it."""

from __future__ import annotations

import argparse

from ..errors import ConfigError
from ..overrides import parse_sets


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run an experiment sweep", description=__doc__)
    p.add_argument("config", help="experiment YAML file")
    p.add_argument("--out", metavar="DIR", help="results directory (default results/<name>[-<profile>])")
    p.add_argument("--jobs", "-j", type=int, default=1, metavar="N", help="points run at once (default 1)")
    p.add_argument("--profile", metavar="P", help="apply the experiment's profile P")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="override an experiment key (scene.<path> for a scene key); repeatable")
    p.add_argument("--executor", choices=("local", "dask"), default=None,
                   help="local subprocesses (default) or dask.distributed")
    p.add_argument("--address", metavar="ADDR", help="dask scheduler address, e.g. tcp://host:8786 (implies dask)")
    p.add_argument("--only", action="append", default=[], metavar="ALIAS=VALUE",
                   help="run only the points with this axis value; repeatable (all must match)")
    p.add_argument("--retry-failed", action="store_true", help="rerun points that failed or diverged")
    p.add_argument("--no-plot", action="store_true", help="skip the figures (`sweep plot DIR` draws them later)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..config import load_plan
    from ..sweep import run_sweep

    executor = args.executor or ("dask" if args.address else "local")
    if args.address and executor != "dask":
        raise ConfigError("--address needs --executor dask", where="--address")
    if args.jobs < 1:
        raise ConfigError(f"must be >= 1, got {args.jobs}", where="--jobs")
    only = {k: v for k, v in parse_sets([s for s in args.only]).items()} if args.only else {}
    plan = load_plan(args.config, profile=args.profile, sets=parse_sets(args.sets))
    return run_sweep(plan, args.out or plan.default_out(), jobs=args.jobs, executor=executor,
                     address=args.address, only=only, retry_failed=args.retry_failed,
                     plot=not args.no_plot)
