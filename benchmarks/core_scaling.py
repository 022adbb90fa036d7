"""How many cores the machine itself gives at this moment: a control for thread-scaling measurements.

n processes that share nothing (elementwise NumPy on an array in L1 each, no synchronisation), each bound to
a core of its own, run together; their summed rate over the rate of one of them alone (medians of a few short
windows, alone and together in turn) is what a perfectly parallel program could gain from n cores right now.
On a dedicated machine that is about n. On a shared virtual machine it need not be: the host may run the
guest's virtual CPUs on the two hyperthreads of one physical core, or give them out in turns, and the ratio
then moves from one minute to the next (on the 2-core machine of this project, 2026-12-23, eight readings a
few seconds apart: 1.81, 1.91, 2.04, 1.87, 1.92, 1.78, 1.54, 1.95). An engine's 2 / 1 thread speed-up
measured in such a minute says little about the engine; beside this control it says more.

`--memory KIB` measures a workload like the engine's instead: random gathers and scatters over a working set
of KIB KiB of float32 (with its index and scratch arrays about three times that), which one process
alone works through whole and n processes together share out, KIB / n each, as n threads share one
simulation's particles and grid. It scales as far as the cores' caches and the memory behind them let it,
which a shared core or a host's neighbours cut first.

    python benchmarks/core_scaling.py              # 2 cores, 5 times
    python benchmarks/core_scaling.py --cores 4 --times 3
    python benchmarks/core_scaling.py --memory 2048   # a 2 MiB working set: mpm3d's particles and grid
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import time


def _spin(seconds: float, cpu: int | None, out, kib: int = 0) -> None:
    """Elementwise NumPy on an array that stays in the core's L1 cache, for `seconds`: its rate (loops/s);
    with `kib`, random gathers and scatters over that many KiB of float32: elements a second."""
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
    import numpy as np

    if kib:
        m = max(1, kib * 1024 // 4)
        rng = np.random.default_rng(m)
        x = rng.random(m, dtype=np.float32)
        idx = rng.permutation(m).astype(np.intp)
        y = np.empty_like(x)
        n, t0 = 0, time.perf_counter()
        while True:
            np.take(x, idx, out=y)
            y *= np.float32(0.5)
            x[idx] = y
            n += m
            if time.perf_counter() - t0 >= seconds:
                break
        out.put(n / (time.perf_counter() - t0))
        return
    x = np.linspace(0.0, 1.0, 4096, dtype=np.float32)
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(50):
            np.tanh(x * np.float32(0.5) + np.float32(0.1), out=x)
        n += 50
        if time.perf_counter() - t0 >= seconds:
            break
    out.put(n / (time.perf_counter() - t0))


def _rates(cpus: list[int | None], seconds: float, kib: int = 0) -> list[float]:
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    out = ctx.Queue()
    procs = [ctx.Process(target=_spin, args=(seconds, cpu, out, kib)) for cpu in cpus]
    for p in procs:
        p.start()
    rates = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return rates


def core_scaling(n: int = 2, seconds: float = 0.2, rounds: int = 3, kib: int = 0) -> float | None:
    """The summed rate of n core-bound processes run together over one process's rate alone, each the
    median of `rounds` windows of `seconds`, alone and together in turn (the machine's own speed drifts
    within a second); None where fewer than n cores are allowed to this process. With `kib` the memory
    workload: one process alone over kib KiB, the n together over kib / n each."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(os.cpu_count() or 1))
    if n < 2 or len(cpus) < n:
        return None
    solo, together = [], []
    for _ in range(rounds):
        solo.append(_rates([cpus[0]], seconds, kib)[0])
        together.append(sum(_rates(cpus[:n], seconds, kib // n if kib else 0)))
    return statistics.median(together) / statistics.median(solo)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cores", type=int, default=2, help="processes run together, one per core (default 2)")
    ap.add_argument("--times", type=int, default=5, help="measurements, one second apart (default 5)")
    ap.add_argument("--seconds", type=float, default=0.2, help="seconds of each window (default 0.2)")
    ap.add_argument("--rounds", type=int, default=3, help="windows alone and together, in turn (default 3)")
    ap.add_argument("--memory", type=int, default=0, metavar="KIB",
                    help="random gathers and scatters over KIB KiB, shared out (default: L1 arithmetic)")
    args = ap.parse_args(argv)
    ratios = []
    for k in range(args.times):
        if k:
            time.sleep(1.0)
        r = core_scaling(args.cores, args.seconds, args.rounds, args.memory)
        if r is None:
            raise SystemExit(f"--cores {args.cores}: this process may run on {len(os.sched_getaffinity(0))} core(s)")
        ratios.append(r)
        print(f"{args.cores} processes on {args.cores} cores: {r:.2f}x one alone", flush=True)
    print(json.dumps({"cores": args.cores, "memory_kib": args.memory, "ratios": ratios}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
