"""Where points run: `LocalExecutor` (N worker subprocesses on this machine) or `DaskExecutor` (tasks on a
dask.distributed cluster, each running its point in a subprocess on the worker).

Either way a point runs as `python -m experiments.runner POINT_DIR` in its own process (one Taichi
runtime per process) with `MPM_THREADS` set so that the points running at once share the cores.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import points
from .errors import StorageError, disk_fault
from .provenance import now
from .storage import write_json_atomic, write_text_atomic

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


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def threads_per_point(jobs: int, cpus: int | None = None) -> int:
    """Taichi threads for each of `jobs` points running at once: max(1, cpus // jobs)."""
    return max(1, (cpus or cpu_count()) // max(1, jobs))


def worker_command(pdir: str | os.PathLike) -> list[str]:
    return [sys.executable, "-m", "experiments.runner", str(pdir)]


def worker_env(threads: int | None, parent: int | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["HDF5_USE_FILE_LOCKING"] = "FALSE"
    env["PYTHONUNBUFFERED"] = "1"
    if threads:
        env["MPM_THREADS"] = str(int(threads))
    if parent:
        env["SWEEP_PARENT_PID"] = str(parent)  # the worker dies with its sweep (runner sets PDEATHSIG)
    else:
        env.pop("SWEEP_PARENT_PID", None)
    return env


def log_tail(pdir: Path, n: int = LOG_TAIL) -> str:
    try:
        with open(pdir / points.LOG, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - n))
            return fh.read().decode(errors="replace")
    except OSError:
        return ""


def record_crash(pdir: Path, message: str, wall_time: float) -> dict:
    """The worker process ended without writing DONE: record the point as failed (a full or failing disk
    stops the sweep instead, with the point left unfinished for the rerun)."""
    tail = log_tail(pdir)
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


def _exit_message(rc: int) -> str:
    if rc < 0:
        try:
            name = signal.Signals(-rc).name
        except ValueError:
            name = str(-rc)
        return f"worker process killed by signal {name}"
    return f"worker process exited with code {rc} without recording a result"


class LocalExecutor:
    """Run up to `jobs` points at once as subprocesses of this process."""

    name = "local"

    def __init__(self, jobs: int = 1, threads: int | None = None, poll: float = 0.05):
        self.jobs = max(1, int(jobs))
        self.threads = threads or threads_per_point(self.jobs)
        self.poll = poll

    def run(self, jobs: list[Job], started: Started, finished: Finished) -> None:
        queue = deque(jobs)
        running: dict[str, tuple[Job, subprocess.Popen, Any]] = {}
        env = worker_env(self.threads, parent=os.getpid())
        try:
            while queue or running:
                while queue and len(running) < self.jobs:
                    job = queue.popleft()
                    log = open(job.dir / points.LOG, "ab")
                    job.started = time.monotonic()
                    proc = subprocess.Popen(worker_command(job.dir), stdout=log, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=env)
                    running[job.key] = (job, proc, log)
                    started(job)
                for key, (job, proc, log) in list(running.items()):
                    rc = proc.poll()
                    if rc is None:
                        continue
                    log.close()
                    del running[key]
                    done = points.read_done(job.dir)
                    if done is None:
                        done = record_crash(job.dir, _exit_message(rc), time.monotonic() - job.started)
                    finished(job, done)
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
def run_point_task(point_dir: str, threads: int | None = None) -> dict:
    """A dask task: run the point in a subprocess on this worker and return its DONE record.

    Raises if the subprocess ended without DONE, so that dask's `retries` runs it again (the runner
    cleans what the failed attempt left and redoes the point).
    """
    pdir = Path(point_dir)
    done = points.read_done(pdir)
    if done is not None:
        return done
    if threads is None:
        try:
            from distributed import get_worker

            per_worker = int(get_worker().state.nthreads)
        except Exception:
            per_worker = 1
        threads = threads_per_point(per_worker)
    with open(pdir / points.LOG, "ab") as log:
        rc = subprocess.call(worker_command(pdir), stdout=log, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL, env=worker_env(threads, parent=os.getpid()))
    done = points.read_done(pdir)
    if done is None and rc == 3:  # another process holds the point: wait for it to finish
        with open(pdir / points.LOCK, "a+") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
        done = points.read_done(pdir)
    if done is None:
        raise RuntimeError(f"{pdir.name}: {_exit_message(rc)}")
    return done


class DaskExecutor:
    """Submit points to a dask.distributed cluster at `address`, or to a LocalCluster of `jobs` worker
    processes (one thread each). The results directory must be on a file system the workers share."""

    name = "dask"

    def __init__(self, jobs: int = 1, address: str | None = None, retries: int = 2, threads: int | None = None):
        self.jobs = max(1, int(jobs))
        self.address = address
        self.retries = retries
        self.threads = threads if threads is not None else (None if address else threads_per_point(self.jobs))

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
            for job in jobs:
                job.started = time.monotonic()
                fut = client.submit(run_point_task, str(job.dir.resolve()), self.threads, key=f"point-{job.key}-{tag}",
                                    retries=self.retries, pure=False)
                futures.append(fut)
                jobs_by_key[fut.key] = job
                started(job)
            for fut in as_completed(futures):
                job = jobs_by_key[fut.key]
                try:
                    done = fut.result()
                except Exception as err:
                    done = points.read_done(job.dir) or record_crash(
                        job.dir, f"dask task failed after {self.retries} retries: {type(err).__name__}: {err}",
                        time.monotonic() - job.started)
                finished(job, done)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def make_executor(kind: str, jobs: int, address: str | None = None) -> LocalExecutor | DaskExecutor:
    if kind == "local":
        return LocalExecutor(jobs)
    if kind == "dask":
        return DaskExecutor(jobs, address=address)
    raise ValueError(f"unknown executor {kind!r}")
