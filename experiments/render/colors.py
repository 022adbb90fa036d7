"""Per-particle colours: by object (the scene's colours), material, speed or stress magnitude."""

from __future__ import annotations

import warnings

import numpy as np
from matplotlib import colormaps

from engine.materials import KINDS

from .source import FrameSource, rgb

MODES = ("object", "material", "speed", "stress")
MATERIAL_COLORS = {k: s.color for k, s in KINDS.items()}  # from the engine's material registry
SCALAR_CMAP = {"speed": "plasma", "stress": "inferno"}


class Colorer:
    """colour(i, keep) -> (n, 3) RGB in 0..1 for the particles `keep` of snapshot i."""

    def __init__(self, src: FrameSource, mode: str = "object"):
        if mode not in MODES:
            raise ValueError(f"color: must be one of {MODES}, got {mode!r}")
        if mode == "stress" and src.stress(0) is None:
            warnings.warn("color: this run stored no 'stress' variable; colouring by speed instead", stacklevel=2)
            mode = "speed"
        self.src, self.mode = src, mode
        self.table = np.array(src.colors or [(1.0, 1.0, 1.0)], float)
        n_codes = max(MATERIAL_COLORS) + 1
        self.materials = np.array([rgb(MATERIAL_COLORS.get(k, "#ffffff")) for k in range(n_codes)], float)
        self.vmax = self._scale() if mode in SCALAR_CMAP else 1.0
        self.cmap = colormaps[SCALAR_CMAP.get(mode, "plasma")]

    def _scalar(self, i: int) -> np.ndarray:
        if self.mode == "stress":
            return self.src.stress(i)
        v = self.src.velocity(i)
        if v is None:
            return np.zeros(len(self.src.object))
        return np.linalg.norm(v, axis=1)

    def _scale(self) -> float:
        """A colour range shared by every frame: the 99th percentile over a few snapshots."""
        picks = np.unique(np.linspace(0, self.src.n_frames - 1, min(self.src.n_frames, 12)).astype(int))
        vals = [np.nanpercentile(s, 99) for i in picks if np.isfinite(s := self._scalar(i)).any()]
        top = float(np.nanmax(vals)) if vals else 0.0
        return top if top > 0 else 1.0

    def __call__(self, i: int, keep: np.ndarray) -> np.ndarray:
        if self.mode == "object":
            idx = np.clip(self.src.object[keep], 0, len(self.table) - 1)
            return self.table[idx]
        if self.mode == "material":
            return self.materials[np.clip(self.src.material[keep], 0, len(self.materials) - 1)]
        s = np.nan_to_num(self._scalar(i)[keep] / self.vmax)
        return self.cmap(np.clip(s, 0.0, 1.0))[:, :3]

    def label(self) -> str:
        if self.mode in SCALAR_CMAP:
            unit = "m/s" if self.mode == "speed" else "Pa"
            return f"{self.mode} 0 .. {self.vmax:.3g} {unit}"
        return f"colour: {self.mode}"
