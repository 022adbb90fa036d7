"""Experiment configs: expansion of the sweep (grid, zip, spaces, repeats, profiles, --set) and the
validation errors (one message with the key path, exit code 2, no traceback)."""

from __future__ import annotations

import copy

import pytest
from sweep_helpers import EXPERIMENT, sweep, write

from experiments.cli import main
from experiments.config import load_plan
from experiments.errors import ConfigError


def exp(**changes):
    e = copy.deepcopy(EXPERIMENT)
    e.update(changes)
    return e


def axis(alias, path, **src):
    return {"alias": alias, "path": path, **src}


E = "objects.block.material.E"
NU = "objects.block.material.nu"
RHO = "objects.block.material.density"


def test_grid_product_and_hash(tmp_path):
    f = write(tmp_path, exp(sweep=[axis("E", E, values=[1e3, 2e3, 4e3]), axis("nu", NU, values=[0.2, 0.3])]))
    plan = load_plan(f)
    assert [d.name for d in plan.dims] == ["E", "nu"]
    assert [(p.values["E"], p.values["nu"]) for p in plan.points] == [
        (1e3, 0.2), (1e3, 0.3), (2e3, 0.2), (2e3, 0.3), (4e3, 0.2), (4e3, 0.3)]
    assert plan.points[3].scene["objects"]["block"]["material"]["E"] == 2e3
    assert plan.points[3].index == {"E": 1, "nu": 1}
    keys = [p.key for p in plan.points]
    assert len(set(keys)) == 6 and keys == [p.key for p in load_plan(f).points]  # deterministic


def test_zip_logspace_linspace_range(tmp_path):
    f = write(tmp_path, exp(sweep=[
        axis("E", E, logspace={"start": 1e3, "stop": 1e7, "num": 5}),
        axis("nu", NU, linspace={"start": 0.1, "stop": 0.3, "num": 5}, zip="g"),
        axis("rho", RHO, range={"start": 500, "stop": 1000, "step": 100}, zip="g"),
    ]))
    plan = load_plan(f)
    assert [d.name for d in plan.dims] == ["E", "nu"]
    assert plan.dims[1].aliases == ["nu", "rho"]
    assert plan.dims[0].values["E"] == [1e3, 1e4, 1e5, 1e6, 1e7]  # values, not exponents; clean floats
    assert plan.dims[1].values["nu"] == [0.1, 0.15, 0.2, 0.25, 0.3]
    assert plan.dims[1].values["rho"] == [500, 600, 700, 800, 900]  # stop excluded
    assert len(plan.points) == 25
    assert plan.points[7].values == {"E": 1e4, "nu": 0.2, "rho": 700}
    assert plan.dims[0].units["E"] == "Pa" and plan.dims[1].units["rho"] == "kg/m^3"


def test_float_range(tmp_path):
    f = write(tmp_path, exp(sweep=[axis("nu", NU, range={"start": 0.1, "stop": 0.4, "step": 0.1})]))
    assert load_plan(f).dims[0].values["nu"] == [0.1, 0.2, 0.3]


def test_repeats_add_a_seed_axis(tmp_path):
    f = write(tmp_path, exp(repeats=3))
    plan = load_plan(f)
    assert [d.name for d in plan.dims] == ["E", "seed"]
    assert [p.values["seed"] for p in plan.points[:3]] == [0, 1, 2]
    assert [p.scene["objects"]["block"]["sampling"]["seed"] for p in plan.points[:3]] == [0, 1, 2]
    assert len({p.key for p in plan.points}) == 6


def test_profile_and_sets(tmp_path):
    e = exp(profiles={"quick": {"sweep": {"E": {"values": [5e3]}}, "scene_profile": "quick",
                                "scene_sets": {"time.fps": 40}}})
    f = write(tmp_path, e)
    plan = load_plan(f, profile="quick")
    assert [p.values["E"] for p in plan.points] == [5e3]
    scene = plan.points[0].scene
    assert scene["time"]["duration"] == 0.05 and scene["time"]["fps"] == 40
    assert str(plan.default_out()) == "results/tiny-sweep-quick"

    plan = load_plan(f, sets={"sweep.E.linspace": {"start": 1e3, "stop": 3e3, "num": 3}, "repeats": 2,
                              "scene.objects.block.material.nu": 0.25, "record.every": 2})
    assert plan.dims[0].values["E"] == [1e3, 2e3, 3e3]  # linspace replaced values
    assert len(plan.points) == 6 and plan.record["every"] == 2
    assert all(p.scene["objects"]["block"]["material"]["nu"] == 0.25 for p in plan.points)
    plan = load_plan(f, sets={"sweep.nu": {"path": NU, "values": [0.2, 0.3]}})  # a new axis from the CLI
    assert [d.name for d in plan.dims] == ["E", "nu"]


