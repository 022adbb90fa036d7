"""A point's identity comes from the code: the code digest covers the engine, scene building, metrics and
the run file's layout; `sweep status` and `sweep run` name the points that other code ran, and rerun them
unless `--keep-stale`."""

from __future__ import annotations

import json
import shutil

import pytest
from sweep_helpers import ROOT, sweep, write

from experiments import cli, code_digest, points
from experiments.config import load_plan
from experiments.storage import LAYOUT_VERSION, write_json_atomic
from experiments.summary import SWEEP_FILE
from experiments.sweep import point_config


def _engine_copy(dest):
    shutil.copytree(ROOT / "engine", dest, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def test_digest_is_the_same_in_every_checkout_and_changes_with_an_engine_file(tmp_path):
    a = _engine_copy(tmp_path / "checkout_a" / "engine")
    b = _engine_copy(tmp_path / "elsewhere" / "b" / "engine")
    base = code_digest.digest_of({"engine": a})
    assert base == code_digest.digest_of({"engine": b})  # path-independent: relative names and bytes only
    (b / "__pycache__").mkdir(exist_ok=True)
    (b / "__pycache__" / "solver.cpython-311.pyc").write_bytes(b"compiled")
    (b / "notes.txt").write_text("not source\n")
    assert code_digest.digest_of({"engine": b}) == base  # only *.py source counts
    solver = b / "solver.py"
    solver.write_bytes(solver.read_bytes() + b"GRAVITY_SCALE = 1.0\n")  # one line more
    changed = code_digest.digest_of({"engine": b})
    assert changed != base and len(changed) == code_digest.LENGTH
    solver.write_bytes((a / "solver.py").read_bytes())
    assert code_digest.digest_of({"engine": b}) == base
    (b / "walls_extra.py").write_text("X = 1\n")  # a new engine module
    assert code_digest.digest_of({"engine": b}) != base
    assert code_digest.digest_of({"engine": a}, {"storage_layout": 2}) != code_digest.digest_of(
        {"engine": a}, {"storage_layout": 1})


def test_process_digest_covers_engine_scene_metrics_and_layout(tmp_path, monkeypatch):
    folders = code_digest.source_folders()
    assert set(folders) == {"engine", "experiments/scene", "experiments/metrics"}
    assert (folders["engine"] / "solver.py").is_file() and (folders["experiments/scene"] / "build.py").is_file()
    now = code_digest.code_digest()
    assert now == code_digest.code_digest() == code_digest.digest_of(folders, {"storage_layout": LAYOUT_VERSION})
    copy = _engine_copy(tmp_path / "engine")
    (copy / "solver.py").write_text((copy / "solver.py").read_text() + "\n# another wall rule\n")
    monkeypatch.setattr(code_digest, "source_folders", lambda: {**folders, "engine": copy})
    code_digest.code_digest.cache_clear()
    try:
        assert code_digest.code_digest() != now
    finally:
        code_digest.code_digest.cache_clear()


OTHER = "0123456789abcdef"  # the digest of some other code


def _finished_by_hand(tmp_path):
    """A sweep of two finished points written by hand: the first run by other code, the second by this."""
    plan = load_plan(write(tmp_path))
    out = tmp_path / "out"
    write_json_atomic(out / SWEEP_FILE, plan.to_dict())
    dirs = []
    for i, p in enumerate(plan.points):
        pdir = points.point_dir(out, p.key)
        points.prepare(pdir, {**point_config(plan, p, 1), **({"code": OTHER} if i == 0 else {})})
        write_json_atomic(pdir / points.METRICS, {"status": "ok", "metrics": {"max_speed": 1.0}, "divergence": None})
        points.write_done(pdir, {"status": "ok", "wall_time": 1.0, "substeps": 10, "divergence": None, "message": ""})
        dirs.append(pdir)
    return plan, out, dirs


def test_stale_point_is_reported_and_rerun_or_kept(tmp_path, capsys):
    f = tmp_path / "exp.yaml"
    plan, out, (old, current) = _finished_by_hand(tmp_path)
    code = code_digest.code_digest()
    assert points.stored_code(old) == OTHER and points.stored_code(current) == code
    rc = cli.main(["status", str(out)])
    text = capsys.readouterr().out
    assert rc == 1 and f"stale point {old.name}" in text and OTHER in text and code in text, text
    assert f"stale point {current.name}" not in text and "ok 1" in text and "stale 1" in text

    stamps = {d: {p.name: p.stat().st_mtime_ns for p in d.iterdir()} for d in (old, current)}
    r = sweep("run", f, "--out", "out", "--no-plot", "--keep-stale", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "2 already done, 0 to run" in r.stderr and f"stale point {old.name}" in r.stderr, r.stderr
    assert "kept (--keep-stale)" in r.stderr
    assert {d: {p.name: p.stat().st_mtime_ns for p in d.iterdir()} for d in (old, current)} == stamps

    r = sweep("run", f, "--out", "out", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "1 already done, 1 to run" in r.stderr and "rerunning it" in r.stderr, r.stderr
    assert points.stored_code(old) == code and points.read_done(old)["status"] == "ok"
    assert (old / "run.nc").is_file() and json.loads((old / points.METRICS).read_text())["metrics"]["max_speed"] > 0
    assert {p.name: p.stat().st_mtime_ns for p in current.iterdir()} == stamps[current]  # not rerun
    assert json.loads((out / SWEEP_FILE).read_text())["code"] == code
    assert cli.main(["status", str(out)]) == 0
    assert "stale point" not in capsys.readouterr().out


def test_point_without_a_digest_is_stale(tmp_path):
    pdir = tmp_path / "p"
    pdir.mkdir()
    (pdir / points.CONFIG).write_text(json.dumps({"key": "abc"}))  # run before digests were recorded
    assert points.stored_code(pdir) is None and points.stale(pdir, code_digest.code_digest())


@pytest.mark.parametrize("stored", ["same", "other"])
def test_a_checkpoint_continues_only_under_the_same_code(tmp_path, stored):
    pdir = tmp_path / "p"
    pdir.mkdir()
    (pdir / points.CONFIG).write_text(json.dumps({"key": "abc", "code": "c1" if stored == "same" else "c0"}))
    (pdir / points.CHECKPOINT).write_bytes(b"state")
    points.prepare(pdir, {"key": "abc", "code": "c1"})
    assert (pdir / points.CHECKPOINT).exists() == (stored == "same")
