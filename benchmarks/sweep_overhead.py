"""What a sweep pays besides stepping: warm workers against one fresh process per point, and against batched
sweeps (`--batch N`, warm workers), same invocation.

Runs `configs/youngs_modulus.yaml` (the quick profile, and with --full the full one: the README's main job)
with `--isolation process`, with warm workers and with warm workers and `--batch N` (default `auto`;
`--batch 1` leaves that mode out), alternating, each into a fresh results directory, with the same jobs
and threads; then measures the per-frame cost outside the substeps of the 6,400-particle
block-drop scene in this process. Reported per sweep:

- wall: the sweep's wall time (s), from the command's start to its end (imports and start-up included)
- stepping share: sum over points of step_time / (jobs x wall)
- overhead per point: (jobs x wall - sum of step_time) / points, and the intercept of a least-squares fit
  of the points' wall_time against their substeps (s)
- cpu: the CPU time of the sweep and its workers (user + system of the finished child processes) over wall
- ratio: process wall / warm wall; batch ratio: warm wall / batch wall (> 1: the batches are faster)

Per-frame cost: the block-drop scene at a fixed dt of 5e-5 s for 0.1 s (2,000 substeps either way) at
20,000 (a frame after every substep) and at 10 frames per second, for the engine alone (`Simulation.frames`)
and through `run_scene` (run.nc written, snapshots every 40 frames), one Taichi thread. Each run's time
outside stepping is its time less its own stepping time (the sum of the frames' `stats.wall`, what a
point's `step_time` adds up), in wall and in process CPU time; the per-frame cost is (outside at 20,000 fps
- outside at 10 fps) / (frames difference), so the constant costs of a run (build, file layout) cancel.
Subtracting each run's stepping first matters on a noisy host: the 2,000 substeps' own spread (0.9-1.1 s
from run to run, 0.1 ms a frame at 2,000 frames) swamped the difference of the two runs' totals, which
this benchmark took before (0.11-0.24 ms a frame in three runs minutes apart). Five alternating pairs; the
median of the pairs' differences is reported, with their range. The last line printed is one JSON object.

    python benchmarks/sweep_overhead.py                 # quick profile, 1 repeat
    python benchmarks/sweep_overhead.py --full --repeats 2
    python benchmarks/sweep_overhead.py --batch 5 --repeats 3 --no-frames
    python benchmarks/sweep_overhead.py --rates --modes none --no-frames   # only the rates below

With --rates, also the stepping rate against the particle count (what `--batch auto`'s target of ~50,000
particles a batch rests on): the full block-drop scene (n_grid 120) at ppc 1, 4, 16, 64 (1,600 to 102,400
particles, the same grid), a fixed dt of 1e-5 s, 200 substeps after a warm-up, on 1 and 2 Taichi threads
(a fresh process each); particle-substeps per second of wall and of process CPU time, best of 3.
"""

from __future__ import annotations

import argparse
import json
import os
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


MODES = {"process": ("process", None), "warm": ("warm", None), "batch": ("warm", "batch")}


def run_sweep(profile: str | None, mode: str, out: Path, jobs: int | None, threads: int | None,
              batch: str = "1") -> dict:
    isolation, batched = MODES[mode]
    cmd = [sys.executable, "-m", "experiments.cli", "run", str(CONFIG), "--out", str(out), "--isolation", isolation]
    cmd += ["--profile", profile] if profile else []
    cmd += ["--jobs", str(jobs)] if jobs else []
    cmd += ["--threads", str(threads)] if threads else []
    cmd += ["--batch", batch] if batched else []
    c0, t0 = os.times(), time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall, c1 = time.perf_counter() - t0, os.times()
    cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    if r.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-3000:]}")
    df = pd.read_csv(out / "summary.csv")
    jobs_used = int(next(w for w in r.stderr.split("(")[1:] if "at once" in w).split()[0])
    slope, intercept = np.polyfit(df["substeps"].astype(float), df["wall_time"].astype(float), 1)
    stepping = float(df["step_time"].sum())
    batch_size = int(r.stderr.split("batch size ")[1].split()[0]) if "batch size " in r.stderr else 1
    return {"mode": mode, "isolation": isolation, "batch": batch_size, "wall": wall, "cpu_over_wall": cpu / wall,
            "jobs": jobs_used, "points": len(df),
            "stepping_share": stepping / (jobs_used * wall),
            "overhead_per_point": (jobs_used * wall - stepping) / len(df), "fit_intercept": float(intercept),
            "fit_per_substep_ms": 1e3 * float(slope), "timing_line": r.stderr.strip().splitlines()[-1]}


