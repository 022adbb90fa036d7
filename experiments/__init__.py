"""Experiment layer: scene configs, sweeps, runner, executors, storage and the `sweep` CLI."""

from __future__ import annotations

from typing import Any


def open_sweep(sweep_dir: Any):
    """The sweep's metrics as an xarray Dataset over the sweep axes (see experiments.api)."""
    from .api import open_sweep as _open

    return _open(sweep_dir)


def open_run(sweep_dir: Any, rtol: float = 1e-6, **alias_values: Any):
    """One point's run.nc, lazily loaded, picked by its alias values (see experiments.api)."""
    from .api import open_run as _open

    return _open(sweep_dir, rtol=rtol, **alias_values)


__all__ = ["open_run", "open_sweep"]
