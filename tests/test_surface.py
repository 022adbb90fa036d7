"""Surfaces from particles (`--surface`): closed meshes of the right volume in 3D, outlines of the right
area in 2D, written as sequences that trimesh (as Blender and ParaView do) reads back; and `sweep render`."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
import yaml

from experiments import surface
from experiments.cli import main
from experiments.scene.examples import block_scene


def lattice_ball(spacing: float, radius: float, dim: int) -> np.ndarray:
    g = np.arange(-radius, radius + 1e-9, spacing)
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    return x[np.linalg.norm(x, axis=1) <= radius] + 0.5


@pytest.mark.parametrize("method", ["marching_cubes", "splashsurf"])
def test_3d_mesh_is_closed_and_encloses_the_particles_volume(method):
    if method == "splashsurf" and not surface.splashsurf_available():
        pytest.skip("pysplashsurf not installed (the `surface` extra)")
    s = 0.01
    x = lattice_ball(s, 0.08, 3)
    verts, faces, used = surface.mesh(x, s, method)
    assert used == method
    m = trimesh.Trimesh(verts, faces)
    assert m.is_watertight and m.volume > 0  # closed, normals outwards
    assert m.volume == pytest.approx(len(x) * s**3, rel=0.08)  # each particle stands for s^3
    r = np.linalg.norm(verts - 0.5, axis=1)
    assert abs(r.mean() - (3 * len(x) * s**3 / (4 * np.pi)) ** (1 / 3)) < s  # a sphere of that volume


def test_2d_outline_is_a_closed_curve_around_the_particles_area():
    s = 0.01
    x = lattice_ball(s, 0.1, 2)
    lines = surface.outlines(x, s)
    assert len(lines) == 1
    c = lines[0]
    assert np.allclose(c[0], c[-1])  # closed
    area = 0.5 * abs(np.sum(c[:-1, 0] * c[1:, 1] - c[1:, 0] * c[:-1, 1]))
    assert area == pytest.approx(len(x) * s**2, rel=0.03)


def test_two_separate_blobs_give_two_outlines():
    s = 0.01
    x = np.vstack([lattice_ball(s, 0.05, 2) - 0.15, lattice_ball(s, 0.05, 2) + 0.15])
    assert len(surface.outlines(x, s)) == 2


TINY_3D = {
    "name": "tiny3d", "domain": {"dim": 3, "size": [0.4, 0.4, 0.4], "n_grid": 8},
    "walls": {"default": {"type": "slip"}}, "time": {"duration": 0.1, "fps": 20},
    "objects": {
        "water": {"shape": {"type": "box", "size": [0.2, 0.15, 0.2]}, "position": [0.2, 0.1, 0.2],
                  "sampling": {"ppc": 8}, "material": {"type": "water"}, "color": "#3399ff"},
        "ball": {"shape": {"type": "sphere", "radius": 0.06}, "position": [0.2, 0.3, 0.2],
                 "sampling": {"ppc": 8}, "material": {"type": "elastic", "E": 1.0e5}, "color": "#ee3366"},
    },
}


@pytest.fixture(scope="module")
def tiny_3d_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiny3d")
    (d / "tiny3d.yaml").write_text(yaml.safe_dump(TINY_3D))
    rc = main(["scene", str(d / "tiny3d.yaml"), "--out", str(d / "out"), "--no-render", "--quiet", "--threads", "2"])
    assert rc == 0
    assert not list((d / "out").glob("*.mp4"))  # --no-render: run.nc only
    return d / "out"


def test_sweep_render_surface_writes_a_mesh_sequence_per_object(tiny_3d_run, capsys):
    assert main(["render", str(tiny_3d_run), "--surface", "--quiet"]) == 0
    assert "surface files" in capsys.readouterr().err
    root = tiny_3d_run / "surface"
    manifest = json.loads((root / surface.MANIFEST).read_text())
    assert manifest["units"] == "m" and manifest["up_axis"] == "y" and manifest["dim"] == 3
    n_snap = len(manifest["times"])
    for name, colour in (("water", (0x33, 0x99, 0xFF)), ("ball", (0xEE, 0x33, 0x66))):
        files = sorted((root / name).glob(f"{name}_*.ply"))
        assert len(files) == n_snap == len(manifest["objects"][name]["files"])
        m = trimesh.load(files[0])
        assert m.is_watertight and len(m.faces) > 20
        assert tuple(m.visual.vertex_colors[0][:3]) == colour  # the object's colour on its vertices
        lo, hi = m.bounds
        if name == "water":  # the pool starts as a 0.2 x 0.15 x 0.2 m box standing on the floor
            assert np.allclose(hi - lo, [0.2, 0.15, 0.2], atol=0.04) and lo[1] < 0.03


def test_sweep_render_surface_obj_format(tiny_3d_run):
    out = tiny_3d_run.parent / "obj"
    assert main(["render", str(tiny_3d_run), "--surface", "--surface-format", "obj",
                 "--surface-method", "marching_cubes", "--out", str(out), "--quiet"]) == 0
    files = sorted((out / "surface" / "ball").glob("ball_*.obj"))
    assert files and trimesh.load(files[-1]).is_watertight


def test_blender_without_bpy_says_how_to_get_it(tiny_3d_run, capsys):
    pytest.importorskip("PIL")
    try:
        import bpy  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("bpy is installed here")
    assert main(["render", str(tiny_3d_run), "--blender"]) == 2
    err = capsys.readouterr().err
    assert "--blender" in err and "pip install -e '.[render]'" in err
    assert not (tiny_3d_run / "blender").exists()  # nothing half-written


def test_sweep_render_of_a_folder_without_a_run_exits_2(tmp_path, capsys):
    assert main(["render", str(tmp_path), "--surface"]) == 2
    assert "no run.nc here" in capsys.readouterr().err


def test_2d_scene_surface_writes_outline_polylines(tmp_path):
    f = tmp_path / "block.yaml"
    f.write_text(yaml.safe_dump(block_scene()))
    out = tmp_path / "out"
    assert main(["scene", str(f), "--profile", "quick", "--out", str(out), "--surface", "--no-render", "--quiet",
                 "--threads", "2"]) == 0
    files = sorted((out / "surface" / "block").glob("block_*.obj"))
    assert len(files) >= 2
    text = files[0].read_text().splitlines()
    v = np.array([[float(t) for t in line.split()[1:]] for line in text if line.startswith("v ")])
    lines = [line for line in text if line.startswith("l ")]
    assert len(lines) == 1 and (v[:, 2] == 0).all()  # one closed outline of the block in the z = 0 plane
    assert np.allclose(v[:, :2].max(0) - v[:, :2].min(0), [0.2, 0.2], atol=0.05)
    assert np.allclose(v[:, :2].mean(0), [0.5, 0.5], atol=0.03)


@pytest.mark.slow
def test_blender_renders_frames_and_a_video(tiny_3d_run, capsys):
    pytest.importorskip("bpy")
    from PIL import Image

    assert main(["render", str(tiny_3d_run), "--blender", "--samples", "4", "--size", "160x96", "--quiet"]) == 0
    frames = sorted((tiny_3d_run / "blender").glob("frame_*.png"))
    assert len(frames) >= 2 and list(tiny_3d_run.glob("*_blender.mp4"))
    img = np.asarray(Image.open(frames[0]).convert("RGB"), float)
    assert img.shape == (96, 160, 3) and img.std() > 5  # not a blank frame
