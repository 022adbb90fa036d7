"""Run several scenes as worlds of `engine.Batch`es, each into its own `run.nc` (`sweep run --batch N`).

    outcomes = run_batch([BatchMember(spec, dir_a, record=..., metrics=...), ...], threads=1,
                         on_end=lambda i, outcome: ...)

Every scene is built without fields (`attach=False`) and the scenes are split by `Simulation.batch_key`
(same compiled structure and size bucket); each group is stepped as one `engine.Batch`. A world's frames
go to its own `RunRecording` (experiments.run_recording, the writing `run_scene` does too), so each run
gets the file, statuses and metrics it would have alone. The batch may hand out the worlds' frames in any
order (world after world, or frame k of every world before k + 1): nothing here assumes either. A world
that diverges is recorded `diverged` and the others go on; an error while storing one world's frame fails
that world only; an error of the batch itself fails the worlds it had not finished. `on_end(i, outcome)`
is called as soon as member i has ended (its metrics computed), so that a worker killed later in the batch
keeps what was already finished. Batched runs are not checkpointed: a batch killed mid-run restarts from
frame 0.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from . import checkpoint
from .errors import disk_fault
from .run_file_layout import Record
from .run_recording import RunOutcome, RunRecording
from .runner import sigterm_interrupts
from .status import INTERRUPTED

Ended = Callable[[int, RunOutcome], None]


@dataclass
class BatchMember:
    """One scene of a batch and where its run goes (the arguments `run_scene` takes for it)."""

    spec: Any
    out_dir: str | os.PathLike
    record: Record | Mapping | None = None
    metrics: Iterable[Any] = ()
    progress: Callable[[Any], None] | None = None
    sim: Any = field(default=None, repr=False)  # the built Simulation (attach=False)


def group_by_key(sims: Sequence[Any]) -> list[list[int]]:
    """Indices of `sims` grouped by equal `batch_key`, groups in order of their first member."""
    groups: dict[Any, list[int]] = {}
    for i, sim in enumerate(sims):
        groups.setdefault(sim.batch_key, []).append(i)
    return list(groups.values())


def run_batch(members: Sequence[BatchMember], *, threads: int | None = None, arch: str = "cpu",
              on_end: Ended | None = None) -> list[RunOutcome]:
    """Run every member (see the module docstring); the outcomes in the members' order. KeyboardInterrupt
    (SIGINT, SIGTERM in the main thread) leaves the unfinished runs `interrupted` and is re-raised; a disk
    fault is re-raised (no result for the runs not yet ended)."""
    runs = [RunRecording(m.spec, m.out_dir, record=m.record, metrics=m.metrics, progress=m.progress,
                         checkpoint_every=None) for m in members]
    outcomes: list[RunOutcome | None] = [None] * len(members)

    def end(i: int) -> None:
        outcomes[i] = runs[i].outcome()
        if on_end is not None:
            on_end(i, outcomes[i])

    with sigterm_interrupts():
        try:
            built = []
            for i, (m, run) in enumerate(zip(members, runs, strict=True)):
                checkpoint.remove(run.saver.path)  # a batched run starts from frame 0: what an earlier
                run.run_path.unlink(missing_ok=True)  # attempt kept to continue from is moot
                try:
                    m.sim = m.spec.build(arch=arch, threads=threads, attach=False)
                    built.append(i)
                except Exception as err:  # this scene does not build: it fails alone
                    run.failed(err)
                    end(i)
            sims = [members[i].sim for i in built]
            for group in group_by_key(sims):
                _step_group([built[k] for k in group], members, runs, end)
        except KeyboardInterrupt:
            for i, run in enumerate(runs):
                if outcomes[i] is None:
                    run.abandon(INTERRUPTED)
            raise
    return [o for o in outcomes if o is not None]


def _step_group(idx: list[int], members: Sequence[BatchMember], runs: list[RunRecording],
                end: Callable[[int], None]) -> None:
    """Step the members `idx` (one batch_key) as one engine.Batch, each world's frames into its run. An
    error of `end` (the point's files) is the worker's and goes up; one of the batch fails its worlds."""
    from engine import Batch, SimulationDiverged

    group_runs = [runs[i] for i in idx]
    sims = [members[i].sim for i in idx]
    events = Batch(sims).frames([float(r.spec.duration) for r in group_runs], [float(r.spec.fps) for r in group_runs],
                                sync_every=[r.rec.every for r in group_runs])
    while True:
        try:
            w, event = next(events)
        except StopIteration:
            break
        except Exception as err:  # the batch itself failed: every world it had not finished
            if disk_fault(err):
                raise
            for w, run in enumerate(group_runs):
                if not run.ended:
                    run.failed(err)
                    end(idx[w])
            return
        run = group_runs[w]
        if run.ended:  # failed while storing an earlier frame: the rest of its world is dropped
            continue
        try:
            if isinstance(event, SimulationDiverged):
                run.diverged(event)
            else:
                if run.writer is None:  # its world's fields exist from its first frame on
                    run.open(sims[w])
                run.add(event, sims[w])
                if run.is_last(event):
                    run.ok()
        except Exception as err:
            run.failed(err)  # re-raises a disk fault
        if run.ended:
            end(idx[w])
    for w, run in enumerate(group_runs):  # a world the batch never finished (it should not happen)
        if not run.ended:
            _fail(run, RuntimeError(f"the batch ended before world {w} reached its last frame"))
            end(idx[w])


def _fail(run: RunRecording, err: Exception) -> None:
    try:
        raise err
    except Exception as raised:  # so that the traceback is the error's own
        run.failed(raised)
