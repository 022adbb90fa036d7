"""One scene on one arch, in this process, as JSON: the shared runner of benchmarks/gpu_check.py and
tests/test_gpu.py (each arch needs a process of its own: Taichi's runtime is fixed at its first start).

    python benchmarks/device_run.py --arch cuda --scene configs/studies/block_drop.yaml --profile quick \
        --set objects.block.material.E=1e5 --set objects.block.material.E=1e6 --duration 0.2 [--batch]

Each `--set` list entry (repeat the key for several worlds) is one point; with --batch they run as the
worlds of one engine.Batch, else one after the other. Prints one JSON object: per point the frame
diagnostics (total energy, per-object centre of mass), substeps, error; and the wall time of stepping.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def point_sets(items: list[str]) -> list[dict]:
    """--set k=v entries into one override dict per point (a repeated key starts the next point)."""
    points: list[dict] = [{}]
    for item in items:
        key, _, value = item.partition("=")
        if key in points[-1]:
            points.append(dict(points[-1]))
        points[-1][key] = float(value)
    return points


def summary(events) -> dict:
    from engine import SimulationDiverged

    out = {"time": [], "total": [], "com": [], "substeps": 0, "error": None}
    for ev in events:
        if isinstance(ev, SimulationDiverged):
            out["error"] = [ev.check, ev.step]
            continue
        out["time"].append(ev.time)
        out["total"].append(float(ev.diagnostics["total"]))
        out["com"].append(ev.diagnostics["object_com"].tolist())
        out["substeps"] += int(ev.stats.substeps)
    return out


def run(specs: list, arch: str, batched: bool, duration: float, fps: float) -> list[dict]:
    """Every point for `duration` s: as the worlds of one Batch, or one after the other."""
    from engine import Batch, SimulationDiverged

    if batched:
        sims = [sp.build(arch=arch, attach=False) for sp in specs]
        events: dict[int, list] = {i: [] for i in range(len(sims))}
        for i, ev in Batch(sims).frames(duration, fps):
            events[i].append(ev)
        return [summary(events[i]) for i in range(len(sims))]
    results = []
    for sp in specs:
        sim = sp.build(arch=arch)
        evs: list = []
        try:
            evs.extend(sim.frames(duration, fps))
        except SimulationDiverged as err:
            evs.append(err)
        results.append(summary(evs))
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--scene", required=True)
    ap.add_argument("--profile", default=None)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--fps", type=float, default=None)
    ap.add_argument("--batch", action="store_true")
    ap.add_argument("--warmup", action="store_true", help="run every point for one frame first, untimed "
                    "(compiles the kernels), so wall_s is stepping alone")
    args = ap.parse_args(argv)
    from experiments.scene import load_scene

    specs = []
    for sets in point_sets(args.set):
        specs.append(load_scene(args.scene, profile=args.profile, sets=sets))
    duration = args.duration or float(specs[0].duration)
    fps = args.fps or float(specs[0].fps)
    if args.warmup:
        run(specs, args.arch, args.batch, 1.0 / fps, fps)
    t0 = time.perf_counter()
    results = run(specs, args.arch, args.batch, duration, fps)
    wall = time.perf_counter() - t0
    from engine import runtime

    print(json.dumps({"arch": runtime.info().get("arch"), "batch": args.batch, "wall_s": wall, "points": results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
