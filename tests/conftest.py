"""Shared test set-up: one Taichi CPU runtime per test process, two threads at most."""

import os

os.environ.setdefault("MPM_THREADS", "2")
os.environ.setdefault("MPLBACKEND", "Agg")
