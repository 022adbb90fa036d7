"""Where points run: `LocalExecutor` (worker processes on this machine) or `DaskExecutor` (tasks on a
dask.distributed cluster).

Isolation `warm` (the default): each slot is a long-lived `python -m experiments.worker --serve` that runs
point after point with the imports, the Taichi runtime and the compiled kernels kept warm (experiments.warm).
A worker that dies fails only the point it held (recorded with the signal or exit code) and is replaced; it
is recycled after `max_points` points or past `max_memory` bytes resident; a point running longer than
`timeout` s kills its worker and is recorded `failed (timeout)`. Points of one compiled structure go to the
same worker where possible, the longest first (experiments.cost). Isolation `process`: one fresh
`python -m experiments.worker POINT_DIR` per point. Either way `MPM_THREADS` is set so that the points
running at once share the cores.

A job may be a batch (`sweep run --batch N`, experiments.batching): a `Job` whose `members` are the point
jobs, sent to one worker as one unit (a warm worker's line, one process, one dask task), timed out as one
(every member not finished fails `failed (timeout)`); a worker that dies fails the members that had not
finished and the finished ones stay done. `finished(job, done)` is called for each point job.
"""

from __future__ import annotations

import fcntl
import os
import select
import shutil
import subprocess
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import points
from .errors import StorageError, disk_fault
from .provenance import now
from .storage import write_json_atomic, write_text_atomic
from .warm import (
    DEFAULT_MAX_MEMORY,
    DEFAULT_MAX_POINTS,
    ISOLATIONS,
    WarmWorker,
    cpu_count,
    exit_message,
    point_command,
    worker_env,
)

Started = Callable[["Job"], None]
Finished = Callable[["Job", dict], None]
LOG_TAIL = 4000
LOW_SPACE = 1 << 20  # bytes: a worker that died with less than this free on its disk died of a full disk


@dataclass
class Job:
    key: str
    dir: Path
    label: str
    values: dict = field(default_factory=dict)
    started: float = 0.0  # time.monotonic() when it started (or was submitted)
    cost: float = 0.0  # estimated work (experiments.cost): the longest start first
    group: str = ""  # compile key: jobs of one group share a warm worker's compiled kernels
    members: list[Job] = field(default_factory=list)  # a batch: its point jobs (run together in one worker)
    reported: set[str] = field(default_factory=set)  # keys of the members already finished (reported ended)

    @property
    def points(self) -> list[Job]:
        """The point jobs this job runs: its members (a batch), else itself."""
        return self.members or [self]

    @property
    def dirs(self) -> list[Path]:
        return [j.dir for j in self.points]


def batch_job(members: list[Job]) -> Job:
    """One job running `members` together (a batch): the first member's directory holds the worker's log."""
    first = members[0]
    return Job(key=f"batch-{first.key}", dir=first.dir, label="; ".join(j.label for j in members),
               cost=sum(j.cost for j in members), group=first.group, members=list(members))


def threads_per_point(jobs: int, cpus: int | None = None) -> int:
    """Taichi threads for each of `jobs` points running at once: max(1, cpus // jobs)."""
    return max(1, (cpus or cpu_count()) // max(1, jobs))


def log_tail(pdir: Path, n: int = LOG_TAIL) -> str:
    """The end of the point's log.txt (the worker's output)."""
    try:
        with open(pdir / points.LOG, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - n))
            return fh.read().decode(errors="replace")
    except OSError:
        return ""


def record_crash(pdir: Path, message: str, wall_time: float, log: Path | None = None) -> dict:
    """The worker process ended without writing DONE: record the point as failed (a full or failing disk
    stops the sweep instead, with the point left unfinished for the rerun). `log`: the point directory whose
    log.txt holds the worker's output (a batch's first point), default `pdir`."""
    tail = log_tail(log or pdir)
    if disk_fault(tail) or shutil.disk_usage(pdir).free < LOW_SPACE:
        raise StorageError(f"the disk failed while point {pdir.name} ran ({tail.strip().splitlines()[-1][-200:]})")
    try:
        write_text_atomic(pdir / points.ERROR, f"{message}\n\nworker output (tail):\n{tail}")
        done = {"status": "failed", "wall_time": wall_time, "substeps": 0, "frames": 0, "message": message,
                "divergence": None, "key": pdir.name, "finished": now()}
        write_json_atomic(pdir / points.METRICS, {**done, "metrics": {}})
        points.write_done(pdir, done)
    except OSError as err:
        if not disk_fault(err):
            raise
        points.clean_outputs(pdir)
        raise StorageError(f"the disk failed while recording point {pdir.name}: {err}") from None
    return done


def timeout_message(seconds: float, batch: bool = False) -> str:
    what = "the batch it ran in" if batch else "the point"
    return f"failed (timeout): {what} ran longer than --timeout {seconds:g} s; its worker was killed"


