"""Warm workers forked from the `sweep` process once it has imported what they need.

`sweep run` starts its first workers before it hands out the points (experiments.warm.prestart). Started
as fresh interpreters (`python -m experiments.worker --serve`), each imports the engine, Taichi, xarray,
h5py, pandas and the metrics itself, about 1.8 s of CPU a worker, on the same two cores as the planning's
own imports. Forked from the command's process after it has imported them once, they begin with them
loaded; the command needs most of them anyway, and its planning's imports are theirs too, so it plans
first (bad input is reported before the workers' imports) and forks them after.

A fork copies only the calling thread, with whatever locks the others held. So `can_fork` allows it only
in a process with no thread but its main one, Python's or native (`/proc/self/task`), and no Taichi
runtime, asked before the imports. The imports then start native threads of their own (numpy's OpenBLAS,
pyarrow's jemalloc and thread pool), which register fork handlers and are made again in the child, as for
the metric figures' forked process (experiments.figures); Python threads and a Taichi runtime are looked
for again at the fork. Anywhere else, or with `SWEEP_FORK_WORKERS=0`, the workers start as fresh
interpreters.

A forked worker is the sweep's own child, like a started one: `ForkedProcess` is its handle, with the
part of `subprocess.Popen`'s interface the supervisor uses (poll, wait, kill, terminate, stdin), so a
worker killed by a signal or exiting is seen and recorded the same way. The child gets the environment,
standard streams (unbuffered, to /dev/null until its first point), signal handling and exit of a started
worker, and none of the parent's exit handlers or its other workers' pipes.
"""

from __future__ import annotations

import atexit
import io
import os
import signal
import subprocess
import sys
import threading
import time
import traceback

FORK_ENV = "SWEEP_FORK_WORKERS"  # "0": start every worker as a fresh interpreter


def can_fork(native: bool = True) -> bool:
    """Whether this process may fork warm workers: Linux, one thread (Python's, and with `native` also any
    other: ask before the imports, which start the libraries' own), no Taichi runtime, not turned off by
    $SWEEP_FORK_WORKERS=0."""
    if os.environ.get(FORK_ENV, "1") == "0" or not sys.platform.startswith("linux") or not hasattr(os, "fork"):
        return False
    if threading.active_count() != 1:
        return False
    try:
        if native and len(os.listdir("/proc/self/task")) != 1:
            return False
    except OSError:
        return False
    if "taichi" in sys.modules:
        from engine import runtime

        if runtime.info():
            return False
    return True


class ForkedProcess:
    """A forked child's handle, as much of `subprocess.Popen`'s as the supervisor uses."""

    def __init__(self, pid: int, stdin) -> None:
        self.pid, self.stdin, self.returncode = pid, stdin, None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere: as Popen, nothing more to learn
                self.returncode = 0
                return 0
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        delay = 0.0005
        while self.poll() is None:
            if end is not None and time.monotonic() >= end:
                raise subprocess.TimeoutExpired(f"worker {self.pid}", timeout)
            time.sleep(delay if end is None else min(delay, max(0.0, end - time.monotonic())))
            delay = min(2 * delay, 0.05)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def fork_workers(n: int, env: dict[str, str]) -> list[tuple[ForkedProcess, int]]:
    """Import what a warm worker needs, then fork `n` of them with environment `env`; each as (handle, the
    fd its replies come on). Fewer where a fork fails (no memory, the process limit): the caller starts the
    rest. Call only where `can_fork()`."""
    from .worker import warm_up

    warm_up()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()  # else what is buffered is written again by each child
        except (OSError, ValueError):
            pass
    made: list[tuple[ForkedProcess, int]] = []
    for _ in range(n):
        cmd_r, cmd_w = os.pipe()
        reply_r, reply_w = os.pipe()
        try:
            pid = os.fork()
        except OSError:
            for fd in (cmd_r, cmd_w, reply_r, reply_w):
                os.close(fd)
            break
        if pid == 0:  # the child: never returns into the parent's code
            code = 1
            try:
                for proc, fd in made:  # the other workers' ends: else their stdin never reaches EOF
                    os.close(proc.stdin.fileno())
                    os.close(fd)
                os.close(cmd_w)
                os.close(reply_r)
                code = _serve_child(cmd_r, reply_w, env)
            except BaseException:  # noqa: BLE001 - reported on the worker's stderr, then out
                traceback.print_exc()
            finally:
                os._exit(code)
        os.close(cmd_r)
        os.close(reply_w)
        made.append((ForkedProcess(pid, os.fdopen(cmd_w, "wb")), reply_r))
    return made


def _serve_child(cmd_r: int, reply_w: int, env: dict[str, str]) -> int:
    """The forked worker: a started worker's environment and streams, then its loop, then its exit."""
    for key in set(os.environ) - set(env):
        del os.environ[key]
    os.environ.update(env)
    null = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):  # its output goes to each point's log while that point runs (experiments.worker)
        os.dup2(null, fd)
    os.close(null)
    sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), write_through=True)  # as PYTHONUNBUFFERED
    sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), write_through=True, errors="backslashreplace")
    atexit._clear()  # the parent's: this process registers its own as it imports
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from . import worker
    from .quick_exit import leave

    worker.ORIGIN = "forked"
    try:  # its name in top and `ps -o comm` (its command line stays the sweep's)
        with open("/proc/self/comm", "w") as fh:
            fh.write("sweep-worker")
    except OSError:
        pass
    worker.die_with_parent()
    with os.fdopen(cmd_r, "r") as commands:
        leave(worker.serve(commands, reply_w))
    return 0
