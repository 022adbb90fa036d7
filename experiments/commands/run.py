"""`sweep run CONFIG`: run an experiment's sweep (skipping complete points) and summarise it."""

from __future__ import annotations

import argparse
import time

from ..batching import ARCHES, parse_batch
from ..errors import ConfigError
from ..overrides import parse_sets
from ..warm import DEFAULT_MAX_MEMORY, DEFAULT_MAX_POINTS, ISOLATIONS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run an experiment sweep", description=__doc__)
    p.add_argument("config", help="experiment YAML file")
    p.add_argument("--out", metavar="DIR", help="results directory (default results/<name>[-<profile>])")
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="points run at once (default: one per core, at most one per point)")
    p.add_argument("--threads", type=int, default=None, metavar="T",
                   help="Taichi threads per point (default: cores // jobs)")
    p.add_argument("--isolation", choices=ISOLATIONS, default="warm",
                   help="warm: long-lived workers run point after point with Taichi kept warm (default); "
                        "process: one fresh process per point")
    p.add_argument("--arch", choices=ARCHES, default="cpu",
                   help="where Taichi runs the points: cpu (default) or a GPU backend (cuda, gpu, vulkan, metal)")
    p.add_argument("--batch", default="1", metavar="N|auto",
                   help="run up to N points of one compiled structure together as one batch (default 1: none); "
                        "auto: a size for the device (CPU: ~50k particles a batch, at most 16)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="kill a point running longer than S seconds and record it failed (timeout)")
    p.add_argument("--max-points", type=int, default=DEFAULT_MAX_POINTS, metavar="N",
                   help=f"recycle a warm worker after N points (default {DEFAULT_MAX_POINTS})")
    p.add_argument("--max-memory", type=float, default=DEFAULT_MAX_MEMORY / 2**20, metavar="MB",
                   help=f"recycle a warm worker whose resident memory passed MB megabytes "
                        f"(default {DEFAULT_MAX_MEMORY // 2**20})")
    p.add_argument("--profile", metavar="P", help="apply the experiment's profile P")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="override an experiment key (scene.<path> for a scene key); repeatable")
    p.add_argument("--executor", choices=("local", "dask"), default=None,
                   help="local subprocesses (default) or dask.distributed")
    p.add_argument("--address", metavar="ADDR", help="dask scheduler address, e.g. tcp://host:8786 (implies dask)")
    p.add_argument("--only", action="append", default=[], metavar="ALIAS=VALUE",
                   help="run only the points with this axis value; repeatable (all must match)")
    p.add_argument("--retry-failed", action="store_true", help="rerun points that failed or diverged")
    p.add_argument("--keep-stale", action="store_true",
                   help="keep finished points that other code ran (another code digest) instead of rerunning them")
    p.add_argument("--force", action="store_true",
                   help="run points estimated at more substeps than the limit (a stiffness that runs for hours)")
    p.add_argument("--no-plot", action="store_true", help="skip the figures (`sweep plot DIR` draws them later)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    started = time.monotonic()  # the time line's wall: planning, points and figures
    executor = args.executor or ("dask" if args.address else "local")
    n = _prestarted(args, executor)
    from ..forked_workers import can_fork
    from ..warm import prestart  # not via executors: its imports would hold the workers back 0.4 s

    fork = n > 0 and can_fork()  # asked before any import starts a thread
    spares = [] if fork else prestart(n, fork=False)  # fresh interpreters: their imports overlap the planning
    try:
        return _run(args, executor, started, spares, n if fork else 0)
    finally:  # those the sweep did not take (bad input, nothing to run, fewer points than workers)
        for w in spares:
            w.kill()


def _prestarted(args: argparse.Namespace, executor: str) -> int:
    """How many warm workers to start before the points are handed out: one per job (--jobs, else one per
    core) for the local executor's warm workers running several points at once; else none."""
    from ..warm import cpu_count

    jobs = args.jobs if args.jobs is not None else cpu_count()
    if executor != "local" or args.isolation != "warm" or jobs < 2 or cpu_count() < 2:
        return 0
    return jobs


def _run(args: argparse.Namespace, executor: str, started: float, spares: list, fork: int) -> int:
    """The sweep; `fork`: workers to fork once the plan is made (bad input reported before their imports:
    planning first costs nothing, its imports are theirs too)."""
    from ..config import load_plan
    from ..resources import check_output_dir
    from ..sweep import run_sweep

    if args.address and executor != "dask":
        raise ConfigError("--address needs --executor dask", where="--address")
    for name, value in (("--jobs", args.jobs), ("--threads", args.threads), ("--max-points", args.max_points)):
        if value is not None and value < 1:
            raise ConfigError(f"must be >= 1, got {value}", where=name)
    for name, value in (("--timeout", args.timeout), ("--max-memory", args.max_memory)):
        if value is not None and not value > 0:
            raise ConfigError(f"must be > 0, got {value}", where=name)
    batch = parse_batch(args.batch)
    only = {k: v for k, v in parse_sets([s for s in args.only]).items()} if args.only else {}
    plan = load_plan(args.config, profile=args.profile, sets=parse_sets(args.sets), force=args.force)
    out = args.out or plan.default_out()
    check_output_dir(out, where="--out" if args.out else f"--out (default from name {plan.name!r})")
    if fork:
        from ..warm import prestart

        spares.extend(prestart(fork, fork=True))
    return run_sweep(plan, out, jobs=args.jobs, executor=executor,
                     address=args.address, only=only, retry_failed=args.retry_failed, threads=args.threads,
                     isolation=args.isolation, timeout=args.timeout, max_points=args.max_points,
                     max_memory=int(args.max_memory * 2**20), plot=not args.no_plot,
                     keep_stale=args.keep_stale, batch=batch, arch=args.arch, started=started, spares=spares)
