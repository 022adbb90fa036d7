"""Where frames come from: a stored run file (`run.nc`) or a list of `engine.ParticleSet` (a preview).

Both give the same view: `dim`, `size` (m), `times` (s, one per snapshot), per-particle `object` and
`material` codes, object `names` and `colors` (RGB 0-1), a typical particle `spacing` (m), and per
snapshot `position(i)`, `velocity(i)` and `stress(i)` (None when not stored). Unborn particles are NaN.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib import colors as mcolors


def rgb(c) -> tuple[float, float, float]:
    """An 0xRRGGBB int or any matplotlib colour string as RGB in 0..1."""
    if isinstance(c, int | np.integer):
        c = f"#{int(c) & 0xFFFFFF:06x}"
    return mcolors.to_rgb(str(c))


@dataclass
class FrameSource:
    dim: int
    size: np.ndarray
    times: np.ndarray
    object: np.ndarray
    material: np.ndarray
    names: list[str]
    colors: list[tuple[float, float, float]]
    spacing: float
    title: str = ""
    _positions: list[np.ndarray] = field(default_factory=list, repr=False)
    _velocities: list[np.ndarray | None] = field(default_factory=list, repr=False)
    _ds: object = field(default=None, repr=False)

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def position(self, i: int) -> np.ndarray:
        if self._ds is not None:
            return np.asarray(self._ds["position"][i].values, float)
        return self._positions[i]

    def velocity(self, i: int) -> np.ndarray | None:
        if self._ds is not None:
            return np.asarray(self._ds["velocity"][i].values, float) if "velocity" in self._ds else None
        return self._velocities[i]

    def stress(self, i: int) -> np.ndarray | None:
        """A scalar stress magnitude per particle (Pa) if the run stored `stress`, else None."""
        if self._ds is None or "stress" not in self._ds:
            return None
        s = np.asarray(self._ds["stress"][i].values, float)
        if s.ndim == 3:  # a tensor per particle: von Mises-like magnitude of the deviatoric part
            tr = np.trace(s, axis1=1, axis2=2) / s.shape[1]
            dev = s - tr[:, None, None] * np.eye(s.shape[1])
            s = np.sqrt(1.5 * np.sum(dev**2, axis=(1, 2)))
        return s.reshape(len(self.object), -1)[:, 0] if s.ndim > 1 else s

    def close(self) -> None:
        if self._ds is not None:
            self._ds.close()


def _spacing_from_scene(scene: dict, dx: float, dim: int) -> float:
    ppcs = [o.get("sampling", {}).get("ppc") for o in (scene.get("objects") or {}).values()]
    ppcs += [e.get("ppc") for e in (scene.get("emitters") or {}).values()]
    ppcs = [p for p in ppcs if p]
    ppc = float(np.median(ppcs)) if ppcs else 4.0
    return dx / ppc ** (1.0 / dim)


def from_run(path: str | Path) -> FrameSource:
    """A lazy view of a stored run (position snapshots are read one at a time)."""
    from ..storage import open_run_file

    ds = open_run_file(Path(path))  # an unfinished run cut to its valid frames
    if "position" not in ds:
        ds.close()
        raise ValueError(f"{path}: the run stored no particle positions (record.fields lacks 'position')")
    scene = json.loads(ds.attrs.get("scene", "{}") or "{}")
    dim = int(ds.attrs["dim"])
    names = [str(n) for n in ds["object_name"].values]
    colors = [rgb(c) for c in ds["object_color"].values] if "object_color" in ds else []
    return FrameSource(
        dim=dim, size=np.asarray(ds.attrs["domain_size"], float).reshape(-1),
        times=np.asarray(ds["snapshot_time"].values, float),
        object=np.asarray(ds["object"].values, int), material=np.asarray(ds["material"].values, int),
        names=names, colors=colors or [rgb("#ffffff")] * len(names),
        spacing=_spacing_from_scene(scene, float(ds.attrs["dx"]), dim), title=str(scene.get("name", "")), _ds=ds)


def from_particle_sets(sets, size, *, title: str = "", colors=None) -> FrameSource:
    """One frame (t = 0) of the given particle sets in a domain [0, size]."""
    sets = list(sets)
    dim = len(size)
    x = np.vstack([np.zeros((0, dim)), *[s.positions for s in sets]])  # a scene of emitters only has no sets
    v = np.vstack([np.zeros((0, dim)), *[s.velocities for s in sets]])
    obj = np.concatenate([np.zeros(0, int), *[np.full(s.n, k) for k, s in enumerate(sets)]])
    mat = np.concatenate([np.zeros(0, int), *[np.full(s.n, int(s.material.kind)) for s in sets]])
    spacing = float(np.median([(s.volume / s.n) ** (1.0 / dim) for s in sets])) if sets else 0.01 * min(size)
    cols = [rgb(c) for c in (colors or [s.color for s in sets])]
    return FrameSource(dim=dim, size=np.asarray(size, float), times=np.zeros(1), object=obj, material=mat,
                       names=[s.name for s in sets], colors=cols, spacing=spacing, title=title,
                       _positions=[x], _velocities=[v])
