"""Writers: a video (MP4 through imageio-ffmpeg, GIF if ffmpeg fails), PNG images, binary PLY point
clouds and a contact sheet of key frames."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .canvas import BACKGROUND, TEXT


class VideoWriter:
    """Append RGB frames; writes `path` (.mp4) or, when ffmpeg is unavailable or fails, the same name .gif."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps = Path(path), float(fps)
        self._writer = None
        self._gif = False

    def _open_mp4(self):
        import imageio.v2 as imageio

        return imageio.get_writer(self.path, format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                                  pixelformat="yuv420p", quality=7, macro_block_size=16,
                                  ffmpeg_log_level="error")

    def _open_gif(self, reason: str):
        import imageio.v2 as imageio

        warnings.warn(f"MP4 writing failed ({reason}); writing a GIF instead", stacklevel=3)
        self._close_quietly()
        self.path = self.path.with_suffix(".gif")
        self._gif = True
        self._writer = imageio.get_writer(self.path, format="GIF", mode="I", duration=1000.0 / self.fps, loop=0)

    def append(self, image: np.ndarray) -> None:
        if self._writer is None:
            try:
                self._writer = self._open_mp4()
                self._writer.append_data(image)
                return
            except Exception as err:  # no ffmpeg binary, codec missing, ...
                self._open_gif(f"{type(err).__name__}: {err}")
        try:
            self._writer.append_data(image)
        except Exception as err:
            if self._gif:
                raise
            self._open_gif(f"{type(err).__name__}: {err}")
            self._writer.append_data(image)

    def _close_quietly(self) -> None:
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:
                pass
            self._writer = None
        if self.path.exists() and not self._gif:
            self.path.unlink()

    def close(self) -> Path:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        return self.path


PNG_COMPRESS_LEVEL = 1  # zlib's fastest: the main job's contact sheet (1440 x 9095) 0.50 -> 0.26 s, 7 % larger


def write_png(path: Path, image: np.ndarray) -> Path:
    from PIL import Image

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path, compress_level=PNG_COMPRESS_LEVEL)
    return Path(path)


def write_ply(path: Path, x: np.ndarray, v: np.ndarray | None, colors: np.ndarray) -> Path:
    """Binary PLY: x y z (z = 0 in 2D), vx vy vz (float32), red green blue (uint8) per particle."""
    from plyfile import PlyData, PlyElement

    n, dim = x.shape
    rec = np.zeros(n, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("vx", "f4"), ("vy", "f4"), ("vz", "f4"),
                             ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    for d, name in enumerate("xyz"[:dim]):
        rec[name] = x[:, d]
        if v is not None:
            rec["v" + name] = v[:, d]
    c = np.clip(np.round(np.asarray(colors)[:, :3] * 255), 0, 255).astype(np.uint8)
    rec["red"], rec["green"], rec["blue"] = c[:, 0], c[:, 1], c[:, 2]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    PlyData([PlyElement.describe(rec, "vertex")], text=False, byte_order="<").write(str(path))
    return Path(path)


def frame_width(panel_width: float, dpi: int = 150) -> int:
    """The width (px) a frame wider than its panel is scaled down to in `contact_sheet`: the panel less a
    margin of about 2 % each side, a multiple of 8 so that a frame drawn twice as wide (a multiple of 16, as
    engine canvases are) is halved exactly (PIL's reduce: 0.4 ms a frame against 2.1 ms for a resize)."""
    cell = int(round(panel_width * dpi))
    return (cell - 2 * max(2, round(0.02 * cell))) // 8 * 8


def contact_sheet(path: Path, images: list[np.ndarray], labels: list[str], title: str = "",
                  columns: int | None = None, panel_width: float = 3.2, dpi: int = 150) -> Path:
    """Key frames side by side (wrapping after `columns`), each labelled, on the dark background; each panel
    `panel_width` inches (at `dpi`) wide. Matplotlib draws the title and the labels; the frames are pasted
    into that picture (a frame narrower than its panel as it is, a wider one scaled down), which is then
    written by PIL: 68 frames in 0.7-1.0 s, where an axes per frame took 1.9 s. The picture stays in PIL
    from Agg's buffer to the file (RGBA to RGB, pastes, PNG): the main job's sheet (1440 x 9095) 0.89-0.94 s
    against 1.17-1.22 s through NumPy copies of the whole picture, the same pixels."""
    from PIL import Image

    n = len(images)
    columns = columns or min(n, 5)
    rows = int(np.ceil(n / columns))
    cell = int(round(panel_width * dpi))
    h, w = images[0].shape[:2]
    iw = w if w <= cell - 4 else frame_width(panel_width, dpi)
    ih = int(round(iw * h / w))
    label_h = int(round((0.18 + 0.17 * max(label.count("\n") + 1 for label in labels)) * dpi))
    top = int(round((0.45 if title else 0.1) * dpi))
    height, width = top + rows * (ih + label_h), cell * columns
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=BACKGROUND)
    FigureCanvasAgg(fig)
    if title:
        fig.text(0.5, 1 - 0.5 * top / height, title, color=TEXT, ha="center", va="center", fontsize=12)
    corners = []
    for k, label in enumerate(labels):
        r, c = divmod(k, columns)
        y0, x0 = top + r * (ih + label_h), c * cell + (cell - iw) // 2
        corners.append((y0, x0))
        fig.text((c + 0.5) * cell / width, 1 - (y0 + ih + 0.02 * dpi) / height, label, color=TEXT, ha="center",
                 va="top", fontsize=10, family="monospace")
    fig.canvas.draw()
    buf = fig.canvas.buffer_rgba()
    drawn_h, drawn_w = buf.shape[:2]
    drawn = Image.frombuffer("RGBA", (drawn_w, drawn_h), buf, "raw", "RGBA", 0, 1).convert("RGB")
    sheet = drawn
    if (drawn_w, drawn_h) != (width, height):  # as planned, should Agg round the figure's size
        sheet = Image.new("RGB", (width, height), tuple(int(v) for v in np.asarray(buf)[0, 0, :3]))
        sheet.paste(drawn.crop((0, 0, min(drawn_w, width), min(drawn_h, height))), (0, 0))
    for img, (y0, x0) in zip(images, corners, strict=True):
        tile = Image.fromarray(np.ascontiguousarray(img[..., :3]))
        if img.shape[:2] == (2 * ih, 2 * iw):  # drawn at twice the size: each pixel the mean of four
            tile = tile.reduce(2)
        elif img.shape[:2] != (ih, iw):
            tile = tile.resize((iw, ih), Image.BILINEAR)
        sheet.paste(tile, (x0, y0))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path, compress_level=PNG_COMPRESS_LEVEL)
    return Path(path)
