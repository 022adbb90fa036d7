"""One Taichi runtime per process: arch, thread count and float precision are fixed at first use."""

from __future__ import annotations

import os
import time
from pathlib import Path

import taichi as ti

_STATE: dict = {}
# the threads ti.init started (where the pool's are) and how many more tries engine.cpu_pool gets at them
_POOL: dict = {"started": set(), "tries_left": 0}
# where init could not tell the pool's threads apart (a host that stole a vCPU during every rendezvous: 1 in
# 21 two-thread processes of one throughput run, 2026-12-24), each solver built tries again, this often at most
PIN_RETRIES = 3
# Taichi guards its offline kernel cache with a lock file that it creates and deletes; a process killed
# while holding it (SIGKILL, out of memory) leaves the file behind, and from then on every process fails to
# take the lock, silently skips the cache and compiles every kernel again (~7 s per process on 2 cores).
# Taichi holds the lock for well under a second (loading or dumping the cache's index), so a lock older
# than this is stale.
STALE_LOCK_SECONDS = 30.0
CACHE_LOCK = "ticache.lock"
# How Taichi runs the engine's parallel loops on the CPU. Taichi 1.7's default pass
# (make_cpu_multithreading_loop) cuts every parallel loop into one chunk per thread of at least 512
# iterations, so a loop over fewer than 1,024 items ran on one thread: the coloured scatter (8-20 slabs
# per colour) and the frame pass (one item per 256 particles) were serial whatever the thread count. Without
# it each loop is cut into tasks of `block_dim` iterations that idle threads take in turn: 64 by default, 1
# where a loop says so (slabs, particle blocks).
CPU_LOOPS = dict(make_cpu_multithreading_loop=False, cpu_block_dim_adaptive=False, default_cpu_block_dim=64)
# Taichi's control-flow-graph pass (store-to-load forwarding, dead stores) is off on the CPU: it was more than
# half of every compile (the cube's substep kernel 11.9 s with it, ~4 s without; an empty-cache start 16.0 ->
# 8.0 s) and LLVM's own passes leave the kernels as fast (throughput rows within 1-3 %, eleventh session).
# It stays on for GPUs, where that is not measured.
CPU_PASSES = dict(cfg_optimization=False)
# Taichi's offline-cache key holds cpu_max_num_threads, so every new thread count compiled every kernel again
# (20-40 s per structure). The thread pool takes the requested count at init; after it, the compile config
# carries this fixed value, which the compiled loops only use as an upper bound on the pool's threads (the
# task sizes above do not depend on it), so every thread count above one loads the same cached kernels (one thread
# compiles its own variant with every loop serial: serial_loops).
CACHE_THREADS = 256


def serial_loops() -> bool:
    """Whether the engine's loops run on the calling thread: on the CPU with one thread.

    Taichi's thread pool runs every parallel loop on its pool threads while the calling thread waits, even
    with one thread: the caller wakes a pool thread and sleeps until it is woken back. On this 2-core
    virtual machine, which halts an idle vCPU at once, that round trip costs about 45 us per loop
    (`benchmarks/loop_cost.py`), against 3 us of work for a 6,400-item loop, and a substep has five or
    more such loops. With one thread there is nothing to share, so the kernels compile every loop serial
    (`ti.loop_config(serialize=True)`): the same iterations in the same order, the same bits. This is a
    compile-time choice, so one thread and several threads compile (and cache) one variant each; any
    two thread counts above one share theirs.
    """
    return _STATE.get("arch") == "cpu" and _STATE.get("threads") == 1


def cache_dir() -> Path:
    """Where Taichi keeps its offline kernel cache."""
    from taichi.lang import impl

    return Path(os.environ.get("TI_OFFLINE_CACHE_FILE_PATH") or impl.default_cfg().offline_cache_file_path)


def clear_stale_cache_lock(directory: Path | None = None, older_than: float = STALE_LOCK_SECONDS) -> bool:
    """Remove the kernel cache's lock file when it is older than `older_than` seconds; True if removed."""
    lock = (directory or cache_dir()) / CACHE_LOCK
    try:
        if time.time() - lock.stat().st_mtime > older_than:
            lock.unlink()
            return True
    except FileNotFoundError:
        pass
    return False


