"""The statuses a run and a sweep point can have: one set, shared by the runner, the summary and the CLI.

A run ends `ok`, `diverged`, `failed` or `interrupted` (run.nc's `status`, DONE's `status`). The sweep's
table adds what it knows about points: `diverged (expected)`, `pending`, `running`, `damaged` (files no
longer match their DONE record) and `stale` (finished by other code than the checkout's, see
experiments.code_digest).
"""

from __future__ import annotations

OK = "ok"
DIVERGED = "diverged"
FAILED = "failed"
INTERRUPTED = "interrupted"
EXPECTED = "diverged (expected)"
PENDING = "pending"
RUNNING = "running"
DAMAGED = "damaged"  # finished, but a file no longer matches its DONE record: redone by `sweep run`
STALE = "stale"  # finished by other code (another code digest): redone by `sweep run` unless --keep-stale
BAD = (FAILED, DIVERGED)  # statuses that make `sweep run` exit 1
RETRIED = (FAILED, DIVERGED)  # finished statuses that `sweep run --retry-failed` runs again
