"""Surfaces from particles: a triangle mesh per object and snapshot in 3D, outlines (polylines) in 2D.

    written = write_surfaces("results/scenes/fountain_3d/run.nc", "results/scenes/fountain_3d")
    written.files["nozzle"]   # [.../surface/nozzle/nozzle_00000.ply, ...]: a sequence Blender/ParaView import

3D meshes come from pysplashsurf (SPH colour field + marching cubes, the `surface` extra) when it is
installed, else from scikit-image's marching cubes on the particles splatted into a smoothed density grid
(interior ~ 1, surface at 1/2). 2D outlines are the 1/2 contours of the same density, written as OBJ
polylines in the z = 0 plane. Coordinates are the simulation's, in metres, with y up.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SURFACE_DIR = "surface"
MANIFEST = "surfaces.json"
FORMATS = ("ply", "obj")
METHODS = ("auto", "splashsurf", "marching_cubes")
LEVEL = 0.5  # iso level of the normalised density: half of the interior value
MIN_PARTICLES = 8


@dataclass
class Surfaces:
    """What `write_surfaces` wrote: files per object (one per snapshot that has a surface), the method."""

    dir: Path
    method: str
    files: dict[str, list[Path]] = field(default_factory=dict)

    @property
    def count(self) -> int:
        return sum(len(v) for v in self.files.values())


def splashsurf_available() -> bool:
    try:
        import pysplashsurf  # noqa: F401
    except ImportError:
        return False
    return True


def density_grid(x: np.ndarray, spacing: float, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Particles splatted into cells of size `cell` and smoothed over one particle spacing, normalised so a
    region filled at that spacing reads 1; returns the grid and the centre of its first cell."""
    from scipy.ndimage import gaussian_filter

    dim = x.shape[1]
    pad = 3.0 * spacing
    lo = x.min(axis=0) - pad
    shape = np.maximum(np.ceil((x.max(axis=0) + pad - lo) / cell).astype(int), 2)
    hist, _ = np.histogramdd(x, bins=tuple(shape), range=[(lo[d], lo[d] + shape[d] * cell) for d in range(dim)])
    rho = gaussian_filter(hist, sigma=0.6 * spacing / cell, mode="constant") * (spacing / cell) ** dim
    return rho, lo + 0.5 * cell


