"""`sweep render RUN_DIR`: pictures of a stored run (a `sweep scene` output folder or a sweep point folder).

    sweep render results/scenes/fountain_3d-quick                 # the video and contact sheet again
    sweep render results/scenes/fountain_3d-quick --surface       # surface meshes per snapshot (PLY)
    sweep render results/scenes/fountain-quick --surface          # 2D: outlines (OBJ polylines)
    sweep render results/scenes/fountain_3d-quick --blender       # Cycles frames + MP4 (the `render` extra)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments.errors import ConfigError

COLORS = ["object", "material", "speed"]  # no stress: run.nc stores no particle stress (record.fields)


def register(subparsers) -> None:
    p = subparsers.add_parser("render", help="render a stored run: video, surfaces, Blender frames",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder holding run.nc (or the run.nc file itself)")
    p.add_argument("--out", help="output folder (default: RUN_DIR)")
    p.add_argument("--color", default="object", choices=COLORS,
                   help="particle colours of the video (default: each object's colour)")
    add_surface_options(p)
    p.add_argument("--blender", action="store_true",
                   help="render with Blender's Cycles (CPU) to PNG frames and an MP4; needs the `render` extra")
    p.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel (default 16, denoised)")
    p.add_argument("--size", default="640x368", metavar="WxH", help="Blender frame size in pixels")
    p.add_argument("--every", type=int, default=1, help="Blender: render every N-th stored snapshot")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def add_surface_options(p) -> None:
    """--surface and its options (shared with `sweep scene`)."""
    p.add_argument("--surface", action="store_true",
                   help="write a surface mesh per object and snapshot (3D: PLY/OBJ; 2D: OBJ outlines)")
    p.add_argument("--surface-format", default="ply", choices=["ply", "obj"], help="3D mesh format (default ply)")
    p.add_argument("--surface-method", default="auto", choices=["auto", "splashsurf", "marching_cubes"],
                   help="3D: pysplashsurf (auto when installed) or scikit-image marching cubes")


def _say(text: str) -> None:
    print(f"sweep render: {text}", file=sys.stderr)


def write_surface_outputs(args, run_path: Path, out: Path, say) -> None:
    """Surfaces of a stored run as `--surface` asks; names what was written."""
    from experiments.surface import splashsurf_available, write_surfaces

    if args.surface_method == "splashsurf" and not splashsurf_available():
        raise ConfigError("pysplashsurf is not installed: pip install -e '.[surface]', or use "
                          "--surface-method marching_cubes", where="--surface-method")
    written = write_surfaces(run_path, out, fmt=args.surface_format, method=args.surface_method,
                             progress=not args.quiet)
    per = ", ".join(f"{n}: {len(f)}" for n, f in written.files.items())
    say(f"{written.count} surface files ({written.method}; {per}) in {written.dir}")


def _run_file(path: str) -> Path:
    from experiments.storage import RUN_FILE

    p = Path(path)
    f = p if p.is_file() else p / RUN_FILE
    if not f.is_file():
        raise ConfigError(f"no {RUN_FILE} here (give a `sweep scene` output folder or a sweep point folder)",
                          where=path)
    return f


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"must be WIDTHxHEIGHT in pixels, got {text!r}", where="--size") from None
    if w < 16 or h < 16:
        raise ConfigError(f"must be at least 16x16, got {text!r}", where="--size")
    return w, h


def _blender(args, run_path: Path, out: Path) -> None:
    from experiments.render.blender import BlenderOptions, render_with_blender

    if args.samples < 1:
        raise ConfigError(f"must be >= 1, got {args.samples}", where="--samples")
    if args.every < 1:
        raise ConfigError(f"must be >= 1, got {args.every}", where="--every")
    w, h = _size(args.size)
    opts = BlenderOptions(samples=args.samples, width=w, height=h, every=args.every)
    shown = (lambda done, total: _say(f"blender frame {done}/{total}")) if not args.quiet else None
    result = render_with_blender(run_path, out, opts, progress=shown)
    if result.frames:
        _say(f"{len(result.frames)} Blender frames in {result.frames[0].parent}")
    if result.video:
        _say(f"video {result.video}")


def run(args) -> int:
    import warnings

    from experiments.render import render_run

    run_path = _run_file(args.run_dir)
    out = Path(args.out) if args.out else run_path.parent
    if args.blender:
        from experiments.render.blender import require_bpy

        require_bpy()  # before any work: say how to get it
    if args.surface:
        write_surface_outputs(args, run_path, out, _say)
    if args.blender:
        _blender(args, run_path, out)
    if not (args.surface or args.blender):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rendered = render_run(run_path, out, color=args.color, progress=not args.quiet)
        for w in caught:
            _say(f"warning: {w.message}")
        for what, path in (("video", rendered.video), ("contact sheet", rendered.sheet)):
            if path:
                _say(f"{what} {path}")
    return 0
