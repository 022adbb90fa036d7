"""Bad input stopped at the door: a corpus of malformed configs and CLI calls, one defect each.

Every case must exit with code 2 and one message that names the key path and the file, print no
traceback, and write nothing (no results folder). Add a case for every new class of bad input found.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from sweep_helpers import EXPERIMENT, SCENE

from experiments import cli
from experiments.overrides import set_path

EMITTER = {"position": [0.2, 0.8], "direction": [1.0, 0.0], "width": 0.05, "speed": 1.0,
           "material": {"type": "water", "bulk_modulus": 2.0e4, "density": 1000.0}}
BOWTIE = {"type": "polygon", "vertices": [[0, 0], [0.2, 0.2], [0.2, 0], [0, 0.2]]}


def _exp(**sets):
    return ("exp", sets)


def _scene(**sets):
    return ("scene", sets)


# (id, edits, extra CLI args, text the message must contain (the key path), file named in it)
CASES = [
    # experiment keys
    ("exp-unknown-key", _exp(colour="red"), [], "colour", "exp.yaml"),
    ("exp-name-chars", _exp(name="a b/c"), [], "name", "exp.yaml"),
    ("exp-name-too-long", _exp(name="n" * 300), [], "--out", None),
    ("exp-sweep-string", _exp(sweep="E"), [], "sweep", "exp.yaml"),
    ("exp-axis-no-alias", _exp(**{"sweep[0].alias": None}), [], "sweep[0].alias", "exp.yaml"),
    ("exp-axis-two-sources", _exp(**{"sweep[0].linspace": {"start": 1, "stop": 2, "num": 2}}), [], "sweep.E",
     "exp.yaml"),
    ("exp-axis-no-source", _exp(**{"sweep[0].values": None}), [], "sweep.E", "exp.yaml"),
    ("exp-logspace-exponents", _exp(**{"sweep[0].values": None, "sweep[0].logspace": {"start": -3, "stop": 3,
                                                                                       "num": 3}}),
     [], "sweep.E", "exp.yaml"),
    ("exp-linspace-num-0", _exp(**{"sweep[0].values": None, "sweep[0].linspace": {"start": 1, "stop": 2, "num": 0}}),
     [], "sweep.E.linspace.num", "exp.yaml"),
    ("exp-range-step-0", _exp(**{"sweep[0].values": None, "sweep[0].range": {"start": 1, "stop": 2, "step": 0}}),
     [], "sweep.E.range", "exp.yaml"),
    ("exp-axis-path-unknown", _exp(**{"sweep[0].path": "objects.block.material.Q"}), [], "sweep.E.path", "exp.yaml"),
    ("exp-axis-repeated-values", _exp(**{"sweep[0].values": [1e3, 1e3]}), [], "sweep.E", "exp.yaml"),
    ("exp-axis-values-nan", _exp(**{"sweep[0].values": [1e3, float("nan")]}), [], "sweep.E.values[1]", "exp.yaml"),
    ("exp-alias-reserved", _exp(**{"sweep[0].alias": "status"}), [], "sweep.status.alias", "exp.yaml"),
    ("exp-alias-not-identifier", _exp(**{"sweep[0].alias": "1E"}), [], "sweep", "exp.yaml"),
    ("exp-metric-unknown", _exp(**{"metrics[0].name": "speediest"}), [], "metrics[0].name", "exp.yaml"),
    ("exp-metric-param-unknown", _exp(**{"metrics[0].params": {"object": "block"}}), [], "metrics[0].params",
     "exp.yaml"),
    ("exp-metric-object-missing", _exp(**{"metrics[0]": {"name": "bounce_height", "params": {"object": "ball"}}}),
     [], "metrics[0].params.object", "exp.yaml"),
    ("exp-metric-default-object-missing", _exp(**{"metrics[0]": {"name": "penetration_depth"}}), [],
     "metrics[0].name", "exp.yaml"),
    ("exp-metric-duplicate-column", _exp(**{"metrics[1].name": "max_speed"}), [], "metrics", "exp.yaml"),
    ("exp-record-field", _exp(**{"record.fields": ["colour"]}), [], "record.fields", "exp.yaml"),
    ("exp-record-every-0", _exp(**{"record.every": 0}), [], "record.every", "exp.yaml"),
    ("exp-repeats-0", _exp(repeats=0), [], "repeats", "exp.yaml"),
    ("exp-repeats-string", _exp(repeats="many"), [], "repeats", "exp.yaml"),
    ("exp-expect-alias", _exp(expect_diverged=[{"Q": 1}]), [], "expect_diverged[0].Q", "exp.yaml"),
    ("exp-expect-op", _exp(expect_diverged=[{"E": {"about": 1}}]), [], "expect_diverged[0].E", "exp.yaml"),
    ("exp-profile-unknown-key", _exp(profiles={"quick": {"colour": 1}}), ["--profile", "quick"],
     "profiles.quick.colour", "exp.yaml"),
    ("exp-profile-bad-value", _exp(profiles={"quick": {"repeats": 0}}), ["--profile", "quick"],
     "profiles.quick.repeats", "exp.yaml"),
    ("exp-profile-bad-record", _exp(profiles={"quick": {"record": {"every": -1}}}), ["--profile", "quick"],
     "profiles.quick.record.every", "exp.yaml"),
    ("exp-profile-missing", _exp(), ["--profile", "nope"], "--profile", "exp.yaml"),
    ("exp-scene-missing-file", _exp(scene="nope.yaml"), [], "scene", "exp.yaml"),
    ("exp-scene-number", _exp(scene=5), [], "scene", "exp.yaml"),
    ("exp-scene-sets-unknown", _exp(scene_sets={"objects.block.material.Q": 1}), [], "objects.block.material.Q",
     "scene.yaml"),
    ("exp-duration-inf", _exp(scene_sets={"time.duration": float("inf")}), [], "scene_sets.time.duration",
     "exp.yaml"),
    # scene keys
    ("scene-E-string", _scene(**{"objects.block.material.E": "stiff"}), [], "scene.objects.block.material.E",
     "scene.yaml"),
    ("scene-E-negative", _scene(**{"objects.block.material.E": -5.0}), [], "scene.objects.block.material.E",
     "scene.yaml"),
    ("scene-nu-half", _scene(**{"objects.block.material.nu": 0.5}), [], "scene.objects.block.material.nu",
     "scene.yaml"),
    ("scene-density-zero", _scene(**{"objects.block.material.density": 0.0}), [],
     "scene.objects.block.material.density", "scene.yaml"),
    ("scene-material-type", _scene(**{"objects.block.material.type": "jelly"}), [],
     "scene.objects.block.material.type", "scene.yaml"),
    ("scene-position-nan", _scene(**{"objects.block.position": [float("nan"), 0.3]}), [],
     "scene.objects.block.position[0]", "scene.yaml"),
    ("scene-velocity-inf", _scene(**{"objects.block.velocity": [0.0, float("-inf")]}), [],
     "scene.objects.block.velocity[1]", "scene.yaml"),
    ("scene-position-short", _scene(**{"objects.block.position": [0.5]}), [], "scene.objects.block.position",
     "scene.yaml"),
    ("scene-outside-domain", _scene(**{"objects.block.position": [0.95, 0.3]}), [], "scene.objects.block.position",
     "scene.yaml"),
    ("scene-duration-inf", _scene(**{"time.duration": float("inf")}), [], "scene.time.duration", "scene.yaml"),
    ("scene-duration-zero", _scene(**{"time.duration": 0.0}), [], "scene.time.duration", "scene.yaml"),
    ("scene-fps-string", _scene(**{"time.fps": "fast"}), [], "scene.time.fps", "scene.yaml"),
    ("scene-cfl-2", _scene(**{"time.cfl": 2.0}), [], "scene.time.cfl", "scene.yaml"),
    ("scene-gravity-inf", _scene(gravity=[0.0, float("-inf")]), [], "scene.gravity[1]", "scene.yaml"),
    ("scene-gravity-3", _scene(gravity=[0.0, -9.81, 0.0]), [], "scene.gravity", "scene.yaml"),
    ("scene-dim-4", _scene(**{"domain.dim": 4}), [], "scene.domain.dim", "scene.yaml"),
    ("scene-size-dims", _scene(**{"domain.size": [1.0, 1.0, 1.0]}), [], "scene.domain.size", "scene.yaml"),
    ("scene-n-grid-small", _scene(**{"domain.n_grid": 2}), [], "scene.domain.n_grid", "scene.yaml"),
    ("scene-n-grid-huge", _scene(**{"domain.n_grid": 400000, "objects.block.sampling": {"count": 48}}), [],
     "scene.domain.n_grid", "scene.yaml"),
    ("scene-ppc-huge", _scene(**{"objects.block.sampling": {"ppc": 1.0e11}}), [], "scene.objects.block.sampling",
     "scene.yaml"),
    ("scene-emitter-rate-huge", _scene(emitters={"jet": {**EMITTER, "rate": 5.0e11}}), [],
     "scene.emitters.jet.rate", "scene.yaml"),
    ("scene-emitter-direction-zero", _scene(emitters={"jet": {**EMITTER, "direction": [0.0, 0.0]}}), [],
     "scene.emitters.jet.direction", "scene.yaml"),
    ("scene-emitter-stop-before-start", _scene(emitters={"jet": {**EMITTER, "start": 0.5, "stop": 0.1}}), [],
     "scene.emitters.jet.stop", "scene.yaml"),
    ("scene-E-stiff-forever", _scene(**{"objects.block.material.E": 1.0e30, "time.fixed_dt": None}), [],
     "scene.objects.block.material", "scene.yaml"),
    ("scene-fixed-dt-tiny", _scene(**{"time.fixed_dt": 1.0e-12}), [], "scene.time.fixed_dt", "scene.yaml"),
    ("scene-polygon-self-intersecting", _scene(**{"objects.block.shape": BOWTIE}), [],
     "scene.objects.block.shape", "scene.yaml"),
    ("scene-polygon-flat", _scene(**{"objects.block.shape": {"type": "polygon",
                                                             "vertices": [[0, 0], [0.1, 0], [0.2, 0]]}}), [],
     "scene.objects.block.shape", "scene.yaml"),
    ("scene-shape-type", _scene(**{"objects.block.shape.type": "blob"}), [], "scene.objects.block.shape.type",
     "scene.yaml"),
    ("scene-image-not-image", _scene(**{"objects.block.shape": {"type": "image", "path": "fake.png", "size": 0.2}}),
     [], "scene.objects.block.shape", "scene.yaml"),
    ("scene-sampling-both", _scene(**{"objects.block.sampling": {"ppc": 4, "count": 10}}), [],
     "scene.objects.block.sampling.count", "scene.yaml"),
    ("scene-self-weight-too-soft", _scene(**{"objects.block.self_weight": "confined"}), [],
     "scene.objects.block.self_weight", "scene.yaml"),  # E = 1e3 Pa cannot hold a 0.25 m column
    ("scene-self-weight-neo-hookean", _scene(**{"objects.block.self_weight": "confined",
                                               "objects.block.material.model": "neo_hookean"}), [],
     "scene.objects.block.self_weight", "scene.yaml"),
    ("scene-wall-type", _scene(walls={"default": {"type": "bouncy"}}), [], "scene.walls.default.type", "scene.yaml"),
    ("scene-wall-3d-side", _scene(walls={"front": {"type": "slip"}}), [], "scene.walls.front", "scene.yaml"),
    ("scene-color", _scene(**{"objects.block.color": "not-a-colour"}), [], "scene.objects.block.color",
     "scene.yaml"),
    ("scene-unknown-key", _scene(**{"objects.block.spin": 1.0}), [], "scene.objects.block.spin", "scene.yaml"),
    ("scene-profile-bad-value", _scene(profiles={"quick": {"time": {"duration": -1.0}}}),
     ["--set", "scene_profile=quick"], "scene.profiles.quick.time.duration", "scene.yaml"),
    ("scene-profile-nan", _scene(profiles={"quick": {"time": {"fps": float("nan")}}}),
     ["--set", "scene_profile=quick"], "scene.profiles.quick.time.fps", "scene.yaml"),
    # command line
    ("cli-set-no-equals", _exp(), ["--set", "repeats"], "--set", None),
    ("cli-set-unknown-exp-key", _exp(), ["--set", "colour=1"], "--set colour", "exp.yaml"),
    ("cli-set-axis-index", _exp(), ["--set", "sweep.5.values=[1]"], "--set sweep.5.values", "exp.yaml"),
    ("cli-set-scene-string", _exp(), ["--set", "scene.objects.block.material.E=stiff"],
     "scene.objects.block.material.E", "scene.yaml"),
    ("cli-set-scene-nan", _exp(), ["--set", "scene.gravity=[0, .nan]"], "gravity[1]", "exp.yaml"),
    ("cli-jobs-0", _exp(), ["--jobs", "0"], "--jobs", None),
    ("cli-batch-0", _exp(), ["--batch", "0"], "--batch", None),
    ("cli-batch-word", _exp(), ["--batch", "many"], "--batch", None),
    ("cli-only-alias", _exp(), ["--only", "Q=1"], "--only Q", None),
    ("cli-only-value", _exp(), ["--only", "E=5"], "--only E", None),
    ("cli-address-local", _exp(), ["--address", "tcp://x:1", "--executor", "local"], "--address", None),
    ("cli-out-is-file", _exp(), ["--out", "afile"], "--out", None),
    ("cli-out-under-file", _exp(), ["--out", "afile/sub"], "--out", None),
    ("cli-out-name-too-long", _exp(), ["--out", "x" * 300], "--out", None),
]


def _write_case(tmp: Path, edits) -> Path:
    kind, sets = edits
    exp, scene = copy.deepcopy(EXPERIMENT), copy.deepcopy(SCENE)
    target = exp if kind == "exp" else scene
    for path, value in sets.items():
        target = set_path(target, path, value)
    exp, scene = (target, scene) if kind == "exp" else (exp, target)
    (tmp / "scene.yaml").write_text(yaml.safe_dump(scene, sort_keys=False))
    (tmp / "exp.yaml").write_text(yaml.safe_dump(exp, sort_keys=False))
    (tmp / "afile").write_text("a file, not a folder\n")
    (tmp / "fake.png").write_text("not an image\n")
    return tmp / "exp.yaml"


def _run(tmp: Path, args: list[str], capsys) -> tuple[int, str]:
    rc = cli.main([str(a) for a in args])
    return rc, capsys.readouterr().err


def _assert_stopped(tmp: Path, rc: int, err: str, where: str, file: str | None) -> None:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert rc == 2, err
    assert "Traceback" not in err
    assert len(lines) == 1 and ": error: " in lines[0], err  # one message
    assert where in lines[0], (where, err)
    if file:
        assert file in lines[0], (file, err)
    assert not (tmp / "results").exists() and not (tmp / "out").exists()  # nothing written


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_stopped(case, tmp_path, monkeypatch, capsys):
    name, edits, extra, where, file = case
    monkeypatch.chdir(tmp_path)
    f = _write_case(tmp_path, edits)
    out = [] if "--out" in extra or name == "exp-name-too-long" else ["--out", "out"]
    rc, err = _run(tmp_path, ["run", f, *out, *extra], capsys)
    _assert_stopped(tmp_path, rc, err, where, file)


RAW = [
    ("exp-binary", "exp.yaml", b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not a UTF-8", "exp.yaml"),
    ("exp-yaml-syntax", "exp.yaml", b"name: [unclosed\n", "invalid YAML", "exp.yaml"),
    ("exp-list", "exp.yaml", b"- 1\n- 2\n", "mapping", "exp.yaml"),
    ("exp-empty", "exp.yaml", b"", "mapping", "exp.yaml"),
    ("scene-binary", "scene.yaml", b"\xff\xfe\x00bad", "not a UTF-8", "scene.yaml"),
    ("scene-yaml-tab", "scene.yaml", b"name: tiny\n\tdomain: 1\n", "invalid YAML", "scene.yaml"),
]


@pytest.mark.parametrize("case", RAW, ids=[c[0] for c in RAW])
def test_unreadable_files_are_stopped(case, tmp_path, monkeypatch, capsys):
    name, target, data, where, file = case
    monkeypatch.chdir(tmp_path)
    f = _write_case(tmp_path, ("exp", {}))
    (tmp_path / target).write_bytes(data)
    rc, err = _run(tmp_path, ["run", f, "--out", "out"], capsys)
    _assert_stopped(tmp_path, rc, err, where, file)


SWEEP_JSON = [
    ("sweep-json-list", [1, 2]),
    ("sweep-json-no-points", {"name": "x", "aliases": []}),
    ("sweep-json-bad-point", {"name": "x", "aliases": ["E"], "points": [{"values": {}}]}),
]


@pytest.mark.parametrize("command", ["status", "collect"])
@pytest.mark.parametrize("case", SWEEP_JSON, ids=[c[0] for c in SWEEP_JSON])
def test_malformed_sweep_dir_is_stopped(case, command, tmp_path, capsys):
    d = tmp_path / "sweep"
    d.mkdir()
    (d / "sweep.json").write_text(json.dumps(case[1]))
    rc, err = _run(tmp_path, [command, d], capsys)
    assert rc == 2 and "Traceback" not in err and "sweep.json" in err, err


def test_corpus_size():
    assert len(CASES) + len(RAW) + 2 * len(SWEEP_JSON) >= 60


def test_stiffness_refusal_can_be_forced(tmp_path, monkeypatch, capsys):
    """E = 1e30 is refused for its substep count; --force lets it through to `sweep plan`-like loading."""
    from experiments.config import load_plan

    monkeypatch.chdir(tmp_path)
    f = _write_case(tmp_path, ("scene", {"objects.block.material.E": 1.0e30, "time.fixed_dt": None}))
    plan = load_plan(f, force=True)
    assert len(plan.points) == 2


def test_set_into_logspace_changes_one_key(tmp_path):
    from experiments.config import load_plan

    f = _write_case(tmp_path, ("exp", {"sweep[0].values": None,
                                       "sweep[0].logspace": {"start": 1e3, "stop": 1e5, "num": 3}}))
    plan = load_plan(f, sets={"sweep.E.logspace.num": 5})
    assert np.allclose([p.values["E"] for p in plan.points], np.geomspace(1e3, 1e5, 5))


def test_read_only_out_is_stopped(tmp_path, monkeypatch, capsys):
    """--out inside a read-only file system (a tmpfs mounted ro when this runs as root)."""
    import os
    import shutil
    import subprocess

    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0 or not shutil.which("mount") or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)]).returncode:
        pytest.skip("needs root to mount a read-only tmpfs")
    try:
        monkeypatch.chdir(tmp_path)
        f = _write_case(tmp_path, ("exp", {}))
        rc, err = _run(tmp_path, ["run", f, "--out", ro / "out"], capsys)
        assert rc == 2 and "not writable" in err and "--out" in err and "Traceback" not in err, err
        assert not (ro / "out").exists()
    finally:
        subprocess.run(["umount", str(ro)])