def finish_points(job: Job, message: str, finished: Finished) -> None:
    """The job's worker is done with it (answered, died or was killed): each point job not finished yet
    (`job.reported`) is finished with its DONE record, or, without one, recorded failed with `message`
    (record_crash)."""
    for point in job.points:
        if point.key in job.reported:
            continue
        done = points.read_done(point.dir) or record_crash(point.dir, message, time.monotonic() - job.started,
                                                           log=job.dir)
        finished(point, done)


def report_ended(job: Job, point_dir: str, finished: Finished) -> None:
    """A batch's worker says one of its points has ended (files written): finish that point job now."""
    for point in job.members:
        if point.key not in job.reported and Path(point.dir).resolve() == Path(point_dir):
            done = points.read_done(point.dir)
            if done is not None:
                job.reported.add(point.key)
                finished(point, done)


def final_reply(w: WarmWorker, job: Job, finished: Finished | None = None, timeout: float = 0.0) -> dict | None:
    """The worker's answer for its job if it has come (the lines of a batch's ended points before it are
    passed to `finished` on the way, or skipped without it)."""
    msg = w.reply(timeout=timeout)
    while msg is not None and "ended" in msg:
        if finished is not None:
            report_ended(job, msg["dir"], finished)
        msg = w.reply()
    return msg


def next_job(pending: list[Job], group: str | None) -> Job:
    """Take the next job from `pending` (sorted longest first): the longest one, unless the worker's own
    group (compiled kernels it holds) has one at least half as long."""
    pick = 0
    if group is not None:
        for k, job in enumerate(pending):
            if job.cost < 0.5 * pending[0].cost:
                break
            if job.group == group:
                pick = k
                break
    return pending.pop(pick)


def longest_first(jobs: list[Job]) -> list[Job]:
    return sorted(jobs, key=lambda j: -j.cost)


