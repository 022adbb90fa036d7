"""Shapes and sampling: exact measures, requested density within a few percent, full coverage, seeds."""

import math

import numpy as np
import pytest
from PIL import Image

from experiments.scene import load_scene
from experiments.scene.examples import block_scene
from experiments.scene.sampling import sample, spacing_for
from experiments.scene.shapes import Box, Ellipsoid, ImageMask, Placed, Polygon, load_mask

L_SHAPE = [[0, 0], [0.3, 0], [0.3, 0.1], [0.1, 0.1], [0.1, 0.3], [0, 0.3]]  # area 0.05 m^2


def covered_cells(shape: Placed, x: np.ndarray, cell: float) -> float:
    """Fraction of the cells lying wholly inside the shape that hold at least one particle."""
    lo, hi = shape.bounds()
    axes = [np.arange(lo[d], hi[d], cell) for d in range(shape.dim)]
    corners = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, shape.dim)
    offsets = np.array(np.meshgrid(*[[0, cell]] * shape.dim, indexing="ij")).reshape(shape.dim, -1).T
    inside = np.all([shape.contains(corners + o) for o in offsets], axis=0)
    idx = {tuple(i) for i in np.floor((x - lo) / cell + 1e-9).astype(int)}
    cells = [tuple(i) for i in np.round((corners[inside] - lo) / cell).astype(int)]
    assert len(cells) > 20
    return sum(c in idx for c in cells) / len(cells)


@pytest.mark.parametrize("method", ["jitter", "random", "poisson"])
def test_polygon_sampling_hits_the_density_and_covers_the_shape(method):
    shape = Placed(Polygon(L_SHAPE), [0.5, 0.5], 30.0)
    assert shape.measure == pytest.approx(0.05)
    dx, ppc = 1 / 64, 4
    s = spacing_for(shape.measure, 2, dx=dx, ppc=ppc)
    x = sample(shape, s, method, seed=3)
    expected = shape.measure / dx**2 * ppc
    assert abs(len(x) / expected - 1) < 0.03
    assert shape.contains(x).all()
    # uniform random sampling leaves about exp(-ppc) = 2 % of the cells empty; the others none
    assert covered_cells(shape, x, dx) >= (0.95 if method == "random" else 1.0)
    assert (sample(shape, s, method, seed=3) == x).all()  # deterministic
    assert not np.array_equal(sample(shape, s, method, seed=4), x)


def _horse_png(path, scale=4):
    v = np.loadtxt(__import__("pathlib").Path(__file__).resolve().parents[1] / "configs/scenes/assets/horse.csv",
                   delimiter=",")
    from matplotlib.path import Path as MPath

    w, h = int(v[:, 0].max() + 2) * scale, int(v[:, 1].max() + 2) * scale
    jj, ii = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    inside = MPath(v * scale).contains_points(np.stack([jj.ravel(), (h - ii).ravel()], axis=1)).reshape(h, w)
    Image.fromarray(np.where(inside, 0, 255).astype(np.uint8)).save(path)
    return inside


def test_image_silhouette_density_area_and_coverage(tmp_path):
    inside = _horse_png(tmp_path / "horse.png")
    mask = load_mask(tmp_path / "horse.png", threshold=0.5)
    assert (mask == inside).all()
    width = 0.5
    shape = Placed(ImageMask(mask, [width, width * mask.shape[0] / mask.shape[1]]), [0.5, 0.5])
    pixel = width / mask.shape[1]
    assert shape.measure == pytest.approx(mask.sum() * pixel**2)
    dx = 1 / 128
    x = sample(shape, spacing_for(shape.measure, 2, dx=dx, ppc=4), "jitter", seed=0)
    assert abs(len(x) / (shape.measure / dx**2 * 4) - 1) < 0.03
    assert covered_cells(shape, x, dx) == 1.0
    # jittered, not one particle per pixel: positions are not on the pixel lattice
    frac = ((x[:, 0] - 0.25) / pixel) % 1.0
    assert np.std(frac) > 0.2


def test_image_shape_in_a_scene_file_resolves_its_path(tmp_path):
    inside = _horse_png(tmp_path / "horse.png", scale=2)
    cols = np.flatnonzero(inside.any(axis=0))
    horse_width = 0.4 * (cols[-1] + 1 - cols[0]) / inside.shape[1]
    d = block_scene()
    d["objects"]["block"]["shape"] = {"type": "image", "path": "horse.png", "size": 0.4, "threshold": 0.5}
    f = tmp_path / "scene.yaml"
    import yaml

    f.write_text(yaml.safe_dump(d))
    spec = load_scene(f)
    x = spec.positions("block")
    volume = spec.sample()[0].volume
    assert abs(len(x) / (volume / spec.dx**2 * 4) - 1) < 0.1  # a small body on a coarse grid
    assert np.ptp(x[:, 0]) == pytest.approx(horse_width, abs=2 * spec.dx / 2)


def test_rotated_box_and_ellipse_measures_and_bounds():
    box = Placed(Box([0.2, 0.1]), [0.5, 0.5], 90.0)
    lo, hi = box.bounds()
    assert np.allclose(lo, [0.45, 0.4]) and np.allclose(hi, [0.55, 0.6])
    ell = Placed(Ellipsoid([0.2, 0.05]), [0.5, 0.5], 0.0)
    assert ell.measure == pytest.approx(math.pi * 0.01)
    x = sample(ell, 0.005, "random", seed=0)
    assert len(x) == round(ell.measure / 0.005**2)


def test_count_sampling_gives_about_n_particles():
    d = block_scene()
    d["objects"]["block"]["sampling"] = {"count": 5000, "method": "jitter"}
    assert abs(len(load_scene(d).positions("block")) / 5000 - 1) < 0.03
    d["objects"]["block"]["sampling"] = {"count": 777, "method": "random"}
    assert len(load_scene(d).positions("block")) == 777


def test_3d_sphere_and_closed_mesh(tmp_path):
    import trimesh

    trimesh.creation.box(extents=[1.0, 2.0, 1.0]).export(tmp_path / "brick.stl")
    scene = {
        "name": "three_d", "domain": {"dim": 3, "size": [1, 1, 1], "n_grid": 16},
        "objects": {
            "ball": {"shape": {"type": "sphere", "radius": 0.15}, "position": [0.3, 0.5, 0.5],
                     "material": {"type": "elastic"}, "rotation": [0, 0, 30]},
            "brick": {"shape": {"type": "mesh", "path": str(tmp_path / "brick.stl"), "scale": 0.2},
                      "position": [0.7, 0.5, 0.5], "material": {"type": "snow"}, "rotation": [0, 0, 90]},
        },
    }
    spec = load_scene(scene)
    sets = {s.name: s for s in spec.sample()}
    assert sets["brick"].volume == pytest.approx(0.016)
    assert sets["ball"].volume == pytest.approx(4 / 3 * math.pi * 0.15**3)
    dx = 1 / 16
    for name, s in sets.items():
        assert abs(s.n / (s.volume / dx**3 * 4) - 1) < 0.06, name
    b = sets["brick"].positions
    assert np.ptp(b[:, 0]) > 0.3 and np.ptp(b[:, 1]) < 0.2  # rotated 90 degrees about z