RATE_PPC = (1, 4, 16, 64)


def substep_rates(repeats: int = 3, substeps: int = 200) -> dict:
    """Particle-substeps per second of the block drop at each RATE_PPC, in this process (one thread count)."""
    from experiments.scene import load_scene

    out = {}
    for ppc in RATE_PPC:
        spec = load_scene(str(SCENE), sets={"time.fixed_dt": 1e-5, "objects.block.sampling.ppc": ppc})
        sim = spec.build()
        sim.advance(20 * 1e-5)  # compiled, and off the first substeps
        best_wall = best_cpu = float("inf")
        for _ in range(repeats):
            t_end = sim.t + substeps * 1e-5
            c0, t0 = time.process_time(), time.perf_counter()
            stats = sim.advance(t_end)
            best_wall = min(best_wall, time.perf_counter() - t0)
            best_cpu = min(best_cpu, time.process_time() - c0)
            assert stats.substeps == substeps, stats.substeps
        n = int(sim.n_active)
        out[str(n)] = {"ppc": ppc, "wall_rate": n * substeps / best_wall, "cpu_rate": n * substeps / best_cpu,
                       "us_per_substep": 1e6 * best_wall / substeps}
    return out


def rates_by_threads(threads=(1, 2)) -> dict:
    """substep_rates on each thread count, each in a fresh process (Taichi's thread count is set per process)."""
    res = {}
    for t in threads:
        env = {**os.environ, "MPM_THREADS": str(t)}
        r = subprocess.run([sys.executable, __file__, "--rates-in-process"], cwd=ROOT, env=env, capture_output=True,
                           text=True)
        if r.returncode:
            raise RuntimeError(r.stderr[-3000:])
        res[str(t)] = json.loads(r.stdout.strip().splitlines()[-1])
        for n, v in res[str(t)].items():
            print(f"rate  {t} thread(s)  {int(n):7d} particles (ppc {v['ppc']:2d}): {v['wall_rate']:.3g} particle-"
                  f"substeps/s wall, {v['cpu_rate']:.3g} per CPU s, {v['us_per_substep']:.0f} us/substep", flush=True)
    return res


HIGH_FPS = 20000.0  # 1 / the per-frame scene's fixed dt: a frame after every substep