class LocalExecutor:
    """Run up to `jobs` points at once in worker processes of this process (see the module docstring)."""

    name = "local"

    def __init__(self, jobs: int = 1, threads: int | None = None, poll: float = 0.05, *,
                 isolation: str = "warm", timeout: float | None = None, max_points: int = DEFAULT_MAX_POINTS,
                 max_memory: int = DEFAULT_MAX_MEMORY, spares: list[WarmWorker] | None = None):
        if isolation not in ISOLATIONS:
            raise ValueError(f"isolation: must be one of {ISOLATIONS}, got {isolation!r}")
        self.jobs = max(1, int(jobs))
        self.threads = threads or threads_per_point(self.jobs)
        # a point's pool threads bound one per core (engine.cpu_pool) only where no other point runs beside it
        # (each would bind its threads to the same first cores)
        self.pin = self.jobs == 1 and self.threads <= cpu_count()
        self.poll = poll
        self.isolation, self.timeout = isolation, timeout
        self.max_points, self.max_memory = max(1, int(max_points)), int(max_memory)
        self.spares = spares if spares is not None else []  # prestarted warm workers (experiments.warm.prestart)
        self.leaving: list[WarmWorker] = []  # told to exit after the sweep, not waited for yet (`wait_closed`)

    def _worker(self, job: Job) -> WarmWorker:
        """A warm worker for a slot: a prestarted one if one is alive and fits (pool threads not bound to
        cores), else a fresh one."""
        while self.spares:
            w = self.spares.pop(0)
            if w.returncode is None and not self.pin:
                w.threads = self.threads
                return w
            w.kill()
        return WarmWorker(self.threads, job.dir / points.LOG, pin=self.pin)

    def _drop_spares(self) -> None:
        while self.spares:
            self.spares.pop().kill()

    def run(self, jobs: list[Job], started: Started, finished: Finished) -> None:
        try:
            if self.isolation == "process":
                self._drop_spares()
                self._run_processes(longest_first(jobs), started, finished)
            else:
                self._run_warm(longest_first(jobs), started, finished)
        finally:
            self._drop_spares()

    def _timed_out(self, job: Job) -> bool:
        return self.timeout is not None and time.monotonic() - job.started > self.timeout

    def _run_warm(self, pending: list[Job], started: Started, finished: Finished) -> None:
        slots: list[WarmWorker | None] = [None] * self.jobs
        try:
            while pending or any(w is not None and w.busy for w in slots):
                for i, w in enumerate(slots):
                    if pending and (w is None or not w.busy):
                        if w is not None and w.returncode is not None:  # died while idle
                            w.kill()
                            w = None
                        job = next_job(pending, w.group if w is not None else None)
                        if w is None:
                            w = slots[i] = self._worker(job)
                        w.group = job.group
                        w.send(job)
                        started(job)
                busy = [w for w in slots if w is not None and w.busy]
                if busy:
                    select.select(busy, [], [], self.poll)
                for i, w in enumerate(slots):
                    if w is not None and w.busy:
                        slots[i] = self._check_worker(w, pending, finished)
        finally:  # interrupted (or done): stop the workers; a held point stays unfinished
            for w in slots:  # an idle one exits on its own (Taichi writing its kernel cache, ~0.2 s) while the
                if w is not None:  # summary and figures are made: `wait_closed` waits for it then
                    if w.busy:
                        w.terminate()
                    else:
                        w.release()
                        self.leaving.append(w)

    def wait_closed(self) -> None:
        """Wait for the workers told to exit at the end of `run` (each killed after 10 s)."""
        while self.leaving:
            self.leaving.pop(0).close()

    def _check_worker(self, w: WarmWorker, pending: list[Job], finished: Finished) -> WarmWorker | None:
        """Look at a busy worker: finished, dead, timed out or still running. The worker, or None if gone."""
        job = w.job
        msg = final_reply(w, job, finished)
        if msg is None and w.returncode is not None:
            msg = final_reply(w, job, finished)  # it may have answered just before exiting
        if msg is not None:
            if msg.get("respawn"):  # needs another runtime (threads, arch, precision): a fresh worker
                w.close()
                pending.insert(0, job)
                return None
            finish_points(job, f"worker answered {msg.get('status', msg.get('statuses'))!r} without recording a "
                          "result", finished)
            if w.worn(self.max_points, self.max_memory):
                w.close()
                return None
            return w
        rc = w.returncode
        if rc is not None:
            w.kill()
            finish_points(job, exit_message(rc), finished)
            return None
        if self._timed_out(job):
            w.kill()
            finish_points(job, timeout_message(self.timeout, bool(job.members)), finished)
            return None
        return w

    def _run_processes(self, queue: list[Job], started: Started, finished: Finished) -> None:
        queue = list(queue)
        running: dict[str, tuple[Job, subprocess.Popen, Any]] = {}
        env = worker_env(self.threads, parent=os.getpid(), pin=self.pin)
        try:
            while queue or running:
                while queue and len(running) < self.jobs:
                    job = queue.pop(0)
                    log = open(job.dir / points.LOG, "ab")
                    job.started = time.monotonic()
                    proc = subprocess.Popen(point_command(*job.dirs), stdout=log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=env)
                    running[job.key] = (job, proc, log)
                    started(job)
                for key, (job, proc, log) in list(running.items()):
                    rc = proc.poll()
                    if rc is None and self._timed_out(job):
                        proc.kill()
                        proc.wait()
                        message = timeout_message(self.timeout, bool(job.members))
                    elif rc is None:
                        continue
                    else:
                        message = exit_message(rc)
                    log.close()
                    del running[key]
                    finish_points(job, message, finished)
                if running:
                    time.sleep(self.poll)
        finally:
            for job, proc, log in running.values():  # interrupted: stop the workers, leave the dirs unfinished
                proc.terminate()
            for job, proc, log in running.values():
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                log.close()


# ---------------------------------------------------------------------- dask
_WARM: dict[int | None, WarmWorker] = {}  # on a Dask worker: one warm engine process per thread count
_WARM_LOCK = threading.Lock()


def _dask_threads(threads: int | None) -> int:
    if threads is not None:
        return threads
    try:
        from distributed import get_worker

        per_worker = int(get_worker().state.nthreads)
    except Exception:
        per_worker = 1
    return threads_per_point(per_worker)


def _run_on_warm(job: Job, threads: int, max_points: int, max_memory: int) -> str:
    """Run the job (a point or a batch) in this Dask worker's warm engine process; why it did not record
    its points if it did not."""
    with _WARM_LOCK:
        for _ in range(2):  # a second try when the worker asked for a fresh runtime
            w = _WARM.get(threads)
            if w is None or w.returncode is not None:
                w = _WARM[threads] = WarmWorker(threads, job.dir / points.LOG, own_thread=True)
            w.send(job)
            msg = None
            while msg is None and w.returncode is None:
                msg = final_reply(w, job, timeout=0.5)
            msg = msg or final_reply(w, job)
            if msg is None:
                rc = w.returncode
                w.kill()
                del _WARM[threads]
                return exit_message(rc)
            if msg.get("respawn") or w.worn(max_points, max_memory):
                w.close()
                del _WARM[threads]
            if not msg.get("respawn"):
                return f"worker answered {msg.get('status', msg.get('statuses'))!r} without recording a result"
    return "no worker could take the point"


def _task_job(point_dirs: list[str]) -> Job:
    jobs = [Job(key=Path(d).name, dir=Path(d), label=Path(d).name) for d in point_dirs]
    return jobs[0] if len(jobs) == 1 else batch_job(jobs)


