"""`sweep run`: put the planned points in DIR/points/<key>/, run the unfinished ones, write the summary.

    code = run_sweep(load_plan("exp.yaml"), "results/exp", jobs=2)

Complete points (a readable DONE marker) are skipped, so a sweep killed at any moment resumes where it
stopped: an unfinished point directory is removed and its point redone. A complete point run by other
code (its code digest, experiments.code_digest, differs from this checkout's) is stale: it is redone,
or kept with `keep_stale`. One `sweep run` per DIR at a time (DIR/.sweep.lock).
"""

from __future__ import annotations

import fcntl
import os
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape

from . import points
from .batching import AUTO, AUTO_MAX, AUTO_PARTICLES, Unit, batch_group, parse_batch, plan_batches
from .code_digest import code_digest
from .config import Plan, select
from .cost import compile_key, estimate
from .errors import ConfigError
from .executors import Job, batch_job, cpu_count, make_executor
from .progress import SweepClock, SweepProgress, final_table, make_console
from .provenance import now
from .status import RETRIED
from .storage import write_json_atomic
from .summary import BAD, SWEEP_FILE, final_status, load_meta, table, write_summary
from .warm import DEFAULT_MAX_MEMORY, DEFAULT_MAX_POINTS

LOCK = ".sweep.lock"


def _preload(plot: bool) -> threading.Thread:
    """Import what the summary and the figures use on a thread while the points run, rather than after the
    last one, when a core would wait for it: xarray and its netCDF engine, the array libraries xarray
    imports at its first variable to know their types (dask, scipy.sparse: 650 modules, 0.5 s), the
    metrics, matplotlib (the summary's write asks dask for no scheduler: experiments.summary.write_dataset)."""
    def load() -> None:
        import h5netcdf  # noqa: F401
        import numpy as np
        import xarray

        from .metrics import load_all

        xarray.Variable("x", np.zeros(1))
        xarray.backends.list_engines()  # the engines' discovery, done at a first open or write
        load_all()
        if plot:
            from . import figures  # noqa: F401

    thread = threading.Thread(target=load, name="preload", daemon=True)
    thread.start()
    return thread


