"""`sweep scene FILE`: validate a scene, simulate it, store run.nc and render a video and a contact sheet.

    sweep scene configs/scenes/fountain.yaml --profile quick
    sweep scene configs/scenes/elastic_horse.yaml --preview          # initial particles only
    sweep scene configs/scenes/four_jets.yaml --set time.duration=0.5 --color speed --ply
    sweep scene configs/scenes/fountain_3d.yaml --profile quick --surface    # + water surface meshes
    sweep scene configs/scenes/ball_vs_three.yaml --no-render                # run.nc only
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from experiments.commands.render import COLORS, add_surface_options, write_surface_outputs
from experiments.errors import ConfigError
from experiments.overrides import parse_sets

DEFAULT_ROOT = Path("results") / "scenes"


def register(subparsers) -> None:
    p = subparsers.add_parser("scene", help="simulate, store and render one scene config",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", help="scene YAML file (configs/scenes/*.yaml)")
    p.add_argument("--out", help="output folder (default results/scenes/<name>[-<profile>])")
    p.add_argument("--profile", help="apply the named profile of the file (e.g. quick)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key by dotted path, e.g. objects.block.material.E=2e5 (repeatable)")
    p.add_argument("--color", default="object", choices=COLORS,
                   help="particle colours (default: each object's colour)")
    p.add_argument("--ply", action="store_true", help="also write one binary PLY point cloud per snapshot")
    p.add_argument("--frames", action="store_true", help="also write one PNG per snapshot")
    p.add_argument("--preview", action="store_true", help="render the initial particles without simulating")
    p.add_argument("--no-render", action="store_true",
                   help="store run.nc only: no video, contact sheet, frames or PLY (`sweep render` draws later)")
    add_surface_options(p)
    p.add_argument("--threads", type=int, default=None, help="CPU threads for Taichi (default: all, or $MPM_THREADS)")
    p.add_argument("--every", type=int, default=1, help="store particles every N frames (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def _say(text: str) -> None:
    print(f"sweep scene: {text}", file=sys.stderr)


def load(args):
    from experiments.scene import load_scene

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = load_scene(args.file, profile=args.profile, sets=parse_sets(args.set))
    for w in caught:
        _say(f"warning: {w.message}")
    return spec


def output_dir(args, spec) -> Path:
    if args.out:
        return Path(args.out)
    return DEFAULT_ROOT / (spec.name + (f"-{args.profile}" if args.profile else ""))


def _simulate(spec, out: Path, args):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from experiments.runner import run_scene

    n_frames = int(round(spec.duration * spec.fps))
    columns = [TextColumn("[bold]simulate[/] {task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("t = {task.fields[t]:.3f} s"), TimeElapsedColumn()]
    with Progress(*columns, disable=args.quiet, transient=True) as bar:
        task = bar.add_task(spec.name, total=n_frames + 1, t=0.0)
        progress = lambda frame: bar.update(task, advance=1, t=frame.time)  # noqa: E731
        return run_scene(spec, out, record={"fields": ["position", "velocity"], "every": args.every},
                         threads=args.threads, progress=progress)


def run(args) -> int:
    if args.every < 1:
        raise ConfigError(f"must be >= 1, got {args.every}", where="--every")
    if args.threads is not None and args.threads < 1:
        raise ConfigError(f"must be >= 1, got {args.threads}", where="--threads")
    spec = load(args)
    out = output_dir(args, spec)
    from experiments.render import render_preview, render_run

    if args.preview:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            path = render_preview(spec.sample(), spec.domain.size, out / "preview.png", color=args.color,
                                  title=spec.name, colors=spec.object_colors)
        for w in caught:
            _say(f"warning: {w.message}")
        counts = ", ".join(f"{n}: {len(spec.positions(n))}" for n in spec.objects) or "no objects: emitters only"
        _say(f"preview {path} ({counts} particles)")
        return 0
    outcome = _simulate(spec, out, args)
    _say(f"{outcome.status} in {outcome.wall_time:.1f} s, {outcome.substeps} substeps -> {outcome.run_path}")
    if outcome.status != "ok":
        _say(outcome.message)
    if outcome.run_path is None or not Path(outcome.run_path).exists():
        return 1
    if args.surface:
        write_surface_outputs(args, Path(outcome.run_path), out, _say)
    if args.no_render:
        return 0 if outcome.status == "ok" else 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rendered = render_run(outcome.run_path, out, color=args.color, ply=args.ply, frames=args.frames,
                              name=spec.name, progress=not args.quiet)
    for w in caught:
        _say(f"warning: {w.message}")
    for what, path in (("video", rendered.video), ("contact sheet", rendered.sheet)):
        if path:
            _say(f"{what} {path}")
    if rendered.ply:
        _say(f"{len(rendered.ply)} PLY files in {rendered.ply[0].parent}")
    if rendered.frames:
        _say(f"{len(rendered.frames)} PNG frames in {rendered.frames[0].parent}")
    return 0 if outcome.status == "ok" else 1