def _wait_for_holder(pdir: Path) -> dict | None:
    """Another process holds the point (its lock file is there): wait for it to let go, then its DONE."""
    if points.read_done(pdir) is None and os.path.exists(pdir / points.LOCK):
        with open(pdir / points.LOCK, "a+") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
    return points.read_done(pdir)


def run_batch_task(point_dirs: list[str], threads: int | None = None, isolation: str = "warm",
                   max_points: int = DEFAULT_MAX_POINTS, max_memory: int = DEFAULT_MAX_MEMORY) -> list[dict]:
    """A dask task: run these points (one, or a batch run together) on this worker, in its warm engine
    process or a fresh subprocess with isolation "process"; their DONE records.

    Raises if a point ended without DONE, so that dask's `retries` runs the task again (the worker cleans
    what the failed attempt left and redoes the points that were not finished; finished ones are kept).
    """
    job = _task_job(point_dirs)
    todo = [j for j in job.points if points.read_done(j.dir) is None]
    why = "no result recorded"
    if todo:
        job = todo[0] if len(todo) == 1 else batch_job(todo)
        threads = _dask_threads(threads)
        if isolation == "warm":
            why = _run_on_warm(job, threads, max_points, max_memory)
        else:
            with open(job.dir / points.LOG, "ab") as log:
                rc = subprocess.call(point_command(*job.dirs), stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=worker_env(threads, parent=os.getpid()))
            why = exit_message(rc)
    dones = [_wait_for_holder(Path(d)) for d in point_dirs]
    missing = [Path(d).name for d, done in zip(point_dirs, dones, strict=True) if done is None]
    if missing:
        raise RuntimeError(f"{', '.join(missing)}: {why}")
    return dones


def run_point_task(point_dir: str, threads: int | None = None, isolation: str = "warm",
                   max_points: int = DEFAULT_MAX_POINTS, max_memory: int = DEFAULT_MAX_MEMORY) -> dict:
    """A dask task running one point: `run_batch_task` of that point alone; its DONE record."""
    return run_batch_task([point_dir], threads, isolation, max_points, max_memory)[0]


class DaskExecutor:
    """Submit points to a dask.distributed cluster at `address`, or to a LocalCluster of `jobs` worker
    processes (one thread each). The results directory must be on a file system the workers share."""

    name = "dask"

    def __init__(self, jobs: int = 1, address: str | None = None, retries: int = 2, threads: int | None = None,
                 *, isolation: str = "warm", max_points: int = DEFAULT_MAX_POINTS,
                 max_memory: int = DEFAULT_MAX_MEMORY):
        self.jobs = max(1, int(jobs))
        self.address = address
        self.retries = retries
        self.threads = threads if threads is not None else (None if address else threads_per_point(self.jobs))
        self.isolation, self.max_points, self.max_memory = isolation, max_points, max_memory

    def _client(self):
        from distributed import Client, LocalCluster

        if self.address:
            return Client(self.address, timeout="30s"), None
        cluster = LocalCluster(n_workers=self.jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
        return Client(cluster), cluster

    def run(self, jobs: list[Job], started: Started, finished: Finished) -> None:
        from distributed import as_completed

        client, cluster = self._client()
        tag = uuid.uuid4().hex[:8]
        try:
            futures, jobs_by_key = [], {}
            for k, job in enumerate(longest_first(jobs)):  # a task per point, or per batch
                job.started = time.monotonic()
                fut = client.submit(run_batch_task, [str(d.resolve()) for d in job.dirs], self.threads,
                                    self.isolation, self.max_points, self.max_memory, key=f"point-{job.key}-{tag}",
                                    retries=self.retries, pure=False, priority=-k)
                futures.append(fut)
                jobs_by_key[fut.key] = job
                started(job)
            for fut in as_completed(futures):
                job = jobs_by_key[fut.key]
                try:
                    dones = fut.result()
                except Exception as err:
                    finish_points(job, f"dask task failed after {self.retries} retries: {type(err).__name__}: {err}",
                                  finished)
                    continue
                for point, done in zip(job.points, dones, strict=True):
                    finished(point, done)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    def wait_closed(self) -> None:
        """Nothing to wait for: the cluster is closed at the end of `run`."""


def make_executor(kind: str, jobs: int, address: str | None = None, **options: Any) -> LocalExecutor | DaskExecutor:
    """`options`: threads, isolation, timeout and spares (local only), max_points, max_memory."""
    if kind == "local":
        return LocalExecutor(jobs, **options)
    if kind == "dask":
        options.pop("timeout", None)
        for w in options.pop("spares", None) or []:
            w.kill()
        return DaskExecutor(jobs, address=address, **options)
    raise ValueError(f"unknown executor {kind!r}")