def test_expect_diverged_conditions(tmp_path):
    f = write(tmp_path, exp(sweep=[axis("E", E, values=[1e3, 1e5, 1e7])],
                            expect_diverged=[{"E": {"ge": 1e5}}]))
    assert [p.expected for p in load_plan(f).points] == [False, True, True]
    f = write(tmp_path, exp(sweep=[axis("E", E, values=[1e3, 1e7])], expect_diverged=[{"E": 1e7}]))
    assert [p.expected for p in load_plan(f).points] == [False, True]


BAD = [
    ({"sweep": [axis("E", "objects.block.material.X", values=[1])]}, "sweep.E.path", "unknown axis path"),
    ({"sweep": [axis("E", "objects.nope.material.E", values=[1])]}, "sweep.E.path", "unknown axis path"),
    ({"sweep": []}, "sweep", "empty sweep"),
    ({"sweep": [axis("E", E, values=[1e3]), axis("E", NU, values=[0.2])]}, "sweep[1].alias", "duplicate alias"),
    ({"sweep": [axis("E", E, values=[1e3, 2e3], zip="g"), axis("nu", NU, values=[0.2], zip="g")]},
     "sweep.nu.zip", "equal lengths"),
    ({"metrics": [{"name": "no_such_metric"}]}, "metrics[0].name", "unknown metric"),
    ({"metrics": [{"name": "max_cfl", "params": {"bogus": 1}}]}, "metrics[0].params", "takes no parameter"),
    ({"sweep": [axis("E", E, values=[-5.0])]}, "scene.objects.block.material.E", "E=-5"),
    ({"sweep": [axis("E", E, values=[1e3], linspace={"start": 1, "stop": 2, "num": 2})]}, "sweep.E",
     "exactly one of"),
    ({"sweep": [axis("E", E, logspace={"start": 0, "stop": 7, "num": 2})]}, "sweep.E", "not exponents"),
    ({"bogus_key": 1}, "bogus_key", "unknown key"),
    ({"sweep": [{"alias": "E", "path": E, "valuez": [1]}]}, "sweep.E", "unknown key 'valuez'"),
    ({"expect_diverged": [{"G": 1}]}, "expect_diverged[0].G", "unknown alias"),
    ({"scene": "missing.yaml"}, "scene", "scene file not found"),
    ({"record": {"fields": ["stress"]}}, "record.fields", "unknown particle field"),
    ({"repeats": 0}, "repeats", "greater than or equal to 1"),
]


@pytest.mark.parametrize(("change", "where", "text"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_config_exit_2(tmp_path, capsys, change, where, text):
    f = write(tmp_path, exp(**change))
    with pytest.raises(ConfigError):
        load_plan(f)
    code = main(["plan", str(f)])
    err = capsys.readouterr().err
    assert code == 2
    assert where in err and text in err, err
    assert "Traceback" not in err
    assert str(f) in err or "scene.yaml" in err


def test_unknown_profile_and_scene_errors(tmp_path, capsys):
    f = write(tmp_path, exp(profiles={"quick": {"repeats": 2}}))
    assert main(["plan", str(f), "--profile", "nope"]) == 2
    assert "unknown profile 'nope'; available: quick" in capsys.readouterr().err
    assert main(["plan", str(f), "--set", "scene.domain.n_grid=2"]) == 2
    assert "scene.domain.n_grid" in capsys.readouterr().err
    f = write(tmp_path, exp(profiles={"quick": {"sweeep": {}}}))
    assert main(["plan", str(f)]) == 2
    assert "profiles.quick.sweeep" in capsys.readouterr().err


def test_cli_exit_code_and_plan_output(tmp_path, capsys):
    f = write(tmp_path, exp(metrics=[{"name": "nope"}]))
    r = sweep("run", f, cwd=tmp_path)
    assert r.returncode == 2 and "unknown metric 'nope'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "results").exists()  # nothing half-written

    assert main(["plan", str(write(tmp_path, exp(repeats=2)))]) == 0
    out = capsys.readouterr().out
    assert "4 points" in out and "seed" in out
