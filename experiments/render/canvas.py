"""Drawing one frame with matplotlib (Agg): a dark scatter of particles inside the drawn domain box.

3D scenes are shown as an orthographic view from `elevation` and `azimuth` (degrees), particles sorted
far to near and darkened with depth.
"""

from __future__ import annotations

import itertools

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

MAX_STAMPS = 32  # up to this many distinct colours, each drawn as one stamped marker (Agg's fast path)
BACKGROUND = "#101014"
BOX = "#8a8a99"
TEXT = "#e8e8f0"


def colour_groups(colors: np.ndarray) -> list[np.ndarray] | None:
    """The particles of each distinct colour (as 8-bit RGB) in order of their first particle, or None when
    there are more than MAX_STAMPS colours."""
    rgb8 = np.clip(np.round(np.asarray(colors, float)[:, :3] * 255), 0, 255).astype(np.int64)
    codes, first, which = np.unique((rgb8[:, 0] << 16) | (rgb8[:, 1] << 8) | rgb8[:, 2], return_index=True,
                                    return_inverse=True)
    if len(codes) > MAX_STAMPS:
        return None
    members = np.split(np.argsort(which, kind="stable"), np.cumsum(np.bincount(which))[:-1])
    return [members[g] for g in np.argsort(first)]


class Projection:
    """Screen coordinates (2D) of points in the domain; identity in 2D."""

    def __init__(self, size: np.ndarray, elevation: float = 20.0, azimuth: float = -35.0):
        self.size = np.asarray(size, float)
        self.dim = len(self.size)
        if self.dim == 3:
            e, a = np.radians(elevation), np.radians(azimuth)
            yaw = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
            pitch = np.array([[1, 0, 0], [0, np.cos(e), -np.sin(e)], [0, np.sin(e), np.cos(e)]])
            self.R = pitch @ yaw

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        if self.dim == 2:
            return x, None
        p = (x - 0.5 * self.size) @ self.R.T
        return p[:, :2], p[:, 2]

    def box_edges(self) -> list[np.ndarray]:
        if self.dim == 2:
            sx, sy = self.size
            return [np.array([[0, 0], [sx, 0], [sx, sy], [0, sy], [0, 0]], float)]
        corners = np.array(list(itertools.product(*[(0.0, s) for s in self.size])))
        edges = [(i, j) for i, j in itertools.combinations(range(8), 2)
                 if np.count_nonzero(corners[i] != corners[j]) == 1]
        return [self(corners[[i, j]])[0] for i, j in edges]

    def extent(self) -> tuple[float, float, float, float]:
        pts = np.vstack(self.box_edges())
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return lo[0], hi[0], lo[1], hi[1]


class Canvas:
    """A reusable figure: `render(x, rgb, label)` returns the frame as an (H, W, 3) uint8 array."""

    def __init__(self, size: np.ndarray, spacing: float, *, width: int = 720, dpi: int = 100,
                 elevation: float = 20.0, azimuth: float = -35.0):
        self.proj = Projection(size, elevation, azimuth)
        x0, x1, y0, y1 = self.proj.extent()
        margin = 0.03 * max(x1 - x0, y1 - y0)
        x0, x1, y0, y1 = x0 - margin, x1 + margin, y0 - margin, y1 + margin
        width = max(16, int(round(width / 16)) * 16)
        height = max(16, int(round(width * (y1 - y0) / (x1 - x0) / 16)) * 16)
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=BACKGROUND)
        FigureCanvasAgg(self.fig)
        self.ax = ax = self.fig.add_axes((0, 0, 1, 1))
        ax.set_facecolor(BACKGROUND)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("auto")
        ax.set_axis_off()
        for edge in self.proj.box_edges():
            ax.plot(edge[:, 0], edge[:, 1], color=BOX, lw=1.0, zorder=1)
        points_per_m = width / dpi * 72.0 / (x1 - x0)
        diameter = max(spacing * points_per_m * 1.25, 0.8)
        self._marker_area = diameter**2
        self.scatter = self._layer()
        self.text = ax.text(0.015, 0.985, "", transform=ax.transAxes, color=TEXT, va="top", ha="left",
                            fontsize=10, family="monospace", zorder=3)
        self.note = ax.text(0.985, 0.985, "", transform=ax.transAxes, color=TEXT, va="top", ha="right",
                            fontsize=8, family="monospace", zorder=3)
        self.shape = (height, width)
        self._stamps: list = []  # one marker layer per distinct colour (see `_draw`)

    def _layer(self):
        return self.ax.scatter(np.zeros(0), np.zeros(0), s=self._marker_area, linewidths=0, marker="o",
                               zorder=2)

    def _draw(self, xy: np.ndarray, colors: np.ndarray) -> None:
        """Put the particles into the figure. A frame of a few distinct colours (by object, by material) is
        drawn one colour at a time, each a single-colour scatter that Agg stamps from one rasterised marker
        (about 3 ms for 6,400 particles against 23 ms for a scatter coloured particle by particle), in order
        of the colours' first particles, so later objects lie on top as before. More colours (a colour map,
        a 3D view's depth shading) go into one scatter coloured particle by particle."""
        groups = colour_groups(colors) if len(xy) else None
        whole = groups is None and len(xy) > 0
        self.scatter.set_offsets(xy if whole else np.zeros((0, 2)))
        self.scatter.set_facecolors(colors if whole else np.zeros((0, 3)))
        groups = groups or []
        while len(self._stamps) < len(groups):
            self._stamps.append(self._layer())
        for k, layer in enumerate(self._stamps):
            layer.set_offsets(xy[groups[k]] if k < len(groups) else np.zeros((0, 2)))
            if k < len(groups):
                layer.set_facecolor(colors[groups[k][0]])

    def render(self, x: np.ndarray, colors: np.ndarray, label: str = "", note: str = "") -> np.ndarray:
        xy, depth = self.proj(x)
        if depth is not None and len(depth):
            order = np.argsort(depth)  # far (negative z towards the viewer's back) first
            xy, colors = xy[order], colors[order]
            d = depth[order]
            span = max(float(d.max() - d.min()), 1e-12)
            colors = colors * (0.5 + 0.5 * (d - d.min()) / span)[:, None]
        self._draw(xy, colors)
        self.text.set_text(label)
        self.note.set_text(note)
        self.fig.canvas.draw()
        # RGBA -> RGB by PIL: 0.9 ms for a 672 x 672 frame against 3.8 ms for NumPy's strided copy, same bytes
        return np.array(Image.fromarray(np.asarray(self.fig.canvas.buffer_rgba())).convert("RGB"))
