"""Taichi's CPU thread pool with one pool thread per core.

Taichi runs a parallel loop by waking its pool threads, which take the loop's tasks in turn. On Linux the
scheduler puts a woken thread on the core of the thread that woke it when that looks cheaper than a move
(wake-affine), so the second pool thread often queues behind the first on one core and joins the loop
late or not at all, while the other core idles: measured on the 2-core machine (`benchmarks/loop_cost.py
--pool`), a loop of 64 tasks of 4 us ran 1.03x faster on two threads than on one, and the second thread
joined it in none of 20 launches; with each pool thread pinned to a core of its own it joined after the
first task every time and the loop ran 1.83x faster (64 tasks of 15 / 56 us: 1.33 / 1.38x unpinned,
1.95 / 1.98x pinned). A substep is a chain of such short loops (0.1-0.5 ms each).

`pin_pool_threads(n, started)` finds the pool's n threads among the threads `started` (those that
`ti.init` created) by giving them a rendezvous: n tasks that each wait for all n to have begun and then go
on polling for a few milliseconds, so each pool thread holds one task, and the n threads that ran that long
are the pool's (a rendezvous of microseconds did not tell them from another of Taichi's threads that ran
as long meanwhile: once in a run of `benchmarks/loop_cost.py --pool`, which then pinned the wrong thread).
Each is then bound to one core of the process's allowed set (`os.sched_getaffinity`), in turn. Pinning
changes where the threads run, not what they compute: the loops' results do not depend on which thread
takes which task.
"""

import os

import taichi as ti

RENDEZVOUS_SPINS = 20_000_000  # a task gives up waiting for the others after this many polls (~0.1-0.4 s)
HOLD_SPINS = 200_000  # polls each task goes on for once all are in (~2-5 ms), so the pool's threads stand out
MIN_RUN_NS = 1_000_000  # a pool thread must have run at least this long in the rendezvous
ROUNDS = 6  # rendezvous tried, at most, for two in a row that agree


def thread_ids() -> set[int]:
    """The ids of this process's threads (empty where /proc is not there)."""
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:
        return set()


def _cpu_time_ns(tid: int) -> int:
    """Nanoseconds thread `tid` has run (the scheduler's own count; -1 if unreadable)."""
    try:
        with open(f"/proc/self/task/{tid}/schedstat") as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return -1


_rendezvous = {}


def _rendezvous_kernel():
    """A kernel of n tasks (n given per call) that each count themselves in and wait for the others."""
    if "kernel" not in _rendezvous:
        arrived = ti.field(ti.i32, ())
        gave_up = ti.field(ti.i32, ())
        kept = ti.field(ti.i32, ())

        @ti.kernel
        def rendezvous(n: ti.i32):
            arrived[None] = 0
            gave_up[None] = 0
            ti.loop_config(block_dim=1)
            for i in range(n):
                ti.atomic_add(arrived[None], 1)
                k = 0
                while ti.atomic_add(arrived[None], 0) < n and k < RENDEZVOUS_SPINS:  # an atomic read
                    k += 1
                if k >= RENDEZVOUS_SPINS:
                    ti.atomic_add(gave_up[None], 1)
                seen = 0
                for _ in range(HOLD_SPINS if n > 1 else 0):  # every pool thread busy for a few ms (the sum
                    seen += ti.atomic_add(arrived[None], 0)  # is kept, so the polls are not optimised away)
                ti.atomic_add(kept[None], seen)

        _rendezvous.update(kernel=rendezvous, gave_up=gave_up)
    return _rendezvous["kernel"], _rendezvous["gave_up"]


def _ran_in_rendezvous(kernel, n: int, started: set[int]) -> dict[int, int]:
    before = {t: _cpu_time_ns(t) for t in started}
    kernel(n)
    ti.sync()
    return {t: _cpu_time_ns(t) - before[t] for t in started if before[t] >= 0}


def _busiest(ran: dict[int, int], n: int) -> set[int]:
    """The n threads that ran longest, if they ran long enough and clearly longer than the next."""
    busiest = sorted(ran, key=ran.get, reverse=True)
    if len(busiest) < n or ran[busiest[n - 1]] < MIN_RUN_NS:
        return set()
    if len(busiest) > n and ran[busiest[n]] > 0.5 * ran[busiest[n - 1]]:
        return set()
    return set(busiest[:n])


def find_pool_threads(n: int, started: set[int]) -> list[int]:
    """The n pool threads among `started`, or [] when they cannot be told apart: the same n threads must
    stand out in two rendezvous in a row (after one that is not counted: the first launches after start-up
    share the time with Taichi's other threads, one of which ran 12 ms during it), within ROUNDS rendezvous.
    One in about eight starts on the 2-core machine had another thread run more than half as long as a pool
    thread in one of them, which left the pool unpinned when two were all it took."""
    if n < 2 or len(started) < n:
        return []
    kernel, gave_up = _rendezvous_kernel()
    kernel(1)  # compiled (or loaded) first: compiling runs on threads of `started` too
    kernel(n)
    ti.sync()
    last: set[int] = set()
    for _ in range(ROUNDS):
        ran = _ran_in_rendezvous(kernel, n, started)
        now = set() if gave_up[None] else _busiest(ran, n)
        if now and now == last:
            return sorted(now)
        last = now
    return []


def pin_pool_threads(n: int, started: set[int]) -> list[int]:
    """Bind each of the pool's n threads to a core of its own; the cores used, in order ([] if not pinned:
    fewer than two cores, more threads than cores, or the pool's threads not told apart)."""
    if not hasattr(os, "sched_setaffinity"):
        return []
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2 or n > len(cpus):  # more threads than cores: two would share one (and wait on each other)
        return []
    pool = find_pool_threads(n, started)
    used = []
    for k, tid in enumerate(pool):
        cpu = cpus[k]
        try:
            os.sched_setaffinity(tid, {cpu})
        except OSError:
            return []
        used.append(cpu)
    return used
