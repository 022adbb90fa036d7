"""One Taichi runtime per process: arch, thread count and float precision are fixed at first use."""

from __future__ import annotations

import os

import taichi as ti

_STATE: dict = {}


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
        kwargs["arch"] = ti.cpu
        if threads:
            kwargs["cpu_max_num_threads"] = int(threads)
    elif arch in ("cuda", "gpu", "vulkan", "metal"):
        kwargs["arch"] = getattr(ti, arch)
    else:
        raise ValueError(f"arch: must be 'cpu', 'cuda', 'gpu', 'vulkan' or 'metal', got {arch!r}")
    ti.init(**kwargs)
    _STATE.update(want, threads=threads or os.cpu_count(), arch=arch)
    return dict(_STATE)


def info() -> dict:
    """The settings the runtime was initialised with ({} before init)."""
    return dict(_STATE)


def compiled_kernel_count() -> int:
    """How many kernel instances Taichi has compiled (or loaded from its cache) in this process.

    Read from Taichi's own per-kernel table of compiled instances, so it counts real compilations.
    """
    from taichi.lang import impl

    return sum(len(k.compiled_kernels) for k in impl.get_runtime().kernels)
