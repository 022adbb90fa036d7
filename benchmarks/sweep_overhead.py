"""What a sweep pays besides stepping: warm workers against one fresh process per point, same invocation.

Runs `configs/youngs_modulus.yaml` (the quick profile, and with --full the full one: the README's main job)
with `--isolation process` and with warm workers, alternating, each into a fresh results directory, with
the same jobs and threads; then measures the per-frame cost outside the substeps of the 6,400-particle
block-drop scene in this process. Reported per sweep:

- wall: the sweep's wall time (s), from the command's start to its end (imports and start-up included)
- stepping share: sum over points of step_time / (jobs x wall)
- overhead per point: (jobs x wall - sum of step_time) / points, and the intercept of a least-squares fit
  of the points' wall_time against their substeps (s)
- ratio: process wall / warm wall

Per-frame cost: the block-drop scene at a fixed dt of 5e-5 s for 0.1 s (2,000 substeps either way) at
4,000 and at 10 frames per second; (wall at 4000 fps - wall at 10 fps) / (frames difference), for the engine
alone (`Simulation.frames`) and through `run_scene` (run.nc written, snapshots every 40 frames), in process
CPU time (robust on a shared machine; one Taichi thread) and in wall time. Five alternating pairs; the
smallest time of each side is taken (the minimum is what the machine can do; load only adds). The last line
printed is one JSON object.

    python benchmarks/sweep_overhead.py                 # quick profile, 1 repeat
    python benchmarks/sweep_overhead.py --full --repeats 2
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "youngs_modulus.yaml"
SCENE = ROOT / "configs" / "studies" / "block_drop.yaml"


def run_sweep(profile: str | None, isolation: str, out: Path, jobs: int | None, threads: int | None) -> dict:
    cmd = [sys.executable, "-m", "experiments.cli", "run", str(CONFIG), "--out", str(out), "--isolation", isolation]
    cmd += ["--profile", profile] if profile else []
    cmd += ["--jobs", str(jobs)] if jobs else []
    cmd += ["--threads", str(threads)] if threads else []
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-3000:]}")
    df = pd.read_csv(out / "summary.csv")
    jobs_used = int(next(w for w in r.stderr.split("(")[1:] if "at once" in w).split()[0])
    slope, intercept = np.polyfit(df["substeps"].astype(float), df["wall_time"].astype(float), 1)
    stepping = float(df["step_time"].sum())
    return {"isolation": isolation, "wall": wall, "jobs": jobs_used, "points": len(df),
            "stepping_share": stepping / (jobs_used * wall),
            "overhead_per_point": (jobs_used * wall - stepping) / len(df), "fit_intercept": float(intercept),
            "fit_per_substep_ms": 1e3 * float(slope), "timing_line": r.stderr.strip().splitlines()[-1]}


def frame_cost(repeats: int = 5) -> dict:
    """ms per output frame outside the substeps (see the module docstring)."""
    from experiments.runner import run_scene
    from experiments.scene import load_scene

    tmp = Path(tempfile.mkdtemp(prefix="frame_cost-"))

    def spec(fps):
        return load_scene(str(SCENE), sets={"time.fixed_dt": 5e-5, "time.duration": 0.1, "time.fps": fps})

    def engine(fps):
        sim = spec(fps).build(threads=1)
        c0, t0, n = time.process_time(), time.perf_counter(), 0
        for _ in sim.frames(duration=0.1, fps=fps, sync_every=40):
            n += 1
        return time.process_time() - c0, time.perf_counter() - t0, n

    def scene(fps):
        c0, t0 = time.process_time(), time.perf_counter()
        o = run_scene(spec(fps), tmp / str(fps), threads=1, record={"fields": ["position", "velocity"], "every": 40})
        return time.process_time() - c0, time.perf_counter() - t0, o.frames

    engine(10), scene(10)  # compile
    out = {"particles": int(spec(10).build(threads=1).n_active)}
    for name, fn in (("engine", engine), ("run_scene", scene)):
        runs = [(fn(10), fn(4000)) for _ in range(repeats)]  # alternating (few frames, many frames)
        n = runs[0][1][2] - runs[0][0][2]
        for unit, k in (("cpu", 0), ("wall", 1)):
            lo, hi = min(r[0][k] for r in runs), min(r[1][k] for r in runs)
            out[f"{name}_{unit}_ms"] = 1e3 * (hi - lo) / n
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--full", action="store_true", help="also run the full profile (the README's main job)")
    ap.add_argument("--repeats", type=int, default=1, help="alternating process/warm pairs per profile")
    ap.add_argument("--jobs", type=int, default=None, help="sweep --jobs (default: the sweep's default)")
    ap.add_argument("--threads", type=int, default=None, help="sweep --threads (default: the sweep's default)")
    ap.add_argument("--no-frames", action="store_true", help="skip the per-frame cost")
    args = ap.parse_args()
    results: dict = {"sweeps": {}}
    work = Path(tempfile.mkdtemp(prefix="sweep_overhead-"))
    for profile in ["quick", *(["full"] if args.full else [])]:
        runs = {"process": [], "warm": []}
        for k in range(args.repeats):
            for isolation in ("process", "warm"):
                out = work / f"{profile}-{isolation}-{k}"
                r = run_sweep(None if profile == "full" else profile, isolation, out, args.jobs, args.threads)
                runs[isolation].append(r)
                print(f"{profile:5s} {isolation:7s} wall {r['wall']:7.1f} s  jobs {r['jobs']}  stepping "
                      f"{100 * r['stepping_share']:4.0f} %  overhead {r['overhead_per_point']:5.2f} s/point  "
                      f"fit intercept {r['fit_intercept']:5.2f} s", flush=True)
                shutil.rmtree(out, ignore_errors=True)
        med = {iso: {key: statistics.median(r[key] for r in rs) for key in ("wall", "stepping_share",
                                                                            "overhead_per_point", "fit_intercept")}
               for iso, rs in runs.items()}
        med["ratio"] = med["process"]["wall"] / med["warm"]["wall"]
        results["sweeps"][profile] = med
        print(f"{profile}: process / warm wall = {med['ratio']:.2f}", flush=True)
    if not args.no_frames:
        results["frames"] = frame_cost()
        f = results["frames"]
        print(f"per-frame cost outside the substeps ({f['particles']} particles), CPU (wall) ms: engine "
              f"{f['engine_cpu_ms']:.3f} ({f['engine_wall_ms']:.3f}), through run_scene {f['run_scene_cpu_ms']:.3f} "
              f"({f['run_scene_wall_ms']:.3f})", flush=True)
    shutil.rmtree(work, ignore_errors=True)
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
