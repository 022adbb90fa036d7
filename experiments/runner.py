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
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from . import checkpoint, points
from .errors import ConfigError, disk_fault
from .json_files import write_json_atomic
from .provenance import now
from .run_file_layout import RUN_FILE, Record
from .run_file_reader import read_run_file
from .run_file_writer import RunWriter
from .status import DIVERGED, FAILED, INTERRUPTED, OK


@dataclass
class RunOutcome:
    """How a run ended. `wall_time` (s) covers building the simulation and stepping it."""

    status: str
    run_path: Path | None
    wall_time: float
    substeps: int
    message: str = ""
    metrics: dict[str, float] = field(default_factory=dict)
    divergence: dict | None = None  # check, time, step, particle, detail, cfl (diverged runs)
    frames: int = 0
    traceback: str = ""
    start_time: str = ""
    end_time: str = ""

    def to_dict(self) -> dict:
        d = asdict(self)
        d["run_path"] = str(self.run_path) if self.run_path else None
        return d


def divergence_info(err: Any) -> dict:
    return {"check": err.check, "time": float(err.time), "step": int(err.step), "particle": int(err.particle),
            "detail": err.detail, "cfl": {k: float(v) for k, v in (err.cfl or {}).items()}}


def planned_snapshots(n_frames: int, every: int) -> int:
    """Snapshots of a run of frames 0..n_frames: every `every`-th frame and the last."""
    return len(set(range(0, n_frames + 1, every)) | {n_frames})


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the run file is finished as `interrupted`."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Terminated()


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
    frames of `run.nc` up to it, with a result bit-identical to an uninterrupted run."""
    from engine import SimulationDiverged

    rec = Record.coerce(record)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run_path = out_dir / RUN_FILE
    start, t0 = now(), time.perf_counter()
    substeps = frames = 0
    writer: RunWriter | None = None
    tag = checkpoint.run_tag(spec.to_dict(), rec.to_dict())
    saver = checkpoint.Checkpointer(out_dir / checkpoint.CHECKPOINT, checkpoint_every, tag)
    restore_sigterm = None
    if threading.current_thread() is threading.main_thread():
        restore_sigterm = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        n_frames = int(round(float(spec.duration) * float(spec.fps)))
        sim = spec.build(arch=arch, threads=threads)
        first, writer = 0, None
        saved = checkpoint.load(saver.path, tag) if run_path.is_file() else None
        if saved is not None and saved.frame > 0:
            try:
                sim.restore(saved.state)
                writer = RunWriter.resume(run_path, sim, frames=saved.frame + 1, snapshots=saved.snapshots)
                first, substeps, frames = saved.frame, saved.substeps, saved.frame + 1
            except (ValueError, OSError, KeyError):  # not restorable: start again from zero
                sim, writer = spec.build(arch=arch, threads=threads), None
        if writer is None:
            writer = RunWriter(run_path, sim, scene=spec.to_dict(), record=rec,
                               colors=getattr(spec, "object_colors", None), frames=n_frames + 1,
                               snapshots=planned_snapshots(n_frames, rec.every))
        for frame in sim.frames(duration=float(spec.duration), fps=float(spec.fps), sync_every=rec.every, start=first):
            substeps += int(frame.stats.substeps)
            writer.append(frame, sim, snapshot=frame.index % rec.every == 0 or frame.index == n_frames)
            frames += 1
            if 0 < frame.index < n_frames and frame.current:  # frames(start=k) continues after k >= 1
                saver.maybe_save(sim, frame=frame.index, snapshots=writer.n_snapshots, substeps=substeps,
                                 before=writer.sync)
            if progress is not None:
                progress(frame)
        status, message, div, tb = OK, "", None, ""
        writer.finish(OK, attrs={"substeps_total": substeps})
    except SimulationDiverged as err:
        status, message, div, tb = DIVERGED, str(err), divergence_info(err), ""
        substeps = int(err.step)
        if writer is not None:
            writer.finish(DIVERGED, attrs={"divergence": json.dumps(div), "substeps_total": substeps})
    except ConfigError:
        if writer is not None:
            writer.finish(FAILED, complete=False)
        raise
    except KeyboardInterrupt:
        if writer is not None:
            writer.finish(INTERRUPTED, complete=False)
        raise
    except Exception as err:
        status, message, div, tb = FAILED, f"{type(err).__name__}: {err}", None, traceback.format_exc()
        if writer is not None and not writer.closed:
            try:
                writer.finish(FAILED, complete=False, attrs={"error": message})
            except OSError:
                writer.close()
        if disk_fault(err):  # not the run's fault: no result, the checkpoint kept for the rerun
            raise
    finally:
        if restore_sigterm is not None:
            signal.signal(signal.SIGTERM, restore_sigterm)
    checkpoint.remove(saver.path)  # the run ended (ok, diverged or failed): nothing to continue
    wall = time.perf_counter() - t0
    outcome = RunOutcome(status=status, run_path=run_path if writer is not None else None, wall_time=wall,
                         substeps=substeps, message=message, divergence=div, frames=frames, traceback=tb,
                         start_time=start, end_time=now())
    specs = list(metrics or ())
    if status == OK and specs:
        try:
            from .metrics import compute

            with read_run_file(run_path) as ds:  # in memory: the same Dataset as open_run_file, ~10x faster
                outcome.metrics = compute(ds, specs)
        except Exception as err:
            outcome.status = FAILED
            outcome.message = f"metrics: {type(err).__name__}: {err}"
            outcome.traceback = traceback.format_exc()
    return outcome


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