def marching_cubes_mesh(x: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (m) and triangles of the LEVEL iso surface of the splatted density (scikit-image)."""
    from skimage.measure import marching_cubes

    cell = spacing / 3.0  # fine enough that a lattice of particles does not alias into the cells
    rho, origin = density_grid(x, spacing, cell)
    if rho.max() <= LEVEL:
        return np.zeros((0, 3)), np.zeros((0, 3), int)
    verts, faces, _, _ = marching_cubes(rho, level=LEVEL, spacing=(cell,) * 3)
    return verts + origin, faces[:, ::-1]  # outward normals (scikit-image winds them towards the inside)


def splashsurf_mesh(x: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (m) and triangles from pysplashsurf's pipeline with splashsurf's usual settings in units of
    the particle radius r = spacing / 2: smoothing length 2 r, marching-cubes cell r / 2, threshold 0.6."""
    import pysplashsurf

    mesh_with_data, _ = pysplashsurf.reconstruction_pipeline(
        np.ascontiguousarray(x, dtype=np.float64), particle_radius=0.5 * spacing, smoothing_length=2.0,
        cube_size=0.5, iso_surface_threshold=0.6, multi_threading=True)
    m = mesh_with_data.mesh
    return np.asarray(m.vertices, float), np.asarray(m.triangles, int)


def mesh(x: np.ndarray, spacing: float, method: str = "auto") -> tuple[np.ndarray, np.ndarray, str]:
    """A closed surface around 3D particles: (vertices, triangles, method used)."""
    if method not in METHODS:
        raise ValueError(f"method: must be one of {METHODS}, got {method!r}")
    if method == "splashsurf" or (method == "auto" and splashsurf_available()):
        return (*splashsurf_mesh(x, spacing), "splashsurf")
    return (*marching_cubes_mesh(x, spacing), "marching_cubes")


def outlines(x: np.ndarray, spacing: float) -> list[np.ndarray]:
    """Closed polylines (m) around 2D particles: the LEVEL contours of the splatted density."""
    from skimage.measure import find_contours

    cell = 0.4 * spacing
    rho, origin = density_grid(x, spacing, cell)
    return [origin + c * cell for c in find_contours(rho, LEVEL) if len(c) >= 3]


def write_obj_polylines(path: Path, lines: list[np.ndarray]) -> Path:
    """OBJ with one `l` element per polyline (vertices at z = 0), which Blender and ParaView read as edges."""
    path.parent.mkdir(parents=True, exist_ok=True)
    out, base = ["# 2D outlines, metres, z = 0"], 1
    for line in lines:
        out += [f"v {p[0]:.6g} {p[1]:.6g} 0" for p in line]
        out.append("l " + " ".join(str(base + k) for k in range(len(line))))
        base += len(line)
    path.write_text("\n".join(out) + "\n")
    return path


def write_mesh(path: Path, verts: np.ndarray, faces: np.ndarray, color) -> Path:
    """A triangle mesh as binary PLY (vertex colours) or OBJ, through trimesh."""
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    rgba = np.array([*(np.round(np.asarray(color, float)[:3] * 255)), 255], np.uint8)
    m = trimesh.Trimesh(vertices=verts, faces=faces, vertex_colors=np.tile(rgba, (len(verts), 1)), process=False)
    m.export(path)
    return path


def write_surfaces(run_path: str | os.PathLike, out_dir: str | os.PathLike, *, fmt: str = "ply",
                   method: str = "auto", objects: list[str] | None = None, progress: bool = True) -> Surfaces:
    """Reconstruct every object's surface (3D) or outline (2D) at every stored snapshot of a run into
    OUT/surface/<object>/<object>_<snapshot>.<fmt> (2D: .obj polylines), plus OUT/surface/surfaces.json."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from .render import from_run

    if fmt not in FORMATS:
        raise ValueError(f"format: must be one of {FORMATS}, got {fmt!r}")
    src = from_run(run_path)
    root = Path(out_dir) / SURFACE_DIR
    try:
        names = objects or src.names
        unknown = sorted(set(names) - set(src.names))
        if unknown:
            raise ValueError(f"objects {unknown} are not in the run (it has {src.names})")
        used = "outline" if src.dim == 2 else ("splashsurf" if method == "splashsurf" or (
            method == "auto" and splashsurf_available()) else "marching_cubes")
        result = Surfaces(dir=root, method=used, files={n: [] for n in names})
        columns = [TextColumn("[bold]surface[/] {task.description}"), BarColumn(), MofNCompleteColumn(),
                   TimeRemainingColumn()]
        with Progress(*columns, disable=not progress or src.n_frames < 4, transient=True) as bar:
            task = bar.add_task(src.title or "run", total=src.n_frames)
            for i in range(src.n_frames):
                x_all = src.position(i)
                for name in names:
                    k = src.names.index(name)
                    x = x_all[(src.object == k) & np.isfinite(x_all).all(axis=1)]
                    if len(x) < MIN_PARTICLES:
                        continue
                    stem = root / name / f"{name}_{i:05d}"
                    if src.dim == 2:
                        result.files[name].append(write_obj_polylines(stem.with_suffix(".obj"),
                                                                      outlines(x, src.spacing)))
                        continue
                    verts, faces, _ = mesh(x, src.spacing, used)
                    if len(faces):
                        result.files[name].append(write_mesh(stem.with_suffix(f".{fmt}"), verts, faces,
                                                             src.colors[k]))
                bar.advance(task)
        manifest = {"method": result.method, "units": "m", "up_axis": "y", "dim": src.dim,
                    "times": [float(t) for t in src.times], "spacing": float(src.spacing),
                    "objects": {n: {"color": list(src.colors[src.names.index(n)]),
                                    "files": [str(p.relative_to(root)) for p in f]} for n, f in result.files.items()}}
        root.mkdir(parents=True, exist_ok=True)
        (root / MANIFEST).write_text(json.dumps(manifest, indent=1))
        return result
    finally:
        src.close()


__all__ = ["FORMATS", "METHODS", "Surfaces", "density_grid", "marching_cubes_mesh", "mesh", "outlines",
           "splashsurf_available", "splashsurf_mesh", "write_surfaces"]
