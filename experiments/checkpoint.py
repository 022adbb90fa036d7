"""Engine checkpoints of a running point: `POINT_DIR/checkpoint.npz`, written atomically.

The engine only hands its state over as arrays (`Simulation.state()` / `restore()`); this module stores
it with what the run file needs to continue (the frame the state belongs to, the snapshots written up
to it, the substeps so far) and the hash of the scene and record it was taken for, so a checkpoint of
another scene is never restored.

    cp = Checkpointer(out_dir / CHECKPOINT, every=300.0, tag=run_tag(scene, record))
    cp.maybe_save(sim, frame=i, snapshots=writer.n_snapshots, substeps=n, before=writer.sync)
    state = load(out_dir / CHECKPOINT, tag)      # None: missing, unreadable or of another run
"""

from __future__ import annotations

import os
import time
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .points import CHECKPOINT, content_hash  # noqa: F401 - CHECKPOINT re-exported for run_scene

DEFAULT_EVERY = 300.0  # s of wall time between checkpoints (experiment key checkpoint.every)
META = ("meta.frame", "meta.snapshots", "meta.substeps", "meta.tag")


@dataclass
class Saved:
    """A checkpoint read back: the engine state at the end of frame `frame`."""

    frame: int
    snapshots: int
    substeps: int
    state: dict[str, np.ndarray]


def run_tag(scene: Mapping, record: Mapping) -> str:
    """What a checkpoint belongs to: the hash of the resolved scene and what is recorded."""
    return content_hash({"scene": scene, "record": record})


def save(path: str | os.PathLike, state: Mapping[str, np.ndarray], *, frame: int, snapshots: int,
         substeps: int, tag: str) -> None:
    """Write the checkpoint under a temporary name, fsync, then rename it into place."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    arrays = {**state, "meta.frame": np.int64(frame), "meta.snapshots": np.int64(snapshots),
              "meta.substeps": np.int64(substeps), "meta.tag": np.array(tag)}
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load(path: str | os.PathLike, tag: str) -> Saved | None:
    """The checkpoint at `path` if it is readable and was taken for `tag`, else None."""
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    if any(k not in data for k in META) or str(data["meta.tag"]) != tag:
        return None
    return Saved(frame=int(data["meta.frame"]), snapshots=int(data["meta.snapshots"]),
                 substeps=int(data["meta.substeps"]),
                 state={k: v for k, v in data.items() if not k.startswith("meta.")})


def remove(path: str | os.PathLike) -> None:
    Path(path).unlink(missing_ok=True)


class Checkpointer:
    """Saves a checkpoint at a frame end once `every` seconds of wall time have passed since the last one."""

    def __init__(self, path: str | os.PathLike, every: float | None, tag: str,
                 clock: Callable[[], float] = time.monotonic):
        self.path, self.every, self.tag, self.clock = Path(path), every, tag, clock
        self._last = clock()

    def due(self) -> bool:
        return self.every is not None and self.clock() - self._last >= self.every

    def maybe_save(self, sim: Any, *, frame: int, snapshots: int, substeps: int,
                   before: Callable[[], None] | None = None) -> bool:
        if not self.due():
            return False
        if before is not None:
            before()  # the run file holds every frame up to this one before the state is saved
        save(self.path, sim.state(), frame=frame, snapshots=snapshots, substeps=substeps, tag=self.tag)
        self._last = self.clock()
        return True