def _lock(out: Path):
    fh = open(out / LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise ConfigError("another `sweep run` is using this directory", where=str(out)) from None
    return fh


def _finished(pdir: Path, retry_failed: bool) -> bool:
    done = points.read_done(pdir)
    return done is not None and not (retry_failed and done.get("status") in RETRIED)


def _split_stale(selected: list, out: Path, retry_failed: bool, code: str) -> tuple[list, list]:
    """(points to run, finished points that other code ran)."""
    todo, stale = [], []
    for p in selected:
        pdir = points.point_dir(out, p.key)
        if not _finished(pdir, retry_failed):
            todo.append(p)
        elif points.stale(pdir, code):
            stale.append(p)
    return todo, stale


def _say_stale(stale: list, out: Path, code: str, keep: bool, console: Console) -> None:
    for p in stale:
        was = points.stored_code(points.point_dir(out, p.key)) or "unknown code"
        what = "kept (--keep-stale)" if keep else "rerunning it (--keep-stale keeps it)"
        console.print(f"[yellow]stale[/] point {p.key} ({escape(p.label)}): run by other code ({was}, now {code}); "
                      f"{what}", highlight=False, soft_wrap=True)


def point_config(plan: Plan, p: Any, threads: int | None, arch: str = "cpu") -> dict:
    """What a point worker needs (config.json): the resolved scene, record, metrics, threads, and the code
    digest of the code that runs it."""
    return {"key": p.key, "code": code_digest(), "experiment": plan.name, "point": p.values, "label": p.label,
            "scene": p.scene, "scene_file": plan.scene_file, "record": plan.record, "metrics": plan.metric_specs,
            "arch": arch, "threads": threads, "checkpoint": plan.experiment.checkpoint.model_dump()}


def _batch_jobs(todo: list[Job], batches: list[list[str]]) -> list[Job]:
    """The jobs to run: a point job for a batch of one, else a batch job of its points (experiments.executors)."""
    by_key = {j.key: j for j in todo}
    return [by_key[b[0]] if len(b) == 1 else batch_job([by_key[k] for k in b]) for b in batches]


def _batch_words(batch: int | str, batches: list[list[str]]) -> str:
    """The batch size chosen, for the line `sweep run` starts with."""
    if batch == 1:
        return "batch size 1 (no batches)"
    if not batches:
        return f"--batch {batch}"
    largest = max((len(b) for b in batches), default=0)
    rule = (f"; --batch auto: ~{AUTO_PARTICLES:,} particles a batch, at most {AUTO_MAX}, at most a job slot's "
            "share of the work" if batch == AUTO else "")
    return f"batch size {largest} ({len(batches)} batch(es) of up to {largest} points{rule})"


def default_jobs(n_points: int, cpus: int | None = None) -> int:
    """Points run at once by default: one per core (at most one per point). Measured on 2 cores: two points
    with one Taichi thread each finish a sweep faster than one point at a time on two threads (the
    benchmark in benchmarks/sweep_overhead.py)."""
    return max(1, min(cpus or cpu_count(), n_points))


def run_sweep(plan: Plan, out: str | os.PathLike, *, jobs: int | None = None, executor: str = "local",
              address: str | None = None, only: Mapping[str, Any] | None = None, retry_failed: bool = False,
              console: Console | None = None, threads: int | None = None, isolation: str = "warm",
              timeout: float | None = None, max_points: int = DEFAULT_MAX_POINTS,
              max_memory: int = DEFAULT_MAX_MEMORY, plot: bool = True, keep_stale: bool = False,
              batch: int | str = 1, arch: str = "cpu", started: float | None = None,
              spares: list | None = None) -> int:
    """Run the plan's unfinished points into `out`; 0 if every selected point ended ok (or diverged as
    expected), else 1. `jobs` (default: one per core, at most one per point or batch) points run at once
    with `threads` Taichi threads each (default: cores // jobs); `batch` (an int, or "auto": see
    experiments.batching) points of one structure run together as one batch; see experiments.executors
    for the rest. Points finished by other code (stale) are run again unless `keep_stale`. `started`
    (time.monotonic(), default: this call) is where the closing time line's wall begins. `spares`: warm
    workers prestarted for this sweep (experiments.warm.prestart), used by the local executor's first slots
    and stopped by it otherwise."""
    started = time.monotonic() if started is None else started
    console = console or make_console()
    batch = parse_batch(batch)
    for name, value in (("--jobs", jobs), ("--threads", threads), ("--max-points", max_points)):
        if value is not None and value < 1:
            raise ConfigError(f"must be >= 1, got {value}", where=name)
    if timeout is not None and timeout <= 0:
        raise ConfigError(f"must be > 0 seconds, got {timeout}", where="--timeout")
    selected = select(plan, only or {})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    ex = None
    try:
        code = code_digest()
        meta = {**plan.to_dict(), "code": code, "updated": now()}
        write_json_atomic(out / SWEEP_FILE, meta)
        todo_points, stale = _split_stale(selected, out, retry_failed, code)
        _say_stale(stale, out, code, keep_stale, console)
        if not keep_stale:
            rerun = {p.key for p in [*todo_points, *stale]}
            todo_points = [p for p in selected if p.key in rerun]
        skipped = len(selected) - len(todo_points)
        chosen = "" if jobs else " (default: one per core)"
        estimates = {p.key: estimate(p.scene) for p in todo_points}
        units = [Unit(p.key, estimates[p.key].work, estimates[p.key].particles,
                      batch_group(p.scene, estimates[p.key].particles)) for p in todo_points]
        batches = plan_batches(units, batch, slots=jobs or default_jobs(len(todo_points)), arch=arch)
        jobs = jobs or default_jobs(len(batches))
        ex = make_executor(executor, jobs, address, threads=threads, isolation=isolation, timeout=timeout,
                           max_points=max_points, max_memory=max_memory, spares=spares)
        todo = []
        for p in todo_points:
            pdir = points.point_dir(out, p.key)
            problem = points.damage(pdir)
            if problem is not None:
                console.print(f"[red]damaged[/] point {p.key} ({escape(p.label)}): {escape(problem)}; redoing it",
                              highlight=False, soft_wrap=True)
            points.prepare(pdir, point_config(plan, p, ex.threads, arch))
            todo.append(Job(key=p.key, dir=pdir, label=p.label, values=p.values, cost=estimates[p.key].work,
                            group=compile_key(p.scene)))
        units_to_run = _batch_jobs(todo, batches)
        n_threads = f"{ex.threads} Taichi thread(s) each" if ex.threads else "threads set per worker"
        console.print(f"[bold]{plan.name}[/]: {len(plan.points)} points, {len(selected)} selected, "
                      f"{skipped} already done, {len(todo)} to run on {ex.name} ({jobs} at once{chosen}, "
                      f"{n_threads}, {isolation} workers, {_batch_words(batch, batches)}) -> {out}",
                      highlight=False, soft_wrap=True)
        for w in plan.warnings:
            console.print(f"[yellow]scene warning:[/] {escape(w)}", highlight=False)
        expected = {p.key: p.expected for p in plan.points}
        metric_cols = [m.column for m in plan.experiment.metrics]
        clock = SweepClock(jobs, started)
        preload: list[threading.Thread] = []
        if todo:
            with SweepProgress(len(todo), metric_cols, console) as prog:
                # the preload begins once the first units are handed out: its imports hold the interpreter's
                # lock, which handing them out needs
                first, handed = min(jobs, len(units_to_run)), [0]

                def started(job: Job) -> None:
                    prog.started(job)
                    handed[0] += 1
                    if handed[0] >= first and not preload:
                        preload.append(_preload(plot))

                def finished(job: Job, done: dict) -> None:
                    clock.add(done)
                    prog.finished(job, done, final_status(done, expected[job.key]), expected[job.key])

                ex.run(units_to_run, started, finished)
        for thread in preload:
            thread.join()  # (done long before, unless the points took under a second)
        write_summary(out, meta)
        df = table(out, load_meta(out))
        keys = {p.key for p in selected}
        df_sel = df[df["point"].isin(keys)]
        cols = [c for c in df.columns if c not in (*plan.aliases, "status", "wall_time", "step_time", "substeps",
                                                   "diverged_check", "diverged_time", "point", "message")]
        final_table(df_sel, plan.aliases, cols[:6], console, title=f"{plan.name} ({out})")
        bad = df_sel[df_sel["status"].isin(BAD)]
        counts = df_sel["status"].value_counts().to_dict()
        console.print("  ".join(f"{k}: {v}" for k, v in counts.items()) + f"   summary: {out / 'summary.csv'}",
                      highlight=False)
        if plot:  # the figures beside summary.csv, named on a line of their own
            from .figures import plot_after_run

            t_fig = time.monotonic()
            console.print(escape(plot_after_run(out)), highlight=False, soft_wrap=True)
            clock.figures = time.monotonic() - t_fig
        ex.wait_closed()  # the workers' exits, begun at the end of the points, overlapped all of the above
        if todo:  # last: where the command's time went, the figures included
            console.print(clock.line(), highlight=False, soft_wrap=True)
        return 1 if len(bad) else 0
    finally:
        if ex is not None:  # (an error after the points: their workers are still waited for)
            ex.wait_closed()
        for w in spares or []:  # prestarted workers no slot took (nothing to run, fewer jobs, other executors)
            w.kill()
        lock.close()