def frame_cost(repeats: int = 5) -> dict:
    """ms per output frame outside the substeps (see the module docstring)."""
    from experiments.runner import run_scene
    from experiments.scene import load_scene

    tmp = Path(tempfile.mkdtemp(prefix="frame_cost-"))

    def spec(fps):
        return load_scene(str(SCENE), sets={"time.fixed_dt": 5e-5, "time.duration": 0.1, "time.fps": fps})

    def engine(fps):
        """(outside stepping: CPU s, wall s), frames"""
        sim = spec(fps).build(threads=1)
        c0, t0, n, stepping = time.process_time(), time.perf_counter(), 0, 0.0
        for frame in sim.frames(duration=0.1, fps=fps, sync_every=40):
            n += 1
            stepping += frame.stats.wall
        return time.process_time() - c0 - stepping, time.perf_counter() - t0 - stepping, n

    def scene(fps):
        stepping = [0.0]

        def add(frame):
            stepping[0] += frame.stats.wall

        c0, t0 = time.process_time(), time.perf_counter()
        o = run_scene(spec(fps), tmp / str(fps), threads=1, record={"fields": ["position", "velocity"], "every": 40},
                      progress=add)
        return time.process_time() - c0 - stepping[0], time.perf_counter() - t0 - stepping[0], o.frames

    engine(10), scene(10)  # compile
    out = {"particles": int(spec(10).build(threads=1).n_active)}
    for name, fn in (("engine", engine), ("run_scene", scene)):
        # alternating (few frames, many frames). A frame after every substep, not 4,000 fps (a frame every
        # 5 substeps), so that a frame's own cost is measured over 2,000 frames
        runs = [(fn(10), fn(HIGH_FPS)) for _ in range(repeats)]
        for unit, k in (("cpu", 0), ("wall", 1)):
            per = sorted(1e3 * (hi[k] - lo[k]) / (hi[2] - lo[2]) for lo, hi in runs)
            out[f"{name}_{unit}_ms"] = statistics.median(per)
            out[f"{name}_{unit}_ms_range"] = [per[0], per[-1]]
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--full", action="store_true", help="also run the full profile (the README's main job)")
    ap.add_argument("--repeats", type=int, default=1, help="alternating process/warm pairs per profile")
    ap.add_argument("--jobs", type=int, default=None, help="sweep --jobs (default: the sweep's default)")
    ap.add_argument("--threads", type=int, default=None, help="sweep --threads (default: the sweep's default)")
    ap.add_argument("--no-frames", action="store_true", help="skip the per-frame cost")
    ap.add_argument("--batch", default="auto", metavar="N|auto",
                    help="sweep --batch of the batched mode (default auto; 1: no batched mode)")
    ap.add_argument("--modes", default=None, help="comma-separated subset of process,warm,batch (default all; "
                                                  "none: no sweeps)")
    ap.add_argument("--rates", action="store_true", help="also the stepping rate against the particle count")
    ap.add_argument("--rates-in-process", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.rates_in_process:
        print(json.dumps(substep_rates()))
        return 0
    modes = args.modes.split(",") if args.modes else ["process", "warm", *(["batch"] if args.batch != "1" else [])]
    modes = [m for m in modes if m != "none"]
    results: dict = {"sweeps": {}, "batch_option": args.batch}
    work = Path(tempfile.mkdtemp(prefix="sweep_overhead-"))
    keys = ("wall", "cpu_over_wall", "stepping_share", "overhead_per_point", "fit_intercept", "batch")
    for profile in ["quick", *(["full"] if args.full else [])]:
        runs: dict[str, list] = {m: [] for m in modes}
        for k in range(args.repeats):
            for mode in modes:  # alternating: one run of each mode per repeat
                out = work / f"{profile}-{mode}-{k}"
                r = run_sweep(None if profile == "full" else profile, mode, out, args.jobs, args.threads, args.batch)
                runs[mode].append(r)
                print(f"{profile:5s} {mode:7s} wall {r['wall']:7.1f} s  cpu/wall {r['cpu_over_wall']:4.2f}  jobs "
                      f"{r['jobs']}  batch {r['batch']:2d}  stepping {100 * r['stepping_share']:4.0f} %  overhead "
                      f"{r['overhead_per_point']:5.2f} s/point  fit intercept {r['fit_intercept']:5.2f} s", flush=True)
                shutil.rmtree(out, ignore_errors=True)
        med = {m: {key: statistics.median(r[key] for r in rs) for key in keys} for m, rs in runs.items()}
        if "process" in med and "warm" in med:
            med["ratio"] = med["process"]["wall"] / med["warm"]["wall"]
            print(f"{profile}: process / warm wall = {med['ratio']:.2f}", flush=True)
        if "batch" in med and "warm" in med:
            med["batch_ratio"] = med["warm"]["wall"] / med["batch"]["wall"]
            print(f"{profile}: warm / batch (--batch {args.batch}) wall = {med['batch_ratio']:.2f}", flush=True)
        results["sweeps"][profile] = med
    if args.rates:
        results["rates"] = rates_by_threads()
    if not args.no_frames:
        results["frames"] = frame_cost()
        f = results["frames"]
        print(f"per-frame cost outside the substeps ({f['particles']} particles), CPU (wall) ms, median "
              f"[range] of the pairs: engine {f['engine_cpu_ms']:.3f} ({f['engine_wall_ms']:.3f}) "
              f"[{f['engine_wall_ms_range'][0]:.3f}-{f['engine_wall_ms_range'][1]:.3f}], through run_scene "
              f"{f['run_scene_cpu_ms']:.3f} ({f['run_scene_wall_ms']:.3f}) "
              f"[{f['run_scene_wall_ms_range'][0]:.3f}-{f['run_scene_wall_ms_range'][1]:.3f}]", flush=True)
    shutil.rmtree(work, ignore_errors=True)
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
