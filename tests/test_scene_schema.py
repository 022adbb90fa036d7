"""Scene files: every shipped scene validates; bad input gives one clear message naming the key path."""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import yaml

from experiments.cli import main
from experiments.errors import ConfigError
from experiments.scene import load_scene
from experiments.scene.examples import block_scene

SCENES = Path(__file__).resolve().parents[1] / "configs" / "scenes"
SHIPPED = ["fountain", "tricolor_fountain", "material_fountains", "four_jets", "elastic_horse", "material_balls",
           "ball_vs_three", "shapes_into_fluid"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scene_validates_with_and_without_quick(name):
    full = load_scene(SCENES / f"{name}.yaml")
    quick = load_scene(SCENES / f"{name}.yaml", profile="quick")
    assert full.name == quick.name == name
    assert quick.domain.n_grid <= 72 and quick.duration <= full.duration
    assert quick.domain.n_grid < full.domain.n_grid
    n_bodies = len(full.objects) + len(full.emitters)
    assert len(full.object_colors) == n_bodies and n_bodies >= 1
    assert all(len(full.positions(n)) > 100 for n in full.objects)


def test_to_dict_is_resolved_json_and_reloads_to_the_same_scene():
    spec = load_scene(block_scene(), profile="quick")
    d = spec.to_dict()
    assert "profiles" not in d
    assert d["domain"]["n_grid"] == 16 and d["numerics"]["mass_model"] == "consistent"
    assert d["walls"]["bottom"] == {"type": "sticky", "friction": 0.5}
    json.dumps(d)
    again = load_scene(d)
    assert again.to_dict() == d
    assert (again.positions("block") == spec.positions("block")).all()


def test_dx_resolves_to_n_grid_and_sets_override_profiles():
    spec = load_scene(block_scene(), profile="quick", sets={"domain.n_grid": 40, "objects.block.material.E": "2e5"})
    assert spec.domain.n_grid == 40 and spec.objects["block"].material.E == 2e5
    d = block_scene()
    d["domain"] = {"dim": 2, "size": [1.0, 1.5], "dx": 0.025}
    spec = load_scene(d)
    assert spec.domain.n_grid == 40 and spec.dx == pytest.approx(0.025) and spec.to_dict()["domain"]["dx"] is None


def test_yaml_reads_exponents_without_a_dot_as_numbers(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(block_scene()).replace("100000.0", "1e5"))
    assert "1e5" in f.read_text()
    assert load_scene(f).objects["block"].material.E == 1e5


def test_unknown_profile_names_the_available_ones():
    with pytest.raises(ConfigError, match=r"unknown profile 'fast'; available: quick"):
        load_scene(block_scene(), profile="fast")


def test_several_problems_are_reported_together():
    with pytest.raises(ConfigError) as info:
        load_scene(block_scene(), sets={"objects.block.material.E": -1, "time.fps": 0})
    text = str(info.value)
    assert "objects.block.material.E: must be > 0" in text and "time.fps: must be > 0" in text


BAD = [
    ("objects.block.material.E=-5", "objects.block.material.E: must be > 0, got -5"),
    ("objects.block.material.nu=0.5", "objects.block.material.nu: must be in (-1, 0.5), got 0.5"),
    ("objects.block.material.density=0", "objects.block.material.density: must be > 0, got 0"),
    ("objects.block.position=[0.95,0.5]", "objects.block.position: object extends outside the domain"),
    ("objects.block.shape.size=[0.001,0.001]", "objects.block.sampling: object has no particles"),
    ("objects.block.colour=red", "objects.block.colour: unknown key (did you mean 'color'?)"),
    ("domain.n_grid=lots", "domain.n_grid: must be an integer, got 'lots'"),
    ("objects.block.material.type=jelly", "objects.block.material.type: unknown material type 'jelly'"),
    ("emitters.jet.position=[1.2,0.1]", "emitters.jet.position: emitter outside the domain"),
    ("objects.block.shape.type=blob", "objects.block.shape.type: unknown shape type 'blob'"),
    ("walls.bottom.type=glue", "walls.bottom.type: must be one of 'sticky', 'slip' or 'separate', got 'glue'"),
    ("gravity=[0,-9.81,0]", "gravity: needs 2 components, got 3"),
]


@pytest.mark.parametrize("item,message", BAD, ids=[b[0].split("=")[0] for b in BAD])
def test_bad_input_gives_one_message_through_the_cli(tmp_path, capsys, item, message):
    f = tmp_path / "scene.yaml"
    f.write_text(yaml.safe_dump(block_scene()))
    rc = main(["scene", str(f), "--set", item, "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err, err
    assert f"(in {f})" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing simulated


def test_cli_error_from_a_subprocess_has_no_traceback(tmp_path):
    d = block_scene()
    d["objects"]["block"]["material"]["E"] = -5
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "scene", str(f)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("sweep scene")]
    assert lines == [f"sweep scene: error: objects.block.material.E: must be > 0, got -5 (in {f})"]
    assert "Traceback" not in r.stderr


def test_overlap_and_sparse_sampling_warn_but_load():
    d = block_scene()
    d["objects"]["second"] = {"shape": {"type": "disk", "radius": 0.1}, "position": [0.55, 0.55],
                              "sampling": {"ppc": 0.5}, "material": {"type": "snow"}}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = load_scene(d)
    text = " | ".join(str(w.message) for w in caught)
    assert "objects 'block' and 'second' overlap" in text
    assert "objects.second: only 0.5" in text and "particles per cell" in text
    assert len(spec.positions("second")) > 0


def test_dimension_mismatches_are_errors():
    d = block_scene()
    d["objects"]["block"]["shape"] = {"type": "sphere", "radius": 0.1}
    with pytest.raises(ConfigError, match=r"objects.block.shape.type: shape 'sphere' is not available in 2D"):
        load_scene(d)
    d = block_scene()
    d["walls"]["back"] = {"type": "slip"}
    with pytest.raises(ConfigError, match=r"walls.back: only exists in 3D"):
        load_scene(d)
