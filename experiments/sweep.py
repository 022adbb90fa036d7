"""`sweep run`: put the planned points in DIR/points/<key>/, run the unfinished ones, write the summary.

    code = run_sweep(load_plan("exp.yaml"), "results/exp", jobs=2)

Complete points (a readable DONE marker) are skipped, so a sweep killed at any moment resumes where it
stopped: an unfinished point directory is removed and its point redone. One `sweep run` per DIR at a
time (DIR/.sweep.lock).
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape

from . import points
from .config import Plan, select
from .errors import ConfigError
from .executors import Job, make_executor
from .progress import SweepProgress, final_table, make_console
from .provenance import now
from .storage import write_json_atomic
from .summary import BAD, SWEEP_FILE, final_status, load_meta, table, write_summary

LOCK = ".sweep.lock"


def _lock(out: Path):
    fh = open(out / LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise ConfigError("another `sweep run` is using this directory", where=str(out)) from None
    return fh


def point_config(plan: Plan, p: Any, threads: int | None, arch: str = "cpu") -> dict:
    """What a point worker needs (config.json): the resolved scene, record, metrics, threads."""
    return {"key": p.key, "experiment": plan.name, "point": p.values, "label": p.label, "scene": p.scene,
            "scene_file": plan.scene_file, "record": plan.record, "metrics": plan.metric_specs, "arch": arch,
            "threads": threads}


def run_sweep(plan: Plan, out: str | os.PathLike, *, jobs: int = 1, executor: str = "local",
              address: str | None = None, only: Mapping[str, Any] | None = None, retry_failed: bool = False,
              console: Console | None = None, plot: bool = True) -> int:
    """Run the plan's unfinished points into `out`; 0 if every selected point ended ok (or diverged as
    expected), else 1."""
    console = console or make_console()
    if jobs < 1:
        raise ConfigError(f"must be >= 1, got {jobs}", where="--jobs")
    selected = select(plan, only or {})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        meta = {**plan.to_dict(), "updated": now()}
        write_json_atomic(out / SWEEP_FILE, meta)
        ex = make_executor(executor, jobs, address)
        todo, skipped = [], 0
        for p in selected:
            pdir = points.point_dir(out, p.key)
            done = points.read_done(pdir)
            if done is not None and not (retry_failed and done.get("status") in ("failed", "diverged")):
                skipped += 1
                continue
            points.prepare(pdir, point_config(plan, p, ex.threads))
            todo.append(Job(key=p.key, dir=pdir, label=p.label, values=p.values))
        threads = f"{ex.threads} Taichi thread(s) each" if ex.threads else "threads set per worker"
        console.print(f"[bold]{plan.name}[/]: {len(plan.points)} points, {len(selected)} selected, "
                      f"{skipped} already done, {len(todo)} to run on {ex.name} ({jobs} at once, {threads}) "
                      f"-> {out}", highlight=False, soft_wrap=True)
        for w in plan.warnings:
            console.print(f"[yellow]scene warning:[/] {escape(w)}", highlight=False)
        expected = {p.key: p.expected for p in plan.points}
        metric_cols = [m.column for m in plan.experiment.metrics]
        if todo:
            with SweepProgress(len(todo), metric_cols, console) as prog:
                ex.run(todo, prog.started,
                       lambda job, done: prog.finished(job, done, final_status(done, expected[job.key]),
                                                       expected[job.key]))
        write_summary(out, meta)
        df = table(out, load_meta(out))
        keys = {p.key for p in selected}
        df_sel = df[df["point"].isin(keys)]
        cols = [c for c in df.columns if c not in (*plan.aliases, "status", "wall_time", "substeps",
                                                   "diverged_check", "diverged_time", "point", "message")]
        final_table(df_sel, plan.aliases, cols[:6], console, title=f"{plan.name} ({out})")
        bad = df_sel[df_sel["status"].isin(BAD)]
        counts = df_sel["status"].value_counts().to_dict()
        console.print("  ".join(f"{k}: {v}" for k, v in counts.items()) + f"   summary: {out / 'summary.csv'}",
                      highlight=False)
        if plot:  # the figures beside summary.csv, named on the last line
            from .figures import plot_after_run

            console.print(escape(plot_after_run(out)), highlight=False, soft_wrap=True)
        return 1 if len(bad) else 0
    finally:
        lock.close()
