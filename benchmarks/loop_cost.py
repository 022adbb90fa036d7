"""What one parallel loop costs on this machine beyond its work: Taichi's thread pool round trip.

Times a kernel of six loops over 6,400 items (an add each, about 3 us of work per loop) compiled parallel and
compiled serial (`ti.loop_config(serialize=True)`, what engine.runtime.serial_loops picks at one thread),
each thread count in its own process, best of 5 runs of 2,000 launches. The difference per loop is what the
pool's wake-up and wait cost: on the 2-core virtual machine this project is measured on, which halts an
idle vCPU at once, about 40-45 us per loop, against 3 us of work.

It also times the launch itself: a one-thread kernel of an int and a NumPy array argument (as the engine's
substep and frame kernels take), called through Taichi and through engine.launch.fast, which skips
Taichi's per-call Python argument handling (about 35 us against 2 us here).

With `--pool`, also a loop of 64 tasks of about 4 us each (a chain of sines per task) through the engine's
runtime (engine.runtime.init), with the pool's threads bound one per core (engine.cpu_pool) and not
(`MPM_PIN_THREADS=0`): how much of the second thread a short loop gets, and how often the second thread
joins a launch at all (tasks counted in the kernel: a task that starts while another runs).

    python benchmarks/loop_cost.py                 # 1 and 2 threads
    python benchmarks/loop_cost.py --threads 1 2 4
    python benchmarks/loop_cost.py --pool

The last line printed is one JSON object.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

N, LOOPS = 6400, 6


def child(threads: int) -> dict:
    """The timings in this process (one Taichi runtime per process)."""
    import time

    import taichi as ti

    ti.init(arch=ti.cpu, cpu_max_num_threads=threads, offline_cache=False, log_level=ti.ERROR)
    a = ti.field(float, N)

    def make(serialize):
        @ti.kernel
        def six():
            for _ in ti.static(range(LOOPS)):
                ti.loop_config(serialize=serialize)
                for i in range(N):
                    a[i] += 1.0
        return six

    def best(f, launches=2000, runs=5):
        f()
        ti.sync()
        b = 1e9
        for _ in range(runs):
            t = time.perf_counter()
            for _ in range(launches):
                f()
            ti.sync()
            b = min(b, (time.perf_counter() - t) / launches)
        return b * 1e6

    import numpy as np

    from engine.launch import fast

    @ti.kernel
    def one(r: ti.i32, io: ti.types.ndarray()):
        ti.loop_config(serialize=True)
        for i in range(1):
            a[r] += io[0]

    io = np.ones(4, np.float32)
    quick = fast(one)
    par, ser = best(make(False)), best(make(True))
    taichi_call, fast_call = best(lambda: one(1, io), 20000), best(lambda: quick(1, io), 20000)
    return {"threads": threads, "parallel_us": par, "serial_us": ser, "per_loop_us": (par - ser) / LOOPS,
            "launch_taichi_us": taichi_call, "launch_fast_us": fast_call}


def pool_child(threads: int) -> dict:
    """The 64-task loop through engine.runtime (pinned unless MPM_PIN_THREADS=0), in this process."""
    import time

    import taichi as ti

    from engine import runtime

    info = runtime.init(threads=threads, offline_cache=False)
    a = ti.field(ti.f32, 64 * 16)
    running, overlapped = ti.field(ti.i32, ()), ti.field(ti.i32, ())

    @ti.kernel
    def loop():
        overlapped[None] = 0
        ti.loop_config(block_dim=1)
        for i in range(64):
            if ti.atomic_add(running[None], 1) > 0:
                ti.atomic_add(overlapped[None], 1)
            x = ti.cast(i, ti.f32)
            for _ in range(200):
                x = ti.sin(x) + 0.5
            a[i * 16] = x
            ti.atomic_sub(running[None], 1)

    loop()
    ti.sync()
    joined, best = 0, 1e9
    for _ in range(20):
        loop()
        joined += overlapped[None] > 0
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(200):
            loop()
        ti.sync()
        best = min(best, (time.perf_counter() - t) / 200)
    return {"threads": threads, "pinned_cpus": info["pinned_cpus"], "loop_us": best * 1e6, "joined_of_20": joined}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="CPU thread counts (default 1 2)")
    ap.add_argument("--pool", action="store_true", help="also the 64-task loop, pool threads pinned and not")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--pool-child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child)))
        return
    if args.pool_child:
        print(json.dumps(pool_child(args.pool_child)))
        return
    rows = []
    for t in args.threads:
        out = subprocess.run([sys.executable, __file__, "--child", str(t)], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"{'threads':>7} {'6 loops parallel':>17} {'6 loops serial':>15} {'pool cost per loop':>19}")
    for r in rows:
        print(f"{r['threads']:>7} {r['parallel_us']:>14.1f} us {r['serial_us']:>12.1f} us {r['per_loop_us']:>16.1f} us")
    for r in rows:
        print(f"launch, {r['threads']} thread(s): through Taichi {r['launch_taichi_us']:.1f} us, engine.launch.fast "
              f"{r['launch_fast_us']:.1f} us")
    pool = []
    if args.pool:
        import os

        for t in args.threads:
            for pin in ("0", "1") if t > 1 else ("0",):
                out = subprocess.run([sys.executable, __file__, "--pool-child", str(t)], capture_output=True,
                                     text=True, check=True, env=dict(os.environ, MPM_PIN_THREADS=pin))
                pool.append(json.loads(out.stdout.strip().splitlines()[-1]))
        base = pool[0]["loop_us"]
        for r in pool:
            print(f"64 tasks of ~4 us, {r['threads']} thread(s), pinned to {r['pinned_cpus'] or 'no cores'}: "
                  f"{r['loop_us']:.0f} us a launch ({base / r['loop_us']:.2f}x one thread); a second thread "
                  f"joined {r['joined_of_20']} of 20 launches")
    print(json.dumps({"unit": "us", "loops": 6, "items": 6400, "rows": rows, "pool": pool}))


if __name__ == "__main__":
    main()
