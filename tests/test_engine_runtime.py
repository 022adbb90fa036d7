"""The Taichi runtime's start-up: a kernel-cache lock left behind by a killed process is cleared; the pool's
threads are found and pinned, at init or, where init could not tell them apart, when a solver is built."""

import json
import os
import subprocess
import sys
import time

import pytest

from engine import runtime


def test_stale_cache_lock_is_removed_and_a_fresh_one_kept(tmp_path):
    lock = tmp_path / runtime.CACHE_LOCK
    lock.touch()
    assert not runtime.clear_stale_cache_lock(tmp_path)  # just taken by a live process: left alone
    assert lock.exists()
    old = time.time() - 2 * runtime.STALE_LOCK_SECONDS
    os.utime(lock, (old, old))
    assert runtime.clear_stale_cache_lock(tmp_path)
    assert not lock.exists()
    assert not runtime.clear_stale_cache_lock(tmp_path)  # nothing to remove


def test_cache_dir_follows_taichi_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("TI_OFFLINE_CACHE_FILE_PATH", str(tmp_path))
    assert runtime.cache_dir() == tmp_path


def test_pool_threads_are_those_that_stand_out_in_two_rendezvous_in_a_row(monkeypatch):
    """engine.cpu_pool.find_pool_threads on made-up rendezvous (ns each thread ran): a round where another
    thread ran more than half as long as a pool thread, or where a task gave up waiting, does not count;
    the pool is the pair that stands out in two rounds in a row, within cpu_pool.ROUNDS."""
    from engine import cpu_pool

    class Flag:
        def __init__(self):
            self.value = 0

        def __getitem__(self, _):
            return self.value

    gave_up = Flag()
    monkeypatch.setattr(cpu_pool, "_rendezvous_kernel", lambda: ((lambda n: None), gave_up))
    monkeypatch.setattr(cpu_pool.ti, "sync", lambda: None)
    pool, noisy, other = {1: 5e6, 2: 2.4e6, 3: 0}, {1: 4e6, 2: 2.4e6, 3: 1.3e6}, {1: 0, 2: 2.4e6, 3: 2.4e6}

    def rounds(*seq, give_up_at=()):
        """(the threads found, how many rounds it took) for these rounds."""
        used = []

        def ran(kernel, n, started):
            k = len(used)
            used.append(k)
            gave_up.value = int(k in give_up_at)
            return seq[k]
        monkeypatch.setattr(cpu_pool, "_ran_in_rendezvous", ran)
        return cpu_pool.find_pool_threads(2, {1, 2, 3}), len(used)

    assert rounds(pool, pool) == ([1, 2], 2)
    assert rounds(noisy, pool, pool) == ([1, 2], 3)  # the start that left the pool unpinned before
    assert rounds(pool, other, pool, pool) == ([1, 2], 4)
    assert rounds(pool, pool, pool, pool, give_up_at=(1,)) == ([1, 2], 4)  # a round a task gave up in is void
    assert rounds(*[pool, other] * cpu_pool.ROUNDS) == ([], cpu_pool.ROUNDS)  # never the same pair twice running
    assert rounds(*[noisy] * cpu_pool.ROUNDS) == ([], cpu_pool.ROUNDS)


def test_a_pool_not_told_apart_at_init_is_tried_again_when_a_solver_is_built(monkeypatch):
    """runtime.ensure_pinned: where init left the pool unpinned, each call tries engine.cpu_pool again, at
    most PIN_RETRIES times in a process, and keeps the cores once found; a pinned pool is not tried again."""
    from engine import cpu_pool

    outcomes = [[], [], [0, 1]]  # two more rendezvous that cannot tell the threads apart, then found
    calls = []

    def pin(n, started):
        calls.append((n, frozenset(started)))
        return outcomes[len(calls) - 1] if len(calls) <= len(outcomes) else [0, 1]

    monkeypatch.setattr(cpu_pool, "pin_pool_threads", pin)
    monkeypatch.setattr(runtime, "_STATE", {"arch": "cpu", "threads": 2, "pinned_cpus": []})
    monkeypatch.setattr(runtime, "_POOL", {"started": {7, 8, 9}, "tries_left": runtime.PIN_RETRIES})
    assert runtime.ensure_pinned() == []
    assert runtime.ensure_pinned() == []
    assert runtime.ensure_pinned() == [0, 1]
    assert calls == [(2, frozenset({7, 8, 9}))] * 3
    assert runtime.ensure_pinned() == [0, 1] and len(calls) == 3  # pinned: not tried again
    assert runtime.info()["pinned_cpus"] == [0, 1]

    calls.clear()
    outcomes[:] = [[]] * 10
    monkeypatch.setattr(runtime, "_STATE", {"arch": "cpu", "threads": 2, "pinned_cpus": []})
    monkeypatch.setattr(runtime, "_POOL", {"started": {7, 8}, "tries_left": runtime.PIN_RETRIES})
    for _ in range(runtime.PIN_RETRIES + 2):
        assert runtime.ensure_pinned() == []
    assert len(calls) == runtime.PIN_RETRIES  # never found: tried PIN_RETRIES times, then left to the pool

    calls.clear()  # one thread, or MPM_PIN_THREADS=0: init leaves no tries, so nothing is tried
    monkeypatch.setattr(runtime, "_STATE", {"arch": "cpu", "threads": 1, "pinned_cpus": []})
    monkeypatch.setattr(runtime, "_POOL", {"started": set(), "tries_left": 0})
    assert runtime.ensure_pinned() == [] and calls == []


def test_a_solver_built_after_an_unpinned_init_runs_on_the_owned_schedule():
    """The wiring: init's rendezvous made to fail (as under a host's steal), the first solver built pins the
    pool and gets the owned schedule (engine.owned_schedule) rather than the pool's."""
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("needs two cores to pin two threads")
    script = """
import json
import numpy as np
from engine import cpu_pool, runtime, Domain, ParticleSet, Simulation, Water
real = cpu_pool.find_pool_threads
cpu_pool.find_pool_threads = lambda n, started: []
runtime.init(threads=2)
at_init = runtime.info()["pinned_cpus"]
cpu_pool.find_pool_threads = real
g = (np.arange(8) + 0.5) / 8 * 0.25
x = np.stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")], axis=1) + 0.3
sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [ParticleSet("w", x, Water(), volume=0.0625)],
                 threads=2)
print(json.dumps({"at_init": at_init, "now": runtime.info()["pinned_cpus"],
                  "owned": sim.solver.scatter.owned is not None}))
"""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", script], cwd=root, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["at_init"] == []
    assert len(got["now"]) == 2 and got["owned"], got
