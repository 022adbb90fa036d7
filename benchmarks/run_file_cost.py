"""Cost of writing `run.nc`: time per frame and file size, for a synthetic run (no simulation).

    python benchmarks/run_file_cost.py [--particles 20000] [--frames 300] [--every 1] [--repeat 3]

A stand-in simulation hands RunWriter the same arrays a real one would (2D, one object, position and
velocity snapshots every `--every` frames), so only the storage layer is timed. To compare two versions
of experiments/storage.py run this file with PYTHONPATH pointing at each tree, alternating, in one
session; it prints wall and CPU time per frame and the file's size on disk (allocated blocks) and length.
"""

from __future__ import annotations

import argparse
import inspect
import os
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np


class FakeSim:
    def __init__(self, n: int, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.x = rng.uniform(0.2, 0.8, (n, 2))
        self.v = rng.normal(0, 1, (n, 2))
        self.domain = SimpleNamespace(dim=2, dx=1 / 128, size=(1.0, 1.0))
        self.numerics = SimpleNamespace(precision="f32")
        self.capacity, self.objects, self.emitters = n, [SimpleNamespace(color=0xFF8800)], []
        self.object_names, self.object_kinds = ["block"], ["elastic"]

    def static_particle_data(self):
        n = self.capacity
        return {"kind": np.ones(n, np.int32), "object": np.zeros(n, np.int32), "mass": np.full(n, 1e-3),
                "volume": np.full(n, 1e-6), "birth": np.zeros(n)}

    def particles(self, names):
        self.x += 1e-4 * self.v
        return {"x": self.x, "v": self.v}


def frame(i: int, sim: FakeSim):
    d = {k: float(i) for k in ("kinetic", "gravitational", "elastic", "plastic", "total", "mass", "max_speed")}
    d.update(momentum=np.ones(2), angular_momentum=1.0, object_com=sim.x.mean(0)[None],
             object_velocity=sim.v.mean(0)[None], object_bbox_min=sim.x.min(0)[None],
             object_bbox_max=sim.x.max(0)[None])
    stats = SimpleNamespace(substeps=10, dt_min=1e-4, dt_max=1e-4, cfl_wave=0.4, cfl_advective=0.1)
    return SimpleNamespace(index=i, time=i / 60, diagnostics=d, stats=stats)


def one(path: Path, n: int, frames: int, every: int) -> tuple[float, float]:
    from experiments.storage import RunWriter

    sim = FakeSim(n)
    kw = {}
    if "frames" in inspect.signature(RunWriter.__init__).parameters:
        kw = {"frames": frames + 1, "snapshots": len(range(0, frames + 1, every))}
    w0, c0 = time.perf_counter(), time.process_time()
    w = RunWriter(path, sim, record={"fields": ["position", "velocity"], "every": every}, **kw)
    for i in range(frames + 1):
        w.append(frame(i, sim), sim)
    w.finish("ok")
    return time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=int, default=20000)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        walls, cpus = [], []
        for r in range(a.repeat):
            p = Path(d) / f"run{r}.nc"
            wall, cpu = one(p, a.particles, a.frames, a.every)
            walls.append(wall)
            cpus.append(cpu)
        st = os.stat(p)
    import experiments.storage as s

    print(f"{Path(s.__file__).parent.parent}: {1e3 * min(walls) / (a.frames + 1):.3f} ms/frame wall "
          f"(best of {a.repeat}), cpu/wall {sum(cpus) / sum(walls):.2f}, file {st.st_size / 2**20:.2f} MiB long, "
          f"{st.st_blocks * 512 / 2**20:.2f} MiB on disk")


if __name__ == "__main__":
    main()
