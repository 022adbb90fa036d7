"""Per-object `velocity_field` (sine, linear, expression) and `lattice` sampling: the sampled initial
velocities are the field's values, bad fields give one ConfigError naming the key path, and expressions
cannot run arbitrary Python."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from experiments.cli import main
from experiments.errors import ConfigError
from experiments.scene import load_scene
from experiments.scene.build import initial_velocities
from experiments.scene.examples import block_scene
from experiments.scene.expressions import Expression


def scene_with(field: dict | None, **obj) -> dict:
    d = block_scene()
    d.pop("emitters")
    block = d["objects"]["block"]
    block.update({"velocity": [0.0, 0.0], **obj})
    if field is not None:
        block["velocity_field"] = field
    return d


def velocities(d: dict) -> tuple[np.ndarray, np.ndarray]:
    spec = load_scene(d)
    x = spec.positions("block")
    return x, initial_velocities(spec, "block", x)


def test_sine_field_is_the_mode_at_the_particles():
    x, v = velocities(scene_with({"type": "sine", "amplitude": [0.02, -0.01], "wavelength": 0.8, "axis": "y",
                                  "origin": 0.4, "phase": 0.3}))
    s = np.sin(2 * np.pi / 0.8 * (x[:, 1] - 0.4) + 0.3)
    assert v == pytest.approx(np.stack([0.02 * s, -0.01 * s], axis=1), abs=1e-12)
    same = velocities(scene_with({"type": "sine", "amplitude": [0.02, -0.01], "wavenumber": 2 * np.pi / 0.8,
                                  "axis": "y", "origin": 0.4, "phase": 0.3}))[1]
    assert same == pytest.approx(v, abs=1e-12)


def test_linear_field_adds_to_the_rigid_motion():
    G = [[0.5, 0.0], [0.2, -0.5]]
    x, v = velocities(scene_with({"type": "linear", "gradient": G, "origin": [0.5, 0.5]}, velocity=[1.0, -2.0]))
    assert v == pytest.approx(np.array([1.0, -2.0]) + (x - 0.5) @ np.array(G).T, abs=1e-12)
    # the field is zero at its origin: about the block's centre it adds (almost) no net momentum
    assert v.mean(axis=0) == pytest.approx([1.0, -2.0], abs=0.01)


def test_expression_field_matches_the_same_sine():
    x, v = velocities(scene_with({"type": "expression", "components": ["0.01 * sin(pi * x / 1.5)", "-2e-3 * y**2"]}))
    assert v[:, 0] == pytest.approx(0.01 * np.sin(np.pi * x[:, 0] / 1.5), abs=1e-12)
    assert v[:, 1] == pytest.approx(-2e-3 * x[:, 1] ** 2, abs=1e-12)


BAD = [
    ({"type": "sine", "amplitude": [0.01, 0.0]}, "velocity_field.wavelength: give exactly one of wavenumber"),
    ({"type": "sine", "amplitude": [0.01], "wavelength": 1.0}, "velocity_field.amplitude: needs 2 components in 2D"),
    ({"type": "sine", "amplitude": [0.01, 0], "wavelength": 1.0, "axis": "z"}, "velocity_field.axis: must be one of"),
    ({"type": "sine", "amplitude": [0.01, 0], "wavelength": -1.0}, "velocity_field.wavelength: must be > 0"),
    ({"type": "linear", "gradient": [[1, 0], [0]]}, "velocity_field.gradient[1]: needs 2 entries in 2D"),
    ({"type": "expression", "components": ["0"]}, "velocity_field.components: needs 2 components in 2D"),
    ({"type": "expression", "components": ["sin(x", "0"]}, "velocity_field.components[0]: not a valid expression"),
    ({"type": "expression", "components": ["0", "z"]}, "velocity_field.components[1]: unknown name 'z'"),
    ({"type": "expression", "components": ["__import__('os').getcwd()", "0"]},
     "velocity_field.components[0]: unknown function"),
    ({"type": "expression", "components": ["x.real", "0"]}, "velocity_field.components[0]: 'x.real' is not allowed"),
    ({"type": "expression", "components": ["(lambda: 1)()", "0"]}, "velocity_field.components[0]: unknown function"),
    ({"type": "expression", "components": ["sin(x, y)", "0"]}, "sin() takes 1 positional argument"),
    ({"type": "expression", "components": ["log(x - 0.5)", "0"]}, "velocity_field: gives a non-finite velocity"),
    ({"type": "expression", "components": ["9.0 ** 9 ** 9", "0"]}, "velocity_field: gives a non-finite velocity"),
    ({"type": "swirl"}, "velocity_field.type: unknown velocity_field type 'swirl'"),
    ({"type": "sine", "amplitude": [0.01, 0], "wavelenth": 1.0}, "wavelenth: unknown key (did you mean 'wavelength'?)"),
]


@pytest.mark.parametrize("field,message", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_field_is_one_config_error_naming_the_key(field, message):
    with pytest.raises(ConfigError) as info:
        load_scene(scene_with(field))
    assert f"objects.block.{message}" in str(info.value) or message in str(info.value)
    assert str(info.value).startswith("objects.block.velocity_field")


def test_bad_expression_through_the_cli_exits_2_and_writes_nothing(tmp_path, capsys):
    f = tmp_path / "scene.yaml"
    f.write_text(yaml.safe_dump(scene_with({"type": "expression", "components": ["open('x')", "0"]})))
    rc = main(["scene", str(f), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "objects.block.velocity_field.components[0]: unknown function 'open'" in err
    assert f"(in {f})" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_expression_evaluates_only_the_whitelist():
    e = Expression("2 * x + y ** 2 - arctan2(y, x) + pi", dim=2)
    x, y = np.array([0.5, 1.0]), np.array([0.25, -1.0])
    assert e({"x": x, "y": y}) == pytest.approx(2 * x + y**2 - np.arctan2(y, x) + np.pi)
    assert Expression("3", dim=2)({"x": x, "y": y}) == pytest.approx([3.0, 3.0])  # constants broadcast
    for text in ("x if x else y", "x > 0", "[x]", "'a'", "x[0]", "f(x)", "True", "sin(x=1)", ""):
        with pytest.raises(ValueError):
            Expression(text, dim=2)


def test_lattice_fills_a_box_exactly_and_symmetrically():
    d = scene_with(None)
    d["objects"]["block"]["sampling"] = {"ppc": 9, "method": "lattice"}
    x = load_scene(d).positions("block")
    s = (1.0 / 32) / 3
    assert len(x) == 19 * 19  # the box is 0.2 m = 19.2 spacings: 19 centres per axis inside it
    lo, hi = x.min(axis=0), x.max(axis=0)
    assert lo == pytest.approx([0.4 + s / 2] * 2) and np.all(hi <= 0.6)
    d["objects"]["block"]["shape"]["size"] = [0.1875, 0.1875]  # 6 cells: 18 x 18 particles, centred
    x = load_scene(d).positions("block")
    assert len(x) == 18 * 18 and x.mean(axis=0) == pytest.approx([0.5, 0.5], abs=1e-12)
    assert x.min(axis=0) == pytest.approx([0.5 - 0.09375 + s / 2] * 2)