def init(arch: str = "cpu", threads: int | None = None, precision: str = "f32", seed: int = 0,
         offline_cache: bool = True) -> dict:
    """Initialise Taichi once. Later calls with the same settings are no-ops; other settings raise."""
    want = {"arch": arch, "threads": threads, "precision": precision}
    if _STATE:
        if any(_STATE[k] != v for k, v in want.items() if not (k == "threads" and v is None)):
            raise RuntimeError(f"Taichi already initialised with {_STATE}; cannot switch to {want} "
                               "in the same process (run it in another process)")
        return dict(_STATE)
    if threads is None and os.environ.get("MPM_THREADS"):
        threads = int(os.environ["MPM_THREADS"])
    kwargs = dict(default_fp=ti.f64 if precision == "f64" else ti.f32, random_seed=seed,
                  offline_cache=offline_cache, log_level=ti.WARN)
    if arch == "cpu":
        kwargs.update(CPU_LOOPS, **CPU_PASSES, arch=ti.cpu)
        if threads:
            kwargs["cpu_max_num_threads"] = int(threads)
    elif arch in ("cuda", "gpu", "vulkan", "metal"):
        kwargs["arch"] = getattr(ti, arch)
    else:
        raise ValueError(f"arch: must be 'cpu', 'cuda', 'gpu', 'vulkan' or 'metal', got {arch!r}")
    if offline_cache:
        clear_stale_cache_lock()
    from engine import cpu_pool, taichi_frontend

    taichi_frontend.memoize_pos_info()  # a third of every first launch's front end (engine.taichi_frontend)
    taichi_frontend.memoize_sources()  # each function's source read once, not at every inlined call
    taichi_frontend.short_lines_as_they_are()  # an excerpt's short lines without textwrap
    taichi_frontend.class_check_from_linecache()  # each @ti.kernel's class check without inspect's module walk
    before = cpu_pool.thread_ids()
    ti.init(**kwargs)
    started = cpu_pool.thread_ids() - before
    _STATE.update(want, threads=threads or os.cpu_count(), arch=arch, pinned_cpus=[])
    if arch == "cpu":
        impl_runtime().prog.config().cpu_max_num_threads = CACHE_THREADS
        if _STATE["threads"] > 1 and os.environ.get("MPM_PIN_THREADS", "1") != "0":
            _POOL.update(started=started, tries_left=PIN_RETRIES)
            _STATE["pinned_cpus"] = cpu_pool.pin_pool_threads(_STATE["threads"], started)
    return dict(_STATE)


def ensure_pinned() -> list[int]:
    """The cores the pool's threads are bound to ([]: not pinned), trying again where init could not tell
    the pool's threads apart: a solver built then gets the owned schedule (engine.owned_schedule) rather
    than the pool's, which gains about 1.35x from a second thread where the owned one gains 1.6-1.9x."""
    if not _STATE.get("pinned_cpus") and _POOL["tries_left"] > 0:
        from engine import cpu_pool

        _POOL["tries_left"] -= 1
        _STATE["pinned_cpus"] = cpu_pool.pin_pool_threads(_STATE["threads"], _POOL["started"])
    return list(_STATE.get("pinned_cpus") or [])


def impl_runtime():
    from taichi.lang import impl

    return impl.get_runtime()


def info() -> dict:
    """The settings the runtime was initialised with ({} before init)."""
    return dict(_STATE)


def compiled_kernel_count() -> int:
    """How many kernel instances Taichi has compiled (or loaded from its cache) in this process.

    Read from Taichi's own per-kernel table of compiled instances, so it counts real compilations.
    """
    from taichi.lang import impl

    return sum(len(k.compiled_kernels) for k in impl.get_runtime().kernels)


def device_available(arch: str = "cuda") -> bool:
    """Whether Taichi can start on `arch` on this machine (probed in a child process: a process's runtime is
    fixed at its first start, and Taichi falls back to the CPU with only a warning)."""
    import subprocess
    import sys

    probe = (f"import taichi as ti; ti.init(arch=getattr(ti, {arch!r}), log_level=ti.ERROR); "
             "from taichi.lang import impl; print(impl.current_cfg().arch.name)")
    try:
        out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return out.returncode == 0 and out.stdout.strip().splitlines()[-1:] == [arch]
