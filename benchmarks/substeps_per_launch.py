"""Several substeps a launch against one, on the owned schedule (engine.owned_schedule, engine.device_clock).

Each row of `benchmarks/throughput.py` runs in one process at 2 threads (pinned, the owned schedule); the
same simulation then alternates, round after round, between launches of up to `check_every` substeps (the
default) and one substep a launch with the host planning each (what the engine did before the device
clock), so both sides see the same machine from one second to the next. Prints substeps per second of
each side, the median of the rounds' ratios and CPU time over wall time; JSON as the last line.

    python benchmarks/substeps_per_launch.py [--rows water mixed 3d cube scale-1] [--rounds 8]
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput  # noqa: E402 - the rows' scenes


def measure(row: str, threads: int, rounds: int, substeps: int) -> dict:
    sim, dt = throughput.engine_simulation(row, threads)
    if sim.solver.many is None:
        raise SystemExit(f"{row}: not on the owned schedule (threads not pinned?): nothing to compare")
    sim.advance(21 * dt)
    most = sim._most_substeps  # the launch length the engine uses (engine.device_clock.most_substeps)
    sides = {"many": most, "one": 1}
    rates = {k: [] for k in sides}
    cpu = {k: [] for k in sides}
    ratios = []
    for r in range(rounds):
        for side in (("many", "one") if r % 2 == 0 else ("one", "many")):
            sim._most_substeps = sides[side]
            s0, t0, c0 = sim.step_count, time.perf_counter(), time.process_time()
            sim.advance(sim.t + substeps * dt)
            wall = time.perf_counter() - t0
            rates[side].append((sim.step_count - s0) / wall)
            cpu[side].append((time.process_time() - c0) / wall)
        ratios.append(rates["many"][-1] / rates["one"][-1])
    return {"row": row, "particles": sim.n_active, "substeps_per_launch": most,
            "many_rate": statistics.median(rates["many"]), "one_rate": statistics.median(rates["one"]),
            "ratio": statistics.median(ratios), "ratios": ratios,
            "many_cpu_wall": statistics.median(cpu["many"]), "one_cpu_wall": statistics.median(cpu["one"])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=["water", "mixed", "3d", "cube", "scale-1"],
                    choices=list(throughput.ROWS))
    ap.add_argument("--rounds", type=int, default=8, help="alternations per row (median of their ratios)")
    ap.add_argument("--substeps", type=int, default=200, help="substeps per side and round")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--row", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.row:  # one row in this process (one Taichi runtime per process)
        print(json.dumps(measure(args.row, args.threads, args.rounds, args.substeps)))
        return 0
    import subprocess

    print(f"{'row':<9} {'particles':>9} {'per launch':>10} {'many /s':>9} {'one /s':>9} {'ratio':>6} "
          f"{'cpu/wall':>9}")
    results = []
    for row in args.rows:
        out = subprocess.run([sys.executable, __file__, "--row", row, "--rounds", str(args.rounds),
                              "--substeps", str(args.substeps), "--threads", str(args.threads)],
                             capture_output=True, text=True, check=True).stdout
        res = json.loads(out.strip().splitlines()[-1])
        results.append(res)
        print(f"{row:<9} {res['particles']:>9} {res['substeps_per_launch']:>10} {res['many_rate']:>9.0f} "
              f"{res['one_rate']:>9.0f} {res['ratio']:>6.2f} {res['many_cpu_wall']:>4.2f}/{res['one_cpu_wall']:.2f}",
              flush=True)
    print(json.dumps({"unit": "substeps/s", "threads": args.threads, "rows": results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
