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
