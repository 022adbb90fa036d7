"""What one run writes while it is stepped, whoever steps it: `RunRecording`.

Both ways of running a scene share it: `experiments.runner.run_scene` (one simulation, its own frames) and
`experiments.batch_runner.run_batch` (worlds of an `engine.Batch`, frames of several runs interleaved).

    rec = RunRecording(spec, out_dir, record=..., metrics=..., progress=..., checkpoint_every=300.0)
    sim, first = rec.open(sim, rebuild)      # run.nc laid out (or resumed from the checkpoint)
    rec.add(frame, sim)                      # every frame: appended, checkpointed, progress reported
    rec.ok() | rec.diverged(err) | rec.failed(err) | rec.abandon(INTERRUPTED)
    outcome = rec.outcome()                  # RunOutcome, metrics computed on an ok run
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from . import checkpoint
from .errors import disk_fault
from .provenance import now
from .run_file_layout import RUN_FILE, Record
from .run_file_reader import read_run_file
from .run_file_writer import RunWriter
from .status import DIVERGED, FAILED, OK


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


class RunRecording:
    """One run's output: `out_dir/run.nc` written frame by frame, its checkpoints (`checkpoint_every` s of
    wall time; None: never), the substeps and frames counted, and how the run ended. The clock of
    `wall_time` starts when the recording is made (before the simulation is built)."""

    def __init__(self, spec: Any, out_dir: str | os.PathLike, *, record: Record | Mapping | None = None,
                 metrics: Iterable[Any] | None = None, progress: Callable[[Any], None] | None = None,
                 checkpoint_every: float | None = checkpoint.DEFAULT_EVERY):
        self.spec, self.rec = spec, Record.coerce(record)
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.run_path = self.out_dir / RUN_FILE
        self.metric_specs, self.progress = list(metrics or ()), progress
        self.start, self.t0 = now(), time.perf_counter()
        self.n_frames = int(round(float(spec.duration) * float(spec.fps)))
        self.substeps = self.frames = 0
        self.writer: RunWriter | None = None
        self.saver = checkpoint.Checkpointer(self.out_dir / checkpoint.CHECKPOINT, checkpoint_every,
                                             checkpoint.run_tag(spec.to_dict(), self.rec.to_dict()))
        self.status: str | None = None  # set when the run ended
        self.message, self.div, self.tb = "", None, ""

    @property
    def ended(self) -> bool:
        return self.status is not None

    def open(self, sim: Any, rebuild: Callable[[], Any] | None = None) -> tuple[Any, int]:
        """Lay out run.nc for `sim`, or continue it from the point's checkpoint when there is one for this
        scene (`sim` restored; `rebuild()` gives a fresh simulation if the checkpoint does not restore).
        Returns the simulation to step and the frame to start after (0: from the start)."""
        saved = checkpoint.load(self.saver.path, self.saver.tag) if rebuild and self.run_path.is_file() else None
        if saved is not None and saved.frame > 0:
            try:
                sim.restore(saved.state)
                self.writer = RunWriter.resume(self.run_path, sim, frames=saved.frame + 1, snapshots=saved.snapshots)
                self.substeps, self.frames = saved.substeps, saved.frame + 1
                return sim, saved.frame
            except (ValueError, OSError, KeyError):  # not restorable: start again from zero
                sim = rebuild()
        self.writer = RunWriter(self.run_path, sim, scene=self.spec.to_dict(), record=self.rec,
                                colors=getattr(self.spec, "object_colors", None), frames=self.n_frames + 1,
                                snapshots=planned_snapshots(self.n_frames, self.rec.every))
        return sim, 0

    def add(self, frame: Any, sim: Any) -> None:
        """Store one frame (a particle snapshot every `record.every` frames and at the last), checkpoint when
        due, report progress."""
        self.substeps += int(frame.stats.substeps)
        self.writer.append(frame, sim, snapshot=frame.index % self.rec.every == 0 or frame.index == self.n_frames)
        self.frames += 1
        if 0 < frame.index < self.n_frames and frame.current:  # frames(start=k) continues after k >= 1
            self.saver.maybe_save(sim, frame=frame.index, snapshots=self.writer.n_snapshots,
                                  substeps=self.substeps, before=self.writer.sync)
        if self.progress is not None:
            self.progress(frame)

    def is_last(self, frame: Any) -> bool:
        return frame.index == self.n_frames

    # ------------------------------------------------------------------ how it ended
    def ok(self) -> None:
        self.writer.finish(OK, attrs={"substeps_total": self.substeps})
        self._ended(OK)

    def diverged(self, err: Any) -> None:
        self.div, self.message, self.substeps = divergence_info(err), str(err), int(err.step)
        if self.writer is not None:
            self.writer.finish(DIVERGED, attrs={"divergence": json.dumps(self.div), "substeps_total": self.substeps})
        self._ended(DIVERGED)

    def failed(self, err: Exception) -> None:
        """Any other exception: status failed with its traceback (call from its `except`). A disk fault is
        re-raised: not the run's fault, no result, the checkpoint kept for the rerun."""
        self.message, self.tb = f"{type(err).__name__}: {err}", traceback.format_exc()
        if self.writer is not None and not self.writer.closed:
            try:
                self.writer.finish(FAILED, complete=False, attrs={"error": self.message})
            except OSError:
                self.writer.close()
        if disk_fault(err):
            raise err
        self._ended(FAILED)

    def abandon(self, status: str) -> None:
        """Stopped from outside (bad input, interrupted): the file stays unfinished (complete=0), the
        checkpoint stays for a resume."""
        if self.writer is not None:
            self.writer.finish(status, complete=False)

    def _ended(self, status: str) -> None:
        self.status = status
        checkpoint.remove(self.saver.path)  # the run ended (ok, diverged or failed): nothing to continue

    def outcome(self) -> RunOutcome:
        """How the run ended, with the metrics of an ok run (a metric that raises makes it failed)."""
        out = RunOutcome(status=self.status or FAILED, run_path=self.run_path if self.writer is not None else None,
                         wall_time=time.perf_counter() - self.t0, substeps=self.substeps, message=self.message,
                         divergence=self.div, frames=self.frames, traceback=self.tb, start_time=self.start,
                         end_time=now())
        if out.status == OK and self.metric_specs:
            try:
                from .metrics import compute

                with read_run_file(self.run_path) as ds:  # in memory: the same Dataset as open_run_file, ~10x faster
                    out.metrics = compute(ds, self.metric_specs)
            except Exception as err:
                out.status = FAILED
                out.message = f"metrics: {type(err).__name__}: {err}"
                out.traceback = traceback.format_exc()
        return out
