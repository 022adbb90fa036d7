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
    _h5: object = field(default=None, repr=False)  # the open run file (h5py), snapshots read from it

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def _snapshot(self, name: str, i: int) -> np.ndarray | None:
        if name not in self._h5:
            return None
        if not -self.n_frames <= i < self.n_frames:  # the valid snapshots only (an unfinished run's are cut)
            raise IndexError(f"snapshot {i} of {self.n_frames}")
        return np.asarray(self._h5[name][i % self.n_frames], float)

    def position(self, i: int) -> np.ndarray:
        if self._h5 is not None:
            return self._snapshot("position", i)
        return self._positions[i]

    def velocity(self, i: int) -> np.ndarray | None:
        if self._h5 is not None:
            return self._snapshot("velocity", i)
        return self._velocities[i]

    def stress(self, i: int) -> np.ndarray | None:
        """A scalar stress magnitude per particle (Pa) if the run stored `stress`, else None."""
        s = self._snapshot("stress", i) if self._h5 is not None else None
        if s is None:
            return None
        if s.ndim == 3:  # a tensor per particle: von Mises-like magnitude of the deviatoric part
            tr = np.trace(s, axis1=1, axis2=2) / s.shape[1]
            dev = s - tr[:, None, None] * np.eye(s.shape[1])
            s = np.sqrt(1.5 * np.sum(dev**2, axis=(1, 2)))
        return s.reshape(len(self.object), -1)[:, 0] if s.ndim > 1 else s

    def close(self) -> None:
        if self._h5 is not None:
            self._h5.close()


def _spacing_from_scene(scene: dict, dx: float, dim: int) -> float:
    ppcs = [o.get("sampling", {}).get("ppc") for o in (scene.get("objects") or {}).values()]
    ppcs += [e.get("ppc") for e in (scene.get("emitters") or {}).values()]
    ppcs = [p for p in ppcs if p]
    ppc = float(np.median(ppcs)) if ppcs else 4.0
    return dx / ppc ** (1.0 / dim)


def from_run(path: str | Path) -> FrameSource:
    """A lazy view of a stored run (position snapshots are read one at a time), an unfinished run cut to
    the snapshots it marks valid. Read through h5py: a few ms to open, where xarray's open through
    h5netcdf (`open_run_file`) takes about 0.1 s a run file."""
    from ..run_file_layout import h5_name, h5py
    from ..run_file_reader import attribute, valid_snapshots

    h5 = h5py.File(Path(path), "r")
    try:
        if "position" not in h5:
            raise ValueError(f"{path}: the run stored no particle positions (record.fields lacks 'position')")
        scene = json.loads(attribute(h5.attrs, "scene", "{}") or "{}")
        dim = int(attribute(h5.attrs, "dim"))
        names = [str(n) for n in h5["object_name"].asstr()[()]]
        stored = h5["object_color"] if "object_color" in h5 else None
        if stored is not None and h5py.check_string_dtype(stored.dtype) is not None:
            stored = stored.asstr()
        colors = [rgb(c) for c in stored[()]] if stored is not None else []
        src = FrameSource(
            dim=dim, size=np.asarray(attribute(h5.attrs, "domain_size"), float).reshape(-1),
            times=np.asarray(h5["snapshot_time"][:valid_snapshots(h5)], float),
            object=np.asarray(h5[h5_name("object")][()], int), material=np.asarray(h5["material"][()], int),
            names=names, colors=colors or [rgb("#ffffff")] * len(names),
            spacing=_spacing_from_scene(scene, float(attribute(h5.attrs, "dx")), dim),
            title=str(scene.get("name", "")), _h5=h5)
    except BaseException:
        h5.close()
        raise
    return src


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
