"""Experiment layer: scene configs, sweeps, runner, executors, storage and the `sweep` CLI."""
