"""Checkpoint and restart: a run stopped after a checkpoint and resumed equals the uninterrupted run."""

from __future__ import annotations

import copy
import os
import signal

import numpy as np
import pytest
from sweep_helpers import JET, SCENE

from experiments import checkpoint
from experiments.runner import run_scene
from experiments.scene import load_scene
from experiments.storage import open_run_file

RECORD = {"fields": ["position", "velocity"], "every": 2}


def _spec(emitter: bool = False):
    scene = copy.deepcopy(SCENE)
    scene["time"].update({"duration": 0.2, "fps": 40, "fixed_dt": None})
    scene["objects"]["block"]["material"].update({"type": "snow", "E": 2.0e4})
    if emitter:
        scene["emitters"] = {"jet": copy.deepcopy(JET)}
    return load_scene(scene)


def _variables(path):
    with open_run_file(path) as ds:
        return {k: ds[k].values.copy() for k in ds.variables}, dict(ds.attrs)


class _Stop(KeyboardInterrupt):
    pass


@pytest.mark.parametrize("emitter", [False, True], ids=["snow", "emitter"])
def test_resumed_run_is_bit_identical(tmp_path, emitter):
    spec = _spec(emitter)
    whole = run_scene(spec, tmp_path / "whole", record=RECORD, checkpoint_every=None)
    assert whole.status == "ok" and whole.frames == 9

    def stop_at_5(frame):
        if frame.index == 5:
            raise _Stop()

    # a checkpoint at every frame whose state the engine holds (frames are pulled from the device in blocks
    # ending at each snapshot frame, every 2nd), then stopped after frame 5: the last checkpoint is frame 4
    with pytest.raises(KeyboardInterrupt):
        run_scene(spec, tmp_path / "cut", record=RECORD, checkpoint_every=0.0, progress=stop_at_5)
    saved = checkpoint.load(tmp_path / "cut" / checkpoint.CHECKPOINT, checkpoint.run_tag(spec.to_dict(), RECORD))
    assert saved is not None and saved.frame == 4
    with open_run_file(tmp_path / "cut" / "run.nc") as ds:
        assert ds.attrs["status"] == "interrupted" and int(ds.attrs["complete"]) == 0
        assert ds.sizes["frame"] == 6 and ds.sizes["snapshot"] == 3  # frames 0..5, snapshots 0, 2, 4

    seen = []
    resumed = run_scene(spec, tmp_path / "cut", record=RECORD, checkpoint_every=0.0,
                        progress=lambda f: seen.append(f.index))
    assert seen == [5, 6, 7, 8]  # continued after the checkpoint, not from zero
    assert resumed.status == "ok" and resumed.frames == 9 and resumed.substeps == whole.substeps
    assert not (tmp_path / "cut" / checkpoint.CHECKPOINT).exists()
    a, attrs_a = _variables(tmp_path / "whole" / "run.nc")
    b, attrs_b = _variables(tmp_path / "cut" / "run.nc")
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
    assert attrs_b["substeps_total"] == attrs_a["substeps_total"] and attrs_b["status"] == "ok"


def test_checkpoint_of_another_scene_is_ignored(tmp_path):
    spec = _spec()
    path = tmp_path / checkpoint.CHECKPOINT
    checkpoint.save(path, {"field.x": np.zeros((4, 2))}, frame=3, snapshots=2, substeps=10, tag="other")
    assert checkpoint.load(path, "other").frame == 3
    assert checkpoint.load(path, checkpoint.run_tag(spec.to_dict(), RECORD)) is None
    path.write_bytes(b"not a zip")
    assert checkpoint.load(path, "other") is None


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_finishes_the_file_as_interrupted(tmp_path, sig):
    spec = _spec()
    # Python's own SIGINT handler (KeyboardInterrupt), whatever this process inherited: a shell starts a
    # background job with SIGINT ignored, and Python then installs none
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)

    def signal_at_3(frame):
        if frame.index == 3:
            os.kill(os.getpid(), sig)

    with pytest.raises(KeyboardInterrupt):
        run_scene(spec, tmp_path, record=RECORD, checkpoint_every=None, progress=signal_at_3)
    with open_run_file(tmp_path / "run.nc") as ds:
        assert ds.attrs["status"] == "interrupted" and int(ds.attrs["complete"]) == 0
        assert ds.sizes["frame"] == 4 and np.isfinite(ds["total_energy"].values).all()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is put back
    signal.signal(signal.SIGINT, previous)
