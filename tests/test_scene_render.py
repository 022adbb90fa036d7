"""`sweep scene` end to end on a tiny scene: run.nc in the sweep format, video, contact sheet, PLY, preview."""

import numpy as np
import pytest
import xarray as xr
import yaml
from PIL import Image
from plyfile import PlyData

from experiments.cli import main
from experiments.render import Colorer, from_particle_sets, key_frames, render_preview
from experiments.scene import load_scene
from experiments.scene.examples import block_scene


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scene")
    f = tmp / "block.yaml"
    f.write_text(yaml.safe_dump(block_scene()))
    out = tmp / "out"
    rc = main(["scene", str(f), "--profile", "quick", "--out", str(out), "--ply", "--quiet", "--threads", "2"])
    return rc, out


def test_scene_command_stores_a_complete_run_file(rendered):
    rc, out = rendered
    assert rc == 0
    with xr.open_dataset(out / "run.nc", engine="h5netcdf") as ds:
        assert int(ds.attrs["complete"]) == 1 and ds.attrs["status"] == "ok"
        assert ds.sizes["frame"] == 3 and ds.sizes["snapshot"] == 3  # 0.1 s at 20 fps, frame 0 included
        assert list(ds["object_name"].values) == ["block", "jet"]
        assert ds["position"].dims == ("snapshot", "particle", "axis")
        for var in ("time", "kinetic_energy", "total_mass", "com", "birth_time", "material", "object_color"):
            assert var in ds
        assert '"name": "block_drop"' in ds.attrs["scene"]


def test_video_and_contact_sheet_are_written(rendered):
    _, out = rendered
    videos = list(out.glob("block_drop.mp4")) + list(out.glob("block_drop.gif"))
    assert videos and videos[0].stat().st_size > 1000
    sheet = Image.open(out / "block_drop_sheet.png")
    px = np.asarray(sheet.convert("RGB"), float)
    assert sheet.width > 2 * sheet.height  # key frames side by side
    orange = (px[..., 0] > 200) & (px[..., 1] > 100) & (px[..., 1] < 170) & (px[..., 2] < 60)  # the block
    assert orange.sum() > 500


def test_ply_point_clouds_read_back(rendered):
    _, out = rendered
    files = sorted((out / "ply").glob("frame_*.ply"))
    assert len(files) == 3
    with xr.open_dataset(out / "run.nc", engine="h5netcdf") as ds:
        x_last = ds["position"][-1].values
        obj = ds["object"].values
    born = np.isfinite(x_last).all(axis=1)
    ply = PlyData.read(str(files[-1]))
    v = ply["vertex"]
    assert not ply.text
    assert {"x", "y", "z", "vx", "vy", "vz", "red", "green", "blue"} <= {p.name for p in v.properties}
    assert v.count == born.sum()
    assert np.allclose(v["x"], x_last[born, 0], atol=1e-6) and np.all(v["z"] == 0)
    block = obj[born] == 0
    assert (v["red"][block] == 0xFF).all() and (v["green"][block] == 0x88).all()  # #ff8800


def test_preview_renders_initial_particles_without_simulating(tmp_path, capsys):
    f = tmp_path / "block.yaml"
    f.write_text(yaml.safe_dump(block_scene()))
    rc = main(["scene", str(f), "--preview", "--out", str(tmp_path / "p"), "--quiet"])
    assert rc == 0
    assert (tmp_path / "p" / "preview.png").is_file() and not (tmp_path / "p" / "run.nc").exists()
    assert "block: " in capsys.readouterr().err


def test_stress_colour_falls_back_to_speed_with_a_warning():
    spec = load_scene(block_scene())
    src = from_particle_sets(spec.sample(), spec.domain.size)
    with pytest.warns(UserWarning, match="no 'stress' variable; colouring by speed"):
        c = Colorer(src, "stress")
    assert c.mode == "speed"
    rgb = c(0, np.ones(len(src.object), bool))
    assert rgb.shape == (len(src.object), 3) and np.isfinite(rgb).all()


def test_3d_preview_is_a_projected_view(tmp_path):
    scene = {"name": "ball3d", "domain": {"dim": 3, "size": [1, 1, 1], "n_grid": 16},
             "objects": {"ball": {"shape": {"type": "sphere", "radius": 0.2}, "position": [0.5, 0.5, 0.5],
                                  "material": {"type": "elastic"}, "color": "#00ff00"}}}
    spec = load_scene(scene)
    path = render_preview(spec.sample(), spec.domain.size, tmp_path / "p.png", title="ball3d")
    px = np.asarray(Image.open(path).convert("RGB"), int)
    green = (px[..., 1] > 100) & (px[..., 0] < 60)
    assert green.sum() > 1000
    rows, cols = np.nonzero(green)
    assert 0.7 < np.ptp(rows) / np.ptp(cols) < 1.4  # a sphere looks round from any side


def test_key_frames_spread_over_the_run():
    assert key_frames(np.linspace(0, 1, 101), 5) == [0, 25, 50, 75, 100]
    assert key_frames(np.array([0.0, 0.5]), 5) == [0, 1]


def test_video_falls_back_to_gif_when_ffmpeg_fails(tmp_path, monkeypatch):
    from experiments.render import VideoWriter

    def broken(self):
        raise OSError("no ffmpeg here")

    monkeypatch.setattr(VideoWriter, "_open_mp4", broken)
    w = VideoWriter(tmp_path / "clip.mp4", fps=10)
    frame = np.zeros((32, 48, 3), np.uint8)
    with pytest.warns(UserWarning, match="MP4 writing failed .*no ffmpeg here.*GIF"):
        w.append(frame)
    w.append(frame + 100)
    path = w.close()
    assert path == tmp_path / "clip.gif" and not (tmp_path / "clip.mp4").exists()
    import imageio.v3 as iio

    assert iio.imread(path, index=None).shape[0] == 2
