"""Where the second thread is lost: the owned schedule's waits, per phase, against the machine's own scaling.

Each row of `benchmarks/throughput.py` runs in its own process at T threads (pinned, the owned schedule:
engine.owned_schedule). Every wait of the schedule counts its polls in the thread's own slot
(`OwnedSchedule.idle`: for the other thread's P2G slabs of a colour, the grid update, the stress pass, G2P,
the stress pass's fold, the section between two substeps); a calibration kernel times the same poll. The
polls over the poll rate are the thread-time spent waiting, per substep and as a share of the T threads'
time. Beside it the row's speed-up over one thread (a process of its own, run in turn) and the machine's
own 2-process scaling at that moment (`benchmarks/core_scaling.py`): what the waits do not explain is lost
in the cores themselves (a shared physical core, memory traffic) rather than in the schedule.

`in process`: the same T-thread process then runs windows of substeps with the owned schedule's thread count
set to 1 and to T in turn (ABBA, `--rounds` times; the same compiled kernels, the same pinned threads, the
same particles and the same bits whichever thread count: only who does the work changes), and gives the
median over the rounds of T threads' rate over one thread's. Beside the processes' T / 1 (a fresh process
each, their placement and the host's phase drawn anew every run) it says what the second thread gains
within a minute of one process.

    python benchmarks/thread_idle.py [--rows water mixed 3d cube scale-1] [--threads 2] [--substeps 400]

The last line printed is one JSON object.
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput  # noqa: E402 - the rows' scenes
from core_scaling import core_scaling  # noqa: E402

CALIBRATION_POLLS = 20_000_000


def poll_rate() -> float:
    """Polls per second of one thread in the schedule's wait loop (an atomic read of a counter not yet
    reached), measured with two pool threads polling one counter, as the schedule's threads do. (A counter
    per task would not do: Taichi turns atomics on an element only its own task touches into plain loads,
    and LLVM then takes the load out of the loop.)"""
    import taichi as ti

    counter = ti.field(ti.i32, ())
    done = ti.field(ti.i64, 2)

    @ti.kernel
    def polls(n: ti.i64):
        ti.loop_config(block_dim=1)
        for q in range(2):
            k = ti.i64(0)
            while ti.atomic_add(counter[None], 0) < 1 and k < n:
                k += 1
            done[q] = k

    polls(10)
    t0 = time.perf_counter()
    polls(CALIBRATION_POLLS)
    return CALIBRATION_POLLS / (time.perf_counter() - t0)


def in_process(sim, owned, dt: float, threads: int, substeps: int, rounds: int) -> list[float]:
    """throughput.in_process's rounds (windows at 1, T, T and 1 owned-schedule threads), each window here the
    next `substeps` of the same run rather than a new one from the scene's start."""
    def window(t: int) -> dict:
        owned.n_threads[None] = t
        n0, t0 = sim.step_count, time.perf_counter()
        sim.advance(sim.t + substeps * dt)
        return {"rate": (sim.step_count - n0) / (time.perf_counter() - t0)}

    ratios = throughput.in_process(window, threads, rounds, budget=float("inf"))
    owned.n_threads[None] = threads
    return ratios


def measure(row: str, threads: int, substeps: int, rounds: int = 0) -> dict:
    from engine.owned_schedule import IDLE

    sim, dt = throughput.engine_simulation(row, threads)
    sim.advance(21 * dt)
    n0 = sim.step_count
    owned = sim.solver.scatter.owned if threads > 1 else None
    if threads > 1 and owned is None:
        raise SystemExit(f"{row}: not on the owned schedule (threads not pinned?)")
    if owned is not None:
        owned.idle.fill(0)
    t0 = time.perf_counter()
    sim.advance(sim.t + substeps * dt)
    wall = time.perf_counter() - t0
    steps = sim.step_count - n0
    res = {"row": row, "threads": threads, "particles": sim.n_active, "substeps": steps,
           "ms_per_substep": 1e3 * wall / steps}
    if owned is not None:
        rate = poll_rate()
        polls = owned.idle.to_numpy()[:threads, :len(IDLE)].sum(axis=0)
        waits = {name: 1e3 * p / rate / steps for name, p in zip(IDLE, polls.tolist(), strict=True)}
        res.update(poll_rate=rate, idle_ms_per_substep=waits,
                   idle_share=sum(waits.values()) / (threads * res["ms_per_substep"]))
        if rounds:
            res["in_process"] = in_process(sim, owned, dt, threads, substeps, rounds)
    return res


def run(row: str, threads: int, substeps: int, rounds: int = 0) -> dict:
    out = subprocess.run([sys.executable, __file__, "--row", row, "--threads", str(threads),
                          "--substeps", str(substeps), "--rounds", str(rounds)],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=["water", "mixed", "3d", "cube", "scale-1"],
                    choices=list(throughput.ROWS))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--substeps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=3, help="pairs of runs (one thread, T threads) per row")
    ap.add_argument("--rounds", type=int, default=4,
                    help="ABBA rounds of windows at 1 and T threads in each T-thread process (0: none)")
    ap.add_argument("--row", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.row:
        print(json.dumps(measure(args.row, args.threads, args.substeps, args.rounds)))
        return 0
    T = args.threads
    print(f"{'row':<9} {'ms/substep':>10} {'T / 1':>6} {'in process':>10} {'machine':>7} {'waiting':>8}   "
          "largest waits (thread-ms/substep)")
    results = []
    for row in args.rows:
        pairs, machine = [], []
        for _ in range(args.repeats):
            if (m := core_scaling(T)) is not None:
                machine.append(m)
            pairs.append((run(row, 1, args.substeps), run(row, T, args.substeps, args.rounds)))
        speedup = statistics.median(a["ms_per_substep"] / b["ms_per_substep"] for a, b in pairs)
        many = [b for _, b in pairs]
        share = statistics.median(b["idle_share"] for b in many)
        names = many[0]["idle_ms_per_substep"]
        waits = {k: statistics.median(b["idle_ms_per_substep"][k] for b in many) for k in names}
        top = sorted(waits.items(), key=lambda kv: -kv[1])[:3]
        inside = [r for b in many for r in b.get("in_process", [])]
        res = {"row": row, "threads": T, "speedup": speedup,
               "in_process": statistics.median(inside) if inside else None,
               "in_process_range": [min(inside), max(inside)] if inside else None,
               "machine": statistics.median(machine) if machine else None,
               "ms_per_substep": statistics.median(b["ms_per_substep"] for b in many), "idle_share": share,
               "idle_ms_per_substep": waits, "runs": pairs}
        results.append(res)
        print(f"{row:<9} {res['ms_per_substep']:>10.3f} {speedup:>6.2f} {res['in_process'] or 0:>10.2f} "
              f"{res['machine'] or 0:>7.2f} "
              f"{100 * share:>6.1f} %   " + ", ".join(f"{k} {v:.3f}" for k, v in top), flush=True)
    print(json.dumps({"threads": T, "rows": results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
