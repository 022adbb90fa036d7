"""The GPU check, one prepared script for a machine with a GPU (run it there; it needs nothing else).

1. Agreement: every verification config's quick profile (configs/verification/*.yaml) through
   `sweep run --arch cpu` and `sweep run --arch ARCH`, both with one job; per config, statuses equal and
   the largest relative difference of each metric column (float32 sums in another order: atomic adds on
   the GPU against the CPU's slabs).
2. Speed: the youngs_modulus quick profile (and the full one with --full) through `sweep run --arch ARCH`
   one point at a time (--batch 1) and batched (--batch auto), same invocation, alternating; the sweep's
   wall time each and the ratio; plus the engine alone (benchmarks/device_run.py --warmup) on the block
   drop's five quick points, one after the other against one Batch.

    python benchmarks/gpu_check.py                 # arch cuda, quick profiles
    python benchmarks/gpu_check.py --full --out /tmp/gpu_check

Prints a table per part and one JSON object as the last line. The device itself is named (nvidia-smi).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
VERIFICATION = sorted((ROOT / "configs" / "verification").glob("*.yaml"))
IGNORED = {"wall_time", "step_time", "substeps", "frames"}  # costs, not answers


def sweep(args: list[str], timeout: float) -> tuple[int, float, str]:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "experiments.cli", "run", *args], cwd=ROOT, capture_output=True,
                         text=True, timeout=timeout)
    return out.returncode, time.perf_counter() - t0, out.stdout[-1500:] + out.stderr[-1500:]


def device_name() -> str:
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=name,memory.total", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=30)
        return out.stdout.strip() or "unknown"
    except OSError:
        return "unknown (no nvidia-smi)"


def agreement(arch: str, work: Path, timeout: float, only: list[str] | None = None) -> list[dict]:
    rows = []
    for cfg in [c for c in VERIFICATION if not only or c.stem in only]:
        frames = {}
        for a in ("cpu", arch):
            out = work / f"{cfg.stem}-{a}"
            rc, wall, tail = sweep([str(cfg), "--profile", "quick", "--arch", a, "--jobs", "1", "--no-plot",
                                    "--out", str(out)], timeout)
            frames[a] = pd.read_csv(out / "summary.csv") if (out / "summary.csv").is_file() else None
            if frames[a] is None:
                print(f"{cfg.stem} on {a}: no summary (exit {rc})\n{tail}")
        cpu, dev = frames["cpu"], frames[arch]
        if cpu is None or dev is None:
            rows.append({"config": cfg.stem, "same_status": False, "worst_metric": None, "worst_rel": None})
            continue
        same = list(cpu["status"]) == list(dev["status"])
        worst, worst_rel = None, 0.0
        for col in cpu.columns:
            if col in IGNORED or not pd.api.types.is_float_dtype(cpu[col]) or col not in dev:
                continue
            a, b = cpu[col].to_numpy(float), dev[col].to_numpy(float)
            rel = np.nanmax(np.abs(a - b) / np.maximum(np.abs(a), 1e-12)) if np.isfinite(a).any() else 0.0
            if rel > worst_rel:
                worst, worst_rel = col, float(rel)
        rows.append({"config": cfg.stem, "same_status": same, "worst_metric": worst, "worst_rel": worst_rel})
    return rows


def speed(arch: str, profiles: list[str | None], work: Path, timeout: float) -> list[dict]:
    rows = []
    for prof in profiles:
        walls: dict[str, list[float]] = {"1": [], "auto": []}
        for rep in range(2):
            for batch in ("1", "auto"):
                out = work / f"ym-{prof or 'full'}-{batch}-{rep}"
                extra = ["--profile", prof] if prof else []
                rc, wall, tail = sweep(["configs/youngs_modulus.yaml", *extra, "--arch", arch, "--batch", batch,
                                        "--jobs", "1", "--no-plot", "--out", str(out)], timeout)
                if rc not in (0, 1):
                    print(f"youngs_modulus {prof} --batch {batch}: exit {rc}\n{tail}")
                walls[batch].append(wall)
        one, auto = min(walls["1"]), min(walls["auto"])
        rows.append({"profile": prof or "full", "one_at_a_time_s": one, "batched_s": auto, "ratio": one / auto})
    return rows


def engine_batch(arch: str) -> dict:
    base = [sys.executable, str(ROOT / "benchmarks" / "device_run.py"), "--arch", arch, "--scene",
            "configs/studies/block_drop.yaml", "--profile", "quick", "--duration", "0.2", "--warmup"]
    for E in (1e3, 1e4, 1e5, 1e6, 1e7):
        base += ["--set", f"objects.block.material.E={E}"]
    walls = {}
    for flag in ([], ["--batch"]):
        out = subprocess.run(base + flag, capture_output=True, text=True, cwd=ROOT, timeout=900)
        walls["batched" if flag else "alone"] = json.loads(out.stdout.strip().splitlines()[-1])["wall_s"]
    return {**walls, "ratio": walls["alone"] / walls["batched"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="cuda")
    ap.add_argument("--full", action="store_true", help="also the youngs_modulus full profile")
    ap.add_argument("--out", default=None, help="where the sweeps write (default: a temporary folder)")
    ap.add_argument("--timeout", type=float, default=900, help="seconds per sweep")
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME",
                    help="only these verification configs (e.g. free_fall; a dry run of the script on the CPU)")
    args = ap.parse_args(argv)
    work = Path(args.out or tempfile.mkdtemp(prefix="gpu_check-"))
    work.mkdir(parents=True, exist_ok=True)
    device = device_name()
    print(f"device: {device}; arch {args.arch}")
    agree = agreement(args.arch, work, args.timeout, args.only)
    print(pd.DataFrame(agree).to_string(index=False))
    fast = speed(args.arch, ["quick"] + ([None] if args.full else []), work, args.timeout)
    print(pd.DataFrame(fast).to_string(index=False))
    eng = engine_batch(args.arch)
    print(f"engine, block drop quick, 5 points: alone {eng['alone']:.2f} s, batched {eng['batched']:.2f} s, "
          f"{eng['ratio']:.2f}x")
    print(json.dumps({"device": device, "arch": args.arch, "agreement": agree, "sweeps": fast, "engine": eng}))
    return 0 if all(r["same_status"] for r in agree) else 1


if __name__ == "__main__":
    raise SystemExit(main())
