"""Thread scaling from two live processes taking turns: the 1-thread build against the T-thread build.

`benchmarks/throughput.py` times each thread count in a fresh process of its own, one after the other, so a
row's 2 / 1 thread compares two stretches of the host's time, seconds apart; on the 2-core guest the same
row moves by up to 25 % from run to run that way. `benchmarks/thread_idle.py`'s `in process` column takes
turns inside one process, but its one thread is the owned schedule's loop at one thread, not the serial
build a 1-thread run uses (2-4 % slower in 2D, 8 % faster in 3D: docs/benchmarks.md, twenty-first session).

Here both builds run at once, each in its own process (the 1-thread one serial, the T-thread one pinned, on
the owned schedule), from the same scene, and step in turn: windows of `--substeps` substeps in ABBA order
(1, T, T, 1), each process waiting (blocked on a pipe, its threads asleep) while the other steps. Both
processes step the same simulated time window by window, so a round compares the same work in the same
seconds of the host. The result per row is the median over the rounds of T threads' rate over one
thread's, with its range and the CPU time over wall time of each side.

    python benchmarks/live_pair.py [--rows water mixed 3d scale-1 cube] [--threads 2] [--substeps 400]
                                   [--rounds 8]

The last line printed is one JSON object.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput  # noqa: E402 - the rows' scenes

TAG = "@live_pair "  # the protocol's lines on the worker's stdout (Taichi prints its banner there too)


def serve(row: str, threads: int) -> None:
    """A worker: the row's simulation at `threads`, warmed up; then one window of N substeps per line "N"
    on stdin, its rate and CPU time over wall time answered on stdout."""
    sim, dt = throughput.engine_simulation(row, threads)
    sim.advance(21 * dt)
    schedule = "serial" if threads == 1 else ("owned" if sim.solver.scatter.owned is not None else "pool")
    print(TAG + json.dumps({"ready": True, "schedule": schedule, "particles": sim.n_active}), flush=True)
    for line in sys.stdin:
        n = int(line)
        n0, t0, c0 = sim.step_count, time.perf_counter(), time.process_time()
        sim.advance(sim.t + n * dt)
        wall = time.perf_counter() - t0
        steps = sim.step_count - n0
        print(TAG + json.dumps({"rate": steps * sim.n_active / wall, "cpu_wall": (time.process_time() - c0) / wall}),
              flush=True)


class Worker:
    def __init__(self, row: str, threads: int):
        self.proc = subprocess.Popen([sys.executable, __file__, "--serve", row, "--threads", str(threads)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.info = self._answer()
        if self.info.get("schedule") == "pool" and threads > 1:
            raise SystemExit(f"{row}: {threads} threads not on the owned schedule (not pinned?)")

    def _answer(self) -> dict:
        for line in self.proc.stdout:
            if line.startswith(TAG):
                return json.loads(line[len(TAG):])
        raise RuntimeError(f"worker ended (exit {self.proc.wait()})")

    def window(self, substeps: int) -> dict:
        self.proc.stdin.write(f"{substeps}\n")
        self.proc.stdin.flush()
        return self._answer()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def live_pair(row: str, threads: int, substeps: int, rounds: int) -> dict:
    """T threads' rate over one thread's, per ABBA round of windows, two live processes taking turns."""
    one, many = Worker(row, 1), Worker(row, threads)
    try:
        ratios, cpu_one, cpu_many = [], [], []
        for _ in range(rounds):
            a1, b1, b2, a2 = one.window(substeps), many.window(substeps), many.window(substeps), one.window(substeps)
            # (window k of one side against window k of the other: the same simulated time, the same work)
            ratios.append((b1["rate"] + b2["rate"]) / (a1["rate"] + a2["rate"]))
            cpu_one += [a1["cpu_wall"], a2["cpu_wall"]]
            cpu_many += [b1["cpu_wall"], b2["cpu_wall"]]
    finally:
        one.close()
        many.close()
    return {"row": row, "threads": threads, "particles": one.info["particles"], "schedules":
            [one.info["schedule"], many.info["schedule"]], "speedup": statistics.median(ratios),
            "range": [min(ratios), max(ratios)], "ratios": ratios, "cpu_wall_one": statistics.median(cpu_one),
            "cpu_wall_many": statistics.median(cpu_many)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=["water", "mixed", "3d", "scale-1", "cube"],
                    choices=list(throughput.ROWS))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--substeps", type=int, default=400, help="substeps per window (divided by quality^2)")
    ap.add_argument("--rounds", type=int, default=8, help="ABBA rounds per row")
    ap.add_argument("--serve", metavar="ROW", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve(args.serve, args.threads)
        return 0
    load = list(os.getloadavg())
    print(f"{'row':<9} {'T / 1':>6} {'range':>13} {'cpu/wall 1, T':>14}")
    results = []
    for row in args.rows:
        n = max(20, args.substeps // throughput.ROWS[row].get("quality", 1) ** 2)
        res = live_pair(row, args.threads, n, args.rounds)
        results.append(res)
        print(f"{row:<9} {res['speedup']:>6.2f} {res['range'][0]:>6.2f}-{res['range'][1]:<6.2f} "
              f"{res['cpu_wall_one']:>6.2f}, {res['cpu_wall_many']:.2f}", flush=True)
    print(json.dumps({"threads": args.threads, "load_before": load, "load_after": list(os.getloadavg()),
                      "rows": results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
