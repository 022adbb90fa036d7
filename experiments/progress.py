"""What `sweep run` shows: one overall progress bar with ETA, one line per finished point, a final table."""

from __future__ import annotations

import json
import math
import time
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from . import points
from .status import BAD, EXPECTED, OK
from .storage import read_json

STYLE = {OK: "green", EXPECTED: "yellow", "diverged": "red", "failed": "bold red", "pending": "dim",
         "running": "cyan"}
KEY_METRICS = 3


def make_console(stderr: bool = True) -> Console:
    """A rich console; when the output is not a terminal, wide enough that tables are not squeezed."""
    c = Console(stderr=stderr)
    if not c.is_terminal:
        c = Console(stderr=stderr, width=200)
    return c


def fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def styled(status: str) -> str:
    return f"[{STYLE.get(status, 'white')}]{status}[/]"


# The bar's redraws a second: rich's default 10 cost the sweep's process 0.7 s of CPU over the main job's 50 s
# in a terminal, taken from the points' workers on a machine with a core per worker; its clock shows seconds.
REFRESH_PER_SECOND = 2


class SweepProgress:
    """Context manager around rich.Progress; `finished(job, done, status)` prints the point's line."""

    def __init__(self, total: int, key_metrics: list[str], console: Console | None = None):
        self.console = console or make_console()
        self.key_metrics = key_metrics[:KEY_METRICS]
        self.progress = Progress(TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("ETA"),
                                 TimeRemainingColumn(), console=self.console, transient=False,
                                 refresh_per_second=REFRESH_PER_SECOND)
        self.task = self.progress.add_task("points", total=total)

    def __enter__(self) -> SweepProgress:
        self.progress.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.progress.stop()

    def started(self, job: Any) -> None:
        pass

    def finished(self, job: Any, done: dict, status: str, expected: bool = False) -> None:
        try:
            m = read_json(job.dir / points.METRICS).get("metrics") or {}
        except (OSError, json.JSONDecodeError):
            m = {}
        parts = [f"{k}={fmt(m[k])}" for k in self.key_metrics if k in m]
        msg = ""
        if status in BAD or status == EXPECTED:
            msg = (done.get("message") or "").splitlines()[0][:160] if done.get("message") else ""
        elif expected:
            msg = "divergence was expected but did not happen"
        wall = done.get("wall_time")
        self.progress.console.print(
            f"{styled(status)}  {escape(job.label)}  [dim]{fmt(wall)} s[/]  {escape('  '.join(parts))}"
            + (f"  [dim]{escape(msg)}[/]" if msg else ""), highlight=False, soft_wrap=True)
        self.progress.advance(self.task)


class SweepClock:
    """Where a sweep's time went: `add(done)` per finished point, `line()` at the end."""

    def __init__(self, jobs: int, started: float | None = None):
        """`started`: time.monotonic() at the command's start (default now), so the wall holds the sweep's
        planning and its figures as well as its points."""
        self.jobs, self.t0 = max(1, int(jobs)), time.monotonic() if started is None else float(started)
        self.points, self.stepping, self.point_wall = 0, 0.0, 0.0
        self.figures = None  # s spent drawing the figures, once drawn

    def add(self, done: dict) -> None:
        self.points += 1
        self.stepping += float(done.get("step_time") or 0.0)
        self.point_wall += float(done.get("wall_time") or 0.0)

    def summary(self) -> dict:
        """wall (s), stepping share of jobs x wall, overhead per point (s): (jobs x wall - stepping) / points."""
        wall = time.monotonic() - self.t0
        slots = self.jobs * wall
        return {"wall": wall, "jobs": self.jobs, "points": self.points, "stepping": self.stepping,
                "stepping_share": self.stepping / slots if slots > 0 else math.nan,
                "overhead_per_point": (slots - self.stepping) / self.points if self.points else math.nan}

    def line(self) -> str:
        s = self.summary()
        figures = f", {self.figures:.1f} s of it drawing the figures" if self.figures is not None else ""
        return (f"time: {s['wall']:.1f} s wall for {s['points']} points on {s['jobs']} job(s){figures}; "
                f"stepping {100 * s['stepping_share']:.0f} % (sum of step_time / (jobs x wall)); "
                f"overhead {s['overhead_per_point']:.2f} s per point")


def final_table(df: Any, aliases: list[str], metric_cols: list[str], console: Console, title: str = "") -> None:
    t = Table(title=title or None, show_lines=False)
    for a in aliases:
        t.add_column(a, justify="right")
    t.add_column("status")
    t.add_column("wall (s)", justify="right")
    t.add_column("substeps", justify="right")
    for c in metric_cols:
        t.add_column(c, justify="right")
    for _, row in df.iterrows():
        sub = row["substeps"]
        t.add_row(*[escape(fmt(row[a])) for a in aliases], styled(row["status"]), fmt(row["wall_time"]),
                  "-" if sub is None or str(sub) == "<NA>" else str(int(sub)), *[fmt(row[c]) for c in metric_cols])
    console.print(t)
