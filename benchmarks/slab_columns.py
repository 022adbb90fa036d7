"""3D's columns against slabs along one axis, in one process: what cutting the widest axes' slabs again
(engine.slabs) gives the second thread.

Each 3D row of `benchmarks/throughput.py` runs in one process at T threads; windows of substeps re-bin with
columns (`Scatter.cut` 1, the default) and with slabs along the widest axis only (0) in turn (ABBA, `--rounds`
times; the same compiled kernels and pinned threads: only the binning changes). Per mode: the rate and, on
the owned schedule, the share of the threads' time spent waiting (`OwnedSchedule.idle` over the poll rate,
as `benchmarks/thread_idle.py` counts it), and the P2G colours' part of it. The ratio is the median over
the rounds of columns' rate over slabs'.

    python benchmarks/slab_columns.py [--rows 3d cube] [--threads 2] [--substeps 300] [--rounds 8]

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

import throughput  # noqa: E402
from thread_idle import poll_rate  # noqa: E402

ROWS = ("3d", "cube")


def measure(row: str, threads: int, substeps: int, rounds: int) -> dict:
    import taichi as ti

    from engine.owned_schedule import IDLE

    sim, dt = throughput.engine_simulation(row, threads)
    sc = sim.solver.scatter
    owned = sc.owned
    rate_polls = poll_rate() if owned is not None else None
    p2g = [k for k, name in enumerate(IDLE) if name.startswith("p2g")]

    def window(cut: int) -> dict:
        sc.cut[None] = cut
        sim._rebin()
        if owned is not None:
            owned.idle.fill(0)
        ti.sync()
        n0, t0 = sim.step_count, time.perf_counter()
        sim.advance(sim.t + substeps * dt)
        ti.sync()
        wall, steps = time.perf_counter() - t0, sim.step_count - n0
        out = {"rate": sim.n_active * steps / wall}
        if owned is not None:
            polls = owned.idle.to_numpy()[:threads, :len(IDLE)].sum(axis=0)
            thread_s = threads * wall * rate_polls
            out.update(waiting=float(polls.sum() / thread_s), p2g_waiting=float(polls[p2g].sum() / thread_s))
        return out

    window(1)
    window(0)  # both binnings' first substeps
    runs = {0: [], 1: []}
    ratios = []
    for r in range(rounds):
        got = {0: [], 1: []}
        for cut in ((1, 0, 0, 1) if r % 2 == 0 else (0, 1, 1, 0)):
            got[cut].append(window(cut))
        ratios.append(sum(w["rate"] for w in got[1]) / sum(w["rate"] for w in got[0]))
        for cut in (0, 1):
            runs[cut] += got[cut]
    sc.cut[None] = 1

    def med(cut, key):
        vals = [w[key] for w in runs[cut] if key in w]
        return statistics.median(vals) if vals else None

    return {"row": row, "threads": threads, "particles": sim.n_active, "owned": owned is not None,
            "ratio": statistics.median(ratios), "ratios": ratios,
            "columns": {k: med(1, k) for k in ("rate", "waiting", "p2g_waiting")},
            "slabs": {k: med(0, k) for k in ("rate", "waiting", "p2g_waiting")}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=list(ROWS), choices=ROWS)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--substeps", type=int, default=300, help="substeps per window")
    ap.add_argument("--rounds", type=int, default=8, help="ABBA rounds of windows")
    ap.add_argument("--row", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.row:
        print(json.dumps(measure(args.row, args.threads, args.substeps, args.rounds)))
        return 0
    print(f"{'row':<6} {'threads':>7} {'columns':>10} {'slabs':>10} {'ratio':>6} {'range':>12}   "
          "waiting (P2G's colours): columns, slabs")
    results = []
    for row in args.rows:
        out = subprocess.run([sys.executable, __file__, "--row", row, "--threads", str(args.threads),
                              "--substeps", str(args.substeps), "--rounds", str(args.rounds)],
                             capture_output=True, text=True, check=True).stdout
        res = json.loads(out.strip().splitlines()[-1])
        results.append(res)
        c, s = res["columns"], res["slabs"]
        waits = (f"{100 * c['waiting']:.1f} % ({100 * c['p2g_waiting']:.1f}), "
                 f"{100 * s['waiting']:.1f} % ({100 * s['p2g_waiting']:.1f})" if res["owned"] else "-")
        print(f"{row:<6} {args.threads:>7} {c['rate']:>10.3e} {s['rate']:>10.3e} {res['ratio']:>6.3f} "
              f"{min(res['ratios']):>5.2f}-{max(res['ratios']):<5.2f}   {waits}", flush=True)
    print(json.dumps({"threads": args.threads, "rows": results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
