"""The Taichi runtime's start-up: a kernel-cache lock left behind by a killed process is cleared."""

import os
import time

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
