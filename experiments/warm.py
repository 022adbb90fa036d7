"""The supervisor's side of a worker process: its environment, how it ended, and `WarmWorker`, the handle on
one long-lived `python -m experiments.worker --serve`, or one forked from this process with the same loop
(experiments.forked_workers; see experiments.worker for the protocol).

    w = WarmWorker(threads=1, log=job.dir / "log.txt")
    w.send(job)                     # a point, or a batch (job.members: its points, one JSON line)
    reply = w.reply(timeout=0.2)    # {"dir", "status", "rss"} when the point finished, else None
                                    # (a batch: {"dir", "ended"} as each of its points ended, then
                                    # {"dirs", "statuses", "rss"} once all of them did)
    w.returncode                    # not None once the process is gone (then the held job failed)

    spares = prestart(2)            # workers started (or forked) before the sweep is planned
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

ISOLATIONS = ("warm", "process")  # `sweep run --isolation`: warm workers, or one fresh process per point
DEFAULT_MAX_POINTS = 100  # points a warm worker runs before it is recycled
DEFAULT_MAX_MEMORY = 4 * 2**30  # bytes of resident memory past which a warm worker is recycled


def cpu_count() -> int:
    """The cores this process may run on (its affinity mask; all of them where there is none)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def worker_env(threads: int | None, parent: int | None = None, pin: bool = True) -> dict[str, str]:
    """The environment of a worker process; `pin`: whether its Taichi pool threads may be bound one per core
    (engine.cpu_pool; not when the sweep runs more threads at once than there are cores)."""
    env = dict(os.environ)
    env["HDF5_USE_FILE_LOCKING"] = "FALSE"
    env["PYTHONUNBUFFERED"] = "1"
    if threads:
        env["MPM_THREADS"] = str(int(threads))
    if not pin:
        env["MPM_PIN_THREADS"] = "0"
    if parent:
        env["SWEEP_PARENT_PID"] = str(parent)  # the worker dies with its launcher (worker sets PDEATHSIG)
    else:
        env.pop("SWEEP_PARENT_PID", None)
    return env


def exit_message(rc: int) -> str:
    if rc < 0:
        try:
            name = signal.Signals(-rc).name
        except ValueError:
            name = str(-rc)
        return f"worker process killed by signal {name}"
    return f"worker process exited with code {rc} without recording a result"


def point_command(*pdirs: str | os.PathLike) -> list[str]:
    """One fresh process for one point, or for one batch of points (`--isolation process`)."""
    return [sys.executable, "-m", "experiments.worker", *map(str, pdirs)]


class WarmWorker:
    """One warm worker process running one point at a time. With `own_thread`, the process is started from a
    thread that lives as long as it does (PDEATHSIG fires when the *thread* that forked a child ends, and a
    Dask task's thread may end before the worker should)."""

    def __init__(self, threads: int | None, log: Path | None, *, own_thread: bool = False, pin: bool = True):
        self._blank(threads)
        read_fd, write_fd = os.pipe()
        env = worker_env(threads, parent=os.getpid(), pin=pin)
        env["SWEEP_REPLY_FD"] = str(write_fd)
        cmd = [sys.executable, "-m", "experiments.worker", "--serve"]
        with open(log if log is not None else os.devnull, "ab") as out:
            kw = dict(stdin=subprocess.PIPE, stdout=out, stderr=subprocess.STDOUT, env=env, pass_fds=(write_fd,))
            if own_thread:
                ready: list = []
                started = threading.Event()

                def hold() -> None:
                    proc = subprocess.Popen(cmd, **kw)
                    ready.append(proc)
                    started.set()
                    proc.wait()

                threading.Thread(target=hold, daemon=True, name="warm-worker").start()
                started.wait()
                self.proc = ready[0]
            else:
                self.proc = subprocess.Popen(cmd, **kw)
        os.close(write_fd)
        self._fd = read_fd
        os.set_blocking(read_fd, False)

    def _blank(self, threads: int | None) -> None:
        self.threads = threads
        self.job: Any = None
        self.points = 0
        self.group: Any = None
        self.rss = 0
        self._buf = b""

    @classmethod
    def adopt(cls, proc: Any, reply_fd: int) -> WarmWorker:
        """The handle on a worker started otherwise (experiments.forked_workers): its process handle and
        the fd its replies come on."""
        self = cls.__new__(cls)
        self._blank(None)
        self.proc, self._fd = proc, reply_fd
        os.set_blocking(reply_fd, False)
        return self

    @property
    def returncode(self) -> int | None:
        return self.proc.poll()

    @property
    def busy(self) -> bool:
        return self.job is not None

    def fileno(self) -> int:
        return self._fd

    def send(self, job: Any) -> None:
        self.job = job
        job.started = time.monotonic()
        if getattr(job, "members", None):  # a batch: its point directories as one JSON line
            line = json.dumps([str(Path(m.dir).resolve()) for m in job.members])
        else:
            line = str(Path(job.dir).resolve())
        self.proc.stdin.write(f"{line}\n".encode())
        self.proc.stdin.flush()

    def reply(self, timeout: float = 0.0) -> dict | None:
        """The worker's next line for the held job, if it has come (waits up to `timeout` s): its answer (the
        job is over), or, for a batch, `{"dir", "ended"}` when one of its points has ended (it goes on)."""
        if b"\n" not in self._buf:
            if timeout > 0:
                select.select([self._fd], [], [], timeout)
            try:
                chunk = os.read(self._fd, 65536)
            except BlockingIOError:
                chunk = None
            if chunk:
                self._buf += chunk
        if b"\n" not in self._buf:
            return None
        line, self._buf = self._buf.split(b"\n", 1)
        msg = json.loads(line)
        if "ended" in msg:
            return msg
        self.job = None
        self.points += len(msg.get("dirs") or [None])
        self.rss = int(msg.get("rss") or 0)
        return msg

    def worn(self, max_points: int, max_memory: int) -> bool:
        """Due for recycling: ran `max_points` points or grew past `max_memory` bytes."""
        return self.points >= max_points or self.rss > max_memory

    def release(self) -> None:
        """Tell it to exit (stdin closed) without waiting: `close` waits for it later."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass

    def close(self, timeout: float = 10.0) -> None:
        """Let it exit (stdin closed); kill it if it does not within `timeout` s."""
        self.release()
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
        self._close_fd()

    def terminate(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()
        self._close_fd()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self._close_fd()

    def _close_fd(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
        try:
            self.proc.stdin.close()
        except OSError:
            pass


def prestart(n: int, fork: bool | None = None) -> list[WarmWorker]:
    """`n` warm workers started ahead of their points, for a sweep of several points at once (pool threads
    not bound to cores, MPM_THREADS from this environment; each point's config names its thread count). They
    write nothing until their first point (their output goes to that point's log). Where this process may
    fork (experiments.forked_workers), it imports what a worker needs and forks them with it loaded;
    otherwise they start as fresh interpreters and import it while the sweep is still being planned.
    `fork`: whether to fork (None: if this process may now); True once `can_fork()` said so before the
    imports since (only Python threads and a Taichi runtime are looked for then)."""
    if n <= 0:
        return []
    from .forked_workers import can_fork, fork_workers

    made = []
    fork = can_fork() if fork is None else fork and can_fork(native=False)
    if fork:
        env = worker_env(None, parent=os.getpid(), pin=False)
        made = [WarmWorker.adopt(proc, fd) for proc, fd in fork_workers(n, env)]
    return made + [WarmWorker(None, None, pin=False) for _ in range(n - len(made))]
