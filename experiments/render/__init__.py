"""Pictures of a run or of a scene's initial particles: PNG frames, a video, a contact sheet, PLY clouds.

    render_run("results/scenes/fountain/run.nc", "results/scenes/fountain", color="object", ply=True)
    render_preview(spec.sample(), spec.domain.size, "preview.png", title=spec.name)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .canvas import Canvas
from .colors import MODES, Colorer
from .outputs import VideoWriter, contact_sheet, write_ply, write_png
from .source import FrameSource, from_particle_sets, from_run

MAX_VIDEO_FPS = 50.0
SHEET_FRAMES = 5


@dataclass
class Rendered:
    """Paths of what was written."""

    video: Path | None = None
    sheet: Path | None = None
    frames: list[Path] = field(default_factory=list)
    ply: list[Path] = field(default_factory=list)


def key_frames(times: np.ndarray, n: int = SHEET_FRAMES) -> list[int]:
    """n snapshot indices evenly spread in time from the first to the last."""
    if len(times) <= n:
        return list(range(len(times)))
    targets = np.linspace(times[0], times[-1], n)
    return sorted({int(np.argmin(np.abs(times - t))) for t in targets})


def _label(src: FrameSource, i: int) -> str:
    name = f"{src.title}  " if src.title else ""
    return f"{name}t = {src.times[i]:.2f} s"


def _frame(src: FrameSource, colorer: Colorer, canvas: Canvas, i: int, label: str) -> tuple:
    x = src.position(i)
    keep = np.isfinite(x).all(axis=1)
    c = colorer(i, keep)
    return canvas.render(x[keep], c, label, note=colorer.label() if colorer.mode != "object" else ""), x, keep, c


def render_source(src: FrameSource, out_dir: str | Path, *, color: str = "object", video: bool = True,
                  sheet: bool = True, frames: bool = False, ply: bool = False, width: int = 720,
                  sheet_frames: int = SHEET_FRAMES, progress: bool = True, name: str = "") -> Rendered:
    """Render every snapshot of `src` into `out_dir`: `<name>.mp4`, `<name>_sheet.png`, `frames/`, `ply/`."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = name or src.title or "render"
    colorer = Colorer(src, color)
    canvas = Canvas(src.size, src.spacing, width=width)
    result = Rendered()
    n = src.n_frames
    if n > 1 and src.times[-1] > src.times[0]:
        rate = (n - 1) / (src.times[-1] - src.times[0])
    else:
        rate = MAX_VIDEO_FPS
    step = max(1, math.ceil(rate / MAX_VIDEO_FPS))
    writer = VideoWriter(out / f"{stem}.mp4", rate / step) if video and n > 1 else None
    keys = set(key_frames(src.times, sheet_frames)) if sheet else set()
    sheet_images: dict[int, np.ndarray] = {}
    columns = [TextColumn("[bold]render[/] {task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeRemainingColumn()]
    with Progress(*columns, disable=not progress or n < 8, transient=True) as bar:
        task = bar.add_task(stem, total=n)
        for i in range(n):
            needed = (writer is not None and i % step == 0) or frames or ply or i in keys
            if needed:
                image, x, keep, c = _frame(src, colorer, canvas, i, _label(src, i))
                if writer is not None and i % step == 0:
                    writer.append(image)
                if frames:
                    result.frames.append(write_png(out / "frames" / f"frame_{i:05d}.png", image))
                if ply:
                    v = src.velocity(i)
                    result.ply.append(write_ply(out / "ply" / f"frame_{i:05d}.ply", x[keep],
                                                v[keep] if v is not None else None, c))
                if i in keys:  # the sheet labels its panels itself
                    sheet_images[i] = canvas.render(x[keep], c)
            bar.advance(task)
    if writer is not None:
        result.video = writer.close()
    if sheet and sheet_images:
        idx = sorted(sheet_images)
        result.sheet = contact_sheet(out / f"{stem}_sheet.png", [sheet_images[i] for i in idx],
                                     [f"t = {src.times[i]:.2f} s" for i in idx], title=src.title)
    return result


def render_run(run_path: str | Path, out_dir: str | Path | None = None, **options) -> Rendered:
    """Render a stored run file (see `render_source` for the options)."""
    src = from_run(run_path)
    try:
        return render_source(src, out_dir or Path(run_path).parent, **options)
    finally:
        src.close()


def render_preview(particle_sets: Sequence, size: Sequence[float], path: str | Path, *, color: str = "object",
                   title: str = "", colors: Sequence | None = None, width: int = 720) -> Path:
    """One PNG of particle sets (the initial state of a scene) without simulating."""
    src = from_particle_sets(particle_sets, size, title=title, colors=colors)
    colorer = Colorer(src, color)
    canvas = Canvas(src.size, src.spacing, width=width)
    image = _frame(src, colorer, canvas, 0, f"{title}  initial particles" if title else "initial particles")[0]
    return write_png(Path(path), image)


__all__ = ["MODES", "Canvas", "Colorer", "FrameSource", "Rendered", "VideoWriter", "contact_sheet",
           "from_particle_sets", "from_run", "key_frames", "render_preview", "render_run", "render_source",
           "write_ply", "write_png"]
