"""Scene specs are data: validating one builds no shape and samples no particle; a prepared scene built from
it owns the placed shapes and sampled particles, and the checks that need them run when it is prepared,
with the same key paths (profile paths included) and the file."""

from __future__ import annotations

import pytest
import yaml

from experiments.errors import ConfigError
from experiments.scene import PreparedScene, SceneSpec, load_scene, load_spec, prepare
from experiments.scene import prepared as prepared_module
from experiments.scene.examples import block_scene


@pytest.fixture
def counted(monkeypatch):
    """Counts the particle samplings and shape constructions made through the prepared-scene module."""
    calls = {"sample": 0, "placed": 0}
    real_sample, real_placed = prepared_module.sample, prepared_module.Placed

    def sample(*a, **k):
        calls["sample"] += 1
        return real_sample(*a, **k)

    def placed(*a, **k):
        calls["placed"] += 1
        return real_placed(*a, **k)

    monkeypatch.setattr(prepared_module, "sample", sample)
    monkeypatch.setattr(prepared_module, "Placed", placed)
    return calls


def two_bodies() -> dict:
    d = block_scene()
    d["objects"]["ball"] = {"shape": {"type": "disk", "radius": 0.05}, "position": [0.2, 0.8],
                            "material": {"type": "snow"}}
    return d


def test_validating_samples_nothing_and_preparing_samples_each_body_once(counted):
    spec = load_spec(two_bodies())
    assert isinstance(spec, SceneSpec) and counted == {"sample": 0, "placed": 0}
    assert not hasattr(spec, "positions") and not hasattr(spec, "_positions") and not hasattr(spec, "_placed")
    before = spec.to_dict()
    scene = prepare(spec)
    assert counted == {"sample": 2, "placed": 2}
    assert isinstance(scene, PreparedScene) and scene.spec is spec and spec.to_dict() == before
    x = scene.positions("block")
    assert scene.positions("block") is x and counted["sample"] == 2  # owned by the scene, not resampled
    (block, ball) = scene.sample()
    assert (block.positions == x).all() and block.volume == pytest.approx(0.04)
    assert ball.volume == pytest.approx(3.14159265 * 0.05**2, rel=1e-6) and counted["sample"] == 2
    assert scene.to_dict() == before and scene.dx == spec.dx and scene.object_names == ["block", "ball", "jet"]


def test_checks_on_particles_run_when_preparing_with_the_key_path_and_file(tmp_path):
    d = block_scene()
    d["objects"]["block"]["shape"]["size"] = [0.001, 0.001]
    spec = load_spec(d)  # valid data: the body is only too small for its particle spacing
    with pytest.raises(ConfigError, match=r"^objects.block.sampling: object has no particles"):
        prepare(spec)
    f = tmp_path / "scene.yaml"
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError) as info:
        load_scene(f)
    assert str(info.value).startswith("objects.block.sampling: object has no particles")
    assert f"(in {f})" in str(info.value)


def test_a_problem_a_profile_made_is_reported_at_the_profile_path(tmp_path):
    d = block_scene()
    d["profiles"]["far"] = {"objects": {"block": {"position": [0.95, 0.5]}}}
    f = tmp_path / "scene.yaml"
    f.write_text(yaml.safe_dump(d))
    assert len(load_scene(f).positions("block")) > 0
    with pytest.raises(ConfigError) as info:
        load_scene(f, profile="far")
    text = str(info.value)
    assert text.startswith("profiles.far.objects.block.position: object extends outside the domain"), text
    assert f"(in {f})" in text
