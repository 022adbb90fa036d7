"""Run one scene into `run.nc` (the sweep's point workers are in `experiments.worker`).

`run_scene(spec, out_dir)` is shared by `sweep scene` and the sweep workers:

    outcome = run_scene(spec, "out/", record={"fields": ["position"], "every": 2}, threads=2)
    outcome.status      # "ok" | "diverged" | "failed" | "interrupted"
    outcome.run_path    # out/run.nc

`recompute_metrics(point_dir)` evaluates a finished point's metrics again on its stored run.
"""

from __future__ import annotations

import json
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from . import checkpoint, points
from .errors import ConfigError
from .json_files import write_json_atomic
from .run_file_layout import RUN_FILE, Record
from .run_file_reader import read_run_file
from .run_recording import RunOutcome, RunRecording, divergence_info, planned_snapshots
from .status import DIVERGED, FAILED, INTERRUPTED, OK

__all__ = ["DIVERGED", "FAILED", "INTERRUPTED", "OK", "RunOutcome", "divergence_info", "planned_snapshots",
           "recompute_metrics", "run_scene", "sigterm_interrupts"]


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the run file is finished as `interrupted`."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Terminated()


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """Within the block, SIGTERM raises KeyboardInterrupt (in the main thread only; elsewhere nothing changes)."""
    restore = None
    if threading.current_thread() is threading.main_thread():
        restore = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        if restore is not None:
            signal.signal(signal.SIGTERM, restore)


def run_scene(spec: Any, out_dir: str | os.PathLike, *, record: Record | Mapping | None = None,
              threads: int | None = None, arch: str = "cpu", metrics: Iterable[Any] | None = None,
              progress: Callable[[Any], None] | None = None,
              checkpoint_every: float | None = checkpoint.DEFAULT_EVERY) -> RunOutcome:
    """Build `spec` (a scene spec with build/to_dict/duration/fps/object_colors), run it frame by frame into
    `out_dir/run.nc`, and return how it ended. Never raises for simulation trouble: a SimulationDiverged
    gives status "diverged", any other exception "failed" (with the traceback); a ConfigError raised while
    building is re-raised (bad input), as is KeyboardInterrupt (SIGINT, and SIGTERM in the main thread)
    after finishing the file as "interrupted". `metrics` (specs for experiments.metrics.compute) are
    evaluated on the finished file of an "ok" run. `progress(frame)` is called after each stored frame.

    Every `checkpoint_every` seconds of wall time (None: never) the engine state is saved to
    `out_dir/checkpoint.npz`; a later call on the same `out_dir` and scene continues from it, keeping the
    frames of `run.nc` up to it, with a result bit-identical to an uninterrupted run. (The writing is
    experiments.run_recording's, shared with the batched runs of experiments.batch_runner.)"""
    from engine import SimulationDiverged

    run = RunRecording(spec, out_dir, record=record, metrics=metrics, progress=progress,
                       checkpoint_every=checkpoint_every)
    with sigterm_interrupts():
        try:
            def build():
                return spec.build(arch=arch, threads=threads)

            sim, first = run.open(build(), build)
            for frame in sim.frames(duration=float(spec.duration), fps=float(spec.fps), sync_every=run.rec.every,
                                    start=first):
                run.add(frame, sim)
            run.ok()
        except SimulationDiverged as err:
            run.diverged(err)
        except ConfigError:
            run.abandon(FAILED)
            raise
        except KeyboardInterrupt:
            run.abandon(INTERRUPTED)
            raise
        except Exception as err:
            run.failed(err)
    return run.outcome()


def recompute_metrics(pdir: str | os.PathLike) -> bool:
    """Evaluate the point's metric specs again on its stored run.nc (after a metric function changed) and
    rewrite metrics.json atomically; the simulation is not rerun. False if the point has no ok run."""
    from . import metrics as registry

    pdir = Path(pdir)
    done = points.read_done(pdir)
    if done is None or done.get("status") != OK or not (pdir / RUN_FILE).is_file():
        return False
    cfg = json.loads((pdir / points.CONFIG).read_text())
    with read_run_file(pdir / RUN_FILE) as run:
        values = registry.compute(run, cfg.get("metrics") or ())
    record = json.loads((pdir / points.METRICS).read_text())
    record["metrics"] = values
    write_json_atomic(pdir / points.METRICS, record)
    points.write_done(pdir, {k: v for k, v in done.items() if k != "files"},  # the new metrics.json checksum
                      known=done.get("files"))  # run.nc unchanged: its checksum is not read again
    return True
