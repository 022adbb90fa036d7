"""The 3D scenes in configs/scenes/ and the 3D block drop study: they load, sample what they claim, run
(slow) and reproduce the E-vs-contact-time slope (slow)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from experiments.cli import main
from experiments.scene import load_scene
from experiments.scene.shapes import extrude_outline

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "configs" / "scenes"
SCENES_3D = ["fountain_3d", "elastic_horse_3d", "ball_vs_three_3d"]


def test_extruded_outline_is_a_closed_prism_of_area_times_depth():
    L = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]], float)  # an L of 4 unit squares
    prism = extrude_outline(L, 0.5)
    assert prism.is_watertight and prism.volume == pytest.approx(4.0 * 0.5)
    assert np.allclose(prism.bounds, [[0, 0, -0.25], [3, 2, 0.25]])


def test_shipped_horse_mesh_is_the_extruded_outline():
    outline = np.loadtxt(SCENES / "assets" / "horse.csv", delimiter=",", ndmin=2) * 0.0055
    asset = trimesh.load(SCENES / "assets" / "horse_3d.stl")
    again = extrude_outline(outline, 0.16)  # what assets/make_horse_3d.py writes
    assert asset.is_watertight
    assert asset.volume == pytest.approx(again.volume, rel=1e-6)
    assert np.allclose(asset.extents, again.extents, atol=1e-6)
    assert np.allclose(asset.extents[:2], np.ptp(outline, axis=0), rtol=0.03)  # the whole horse, tail included


@pytest.mark.parametrize("name", SCENES_3D)
def test_3d_scene_loads_and_its_quick_profile_is_small(name):
    spec = load_scene(SCENES / f"{name}.yaml", profile="quick")
    assert spec.domain.dim == 3
    n = sum(len(spec.positions(o)) for o in spec.objects)
    assert n < 6000  # quick stays tiny
    if name == "fountain_3d":
        assert not spec.objects and spec.emitters  # all water comes from the nozzle


def test_horse_particles_fill_the_mesh_volume():
    spec = load_scene(SCENES / "elastic_horse_3d.yaml")
    x = spec.positions("horse")
    mesh = trimesh.load(SCENES / "assets" / "horse_3d.stl")
    dx = spec.domain.size[0] / spec.domain.n_grid
    spacing = dx / 4 ** (1 / 3)  # ppc 4
    assert len(x) * spacing**3 == pytest.approx(mesh.volume, rel=0.05)
    assert x[:, 1].min() == pytest.approx(0.32 - mesh.extents[1] / 2, abs=2 * spacing)  # hooves 4 cm up


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENES_3D)
def test_3d_scene_quick_profile_runs_renders_and_exports(name, tmp_path):
    out = tmp_path / name
    assert main(["scene", str(SCENES / f"{name}.yaml"), "--profile", "quick", "--out", str(out), "--ply",
                 "--surface", "--quiet", "--threads", "2"]) == 0
    assert (out / f"{name}.mp4").is_file() and (out / f"{name}_sheet.png").is_file()
    assert list((out / "ply").glob("*.ply")) and list((out / "surface").glob("*/*.ply"))


@pytest.mark.slow
def test_3d_block_drop_contact_time_falls_near_the_half_power_law(tmp_path):
    out = tmp_path / "ym3d"
    proc = subprocess.run([sys.executable, "-m", "experiments.cli", "run", "configs/youngs_modulus_3d.yaml",
                           "--profile", "quick", "--jobs", "1", "--no-plot", "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    df = pd.read_csv(out / "summary.csv").sort_values("E")
    assert (df.status == "ok").all()
    assert (np.diff(df.contact_duration) < 0).all() and (np.diff(df.max_compression) > 0).all()
    slope = np.polyfit(np.log10(df.E), np.log10(df.contact_duration), 1)[0]
    # -1/2 from t_c ~ 2 L / c; the quick 25 mm grid puts a floor of ~dx / v = 10 ms under t_c (measured -0.38)
    assert -0.6 < slope < -0.3
