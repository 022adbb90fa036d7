"""What one parallel loop costs on this machine beyond its work: Taichi's thread pool round trip.

Times a kernel of six loops over 6,400 items (an add each, about 3 us of work per loop) compiled parallel and
compiled serial (`ti.loop_config(serialize=True)`, what engine.runtime.serial_loops picks at one thread),
each thread count in its own process, best of 5 runs of 2,000 launches. The difference per loop is what the
pool's wake-up and wait cost: on the 2-core virtual machine this project is measured on, which halts an
idle vCPU at once, about 40-45 us per loop, against 3 us of work.

It also times the launch itself: a one-thread kernel of an int and a NumPy array argument (as the engine's
substep and frame kernels take), called through Taichi and through engine.launch.fast, which skips
Taichi's per-call Python argument handling (about 35 us against 2 us here).

    python benchmarks/loop_cost.py                 # 1 and 2 threads
    python benchmarks/loop_cost.py --threads 1 2 4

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="CPU thread counts (default 1 2)")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child)))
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
    print(json.dumps({"unit": "us", "loops": 6, "items": 6400, "rows": rows}))


if __name__ == "__main__":
    main()
