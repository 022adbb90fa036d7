"""What one warm sweep point costs besides stepping, this checkout against another (e.g. main), same machine.

Each side is a warm worker process (`--worker ROOT`: the code of that checkout imported, one Taichi thread)
that runs the same points of `configs/youngs_modulus.yaml` (quick profile, E = 1e4, 1e5, 1e6) through
`experiments.worker.run_point` (scene load, build, run.nc, metrics, provenance, DONE), each once to warm
up, then `--repeat` times into fresh point directories. The sides alternate, `--rounds` times. Reported
per side, over every measured point: the median wall time of `run_point` outside the engine's stepping
(wall - step_time: the engine's frame ends, the run file, metrics, the point's files), the median CPU time
of the whole point over its wall time, and the median wall time. The last line printed is one JSON object.

The difference is the experiments side's only when both checkouts have the same engine (outside stepping
includes the engine's frame ends): compare against the commit this branch started from, e.g.
`git archive <base> | tar -x -C /tmp/base`.

    python benchmarks/point_overhead.py --base /tmp/base             # this checkout against another
    python benchmarks/point_overhead.py --base /work/main --rounds 5 --repeat 3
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

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "youngs_modulus.yaml"
VALUES = (1.0e4, 1.0e5, 1.0e6)


def use_checkout(root: Path) -> None:
    """Import `engine` and `experiments` from `root` (an editable install's finder would give this one's)."""
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__.lower()
                        and "editable" not in getattr(f, "__name__", "").lower()]
    sys.path.insert(0, str(root))


def worker(root: Path, configs: list[Path], repeat: int, scratch: Path) -> list[dict]:
    use_checkout(root)
    from experiments import worker as w

    assert Path(w.__file__).resolve().is_relative_to(root.resolve()), w.__file__

    def point(cfg: Path, name: str) -> dict:
        d = scratch / name
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        shutil.copy(cfg, d / "config.json")
        t0, c0 = time.perf_counter(), time.process_time()
        done = w.run_point(d)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        shutil.rmtree(d, ignore_errors=True)
        return {"wall": wall, "cpu": cpu, "step_time": done["step_time"], "status": done["status"]}

    for i, cfg in enumerate(configs):
        point(cfg, f"warm{i}")
    return [point(cfg, f"p{r}-{i}") for r in range(repeat) for i, cfg in enumerate(configs)]


def point_configs(folder: Path) -> list[Path]:
    from experiments.config import load_plan
    from experiments.sweep import point_config

    plan = load_plan(str(CONFIG), profile="quick")
    out = []
    for p in plan.points:
        if p.values["E"] in VALUES:
            path = folder / f"E{p.values['E']:g}.json"
            path.write_text(json.dumps(point_config(plan, p, threads=1)))
            out.append(path)
    return out


def summary(rows: list[dict]) -> dict:
    outside = [r["wall"] - r["step_time"] for r in rows]
    return {"points": len(rows), "outside_stepping_s": statistics.median(outside),
            "outside_stepping_mean_s": statistics.fmean(outside), "wall_s": statistics.median(r["wall"] for r in rows),
            "cpu_over_wall": statistics.median(r["cpu"] / r["wall"] for r in rows),
            "step_time_s": statistics.median(r["step_time"] for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, help="the other checkout (e.g. /work/main)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--configs", nargs="*", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--scratch", type=Path, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(worker(a.worker, a.configs, a.repeat, a.scratch)))
        return
    tmp = Path(tempfile.mkdtemp(prefix="point_overhead-"))
    configs = point_configs(tmp)
    sides = {"this": ROOT, **({"base": a.base.resolve()} if a.base else {})}
    rows: dict[str, list[dict]] = {k: [] for k in sides}
    env = {**os.environ, "MPM_THREADS": "1", "HDF5_USE_FILE_LOCKING": "FALSE"}
    try:
        for r in range(a.rounds):
            order = list(sides) if r % 2 else list(sides)[::-1]
            for side in order:
                cmd = [sys.executable, __file__, "--worker", str(sides[side]), "--repeat", str(a.repeat),
                       "--scratch", str(tmp / side), "--configs", *map(str, configs)]
                proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=sides[side])
                if proc.returncode:
                    raise RuntimeError(f"{side} worker failed:\n{proc.stderr[-3000:]}")
                got = json.loads(proc.stdout.strip().splitlines()[-1])
                rows[side] += got
                print(f"round {r + 1} {side}: outside stepping per point "
                      + " ".join(f"{x['wall'] - x['step_time']:.3f}" for x in got) + " s", file=sys.stderr)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {side: summary(v) for side, v in rows.items()}
    for side, s in result.items():
        print(f"{side:5s} ({sides[side]}): {s['points']} points, outside stepping {s['outside_stepping_s']:.3f} s "
              f"(median; mean {s['outside_stepping_mean_s']:.3f}), wall {s['wall_s']:.3f} s, stepping "
              f"{s['step_time_s']:.3f} s, cpu/wall {s['cpu_over_wall']:.2f}")
    if "base" in result:
        result["saved_per_point_s"] = result["base"]["outside_stepping_s"] - result["this"]["outside_stepping_s"]
        print(f"saved per point: {result['saved_per_point_s']:.3f} s (median outside stepping, base - this)")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
