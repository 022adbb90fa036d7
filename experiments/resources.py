"""What a scene will cost, estimated before anything is allocated, and refusals of what cannot run.

    need = memory_need(spec)             # Need(particles, grid_nodes, bytes)
    check_memory(spec)                   # ConfigError naming the key, if more than the machine's memory
    check_substeps(spec, force=False)    # ConfigError past MAX_SUBSTEPS unless forced
    check_output_dir("results/x")        # ConfigError for --out: a file, not writable, a name too long

Particle counts come from each shape's measure and the sampling (ppc or count), plus each emitter's
rate times its emitting time; the grid from the cell counts with padding. Substeps from the fastest
initial wave speed: dt = cfl dx / (c + |v|) (fixed_dt when given).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ConfigError

PARTICLE_BYTES_PER_DIM2 = 48  # x, v, C, F (dim^2 each) in f32 and the per-particle scalars, per dim^2 ...
PARTICLE_BYTES = 64  # ... plus these fixed bytes (mass, volume, J, Jp, object, kind, birth, order)
NODE_BYTES_PER_DIM = 8  # grid velocity (and FLIP copy) per component, f32
NODE_BYTES = 8  # grid mass and slack
MEMORY_FRACTION = 0.8  # of the machine's memory one point may plan to use
MAX_SUBSTEPS = 2.0e7  # refused past this unless --force (hours on a CPU)


@dataclass(frozen=True)
class Need:
    particles: int
    grid_nodes: int
    bytes: int


def machine_memory() -> int:
    """Bytes of physical memory (the limit a run is compared against)."""
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def _particles(spec: Any) -> tuple[dict[str, float], dict[str, float]]:
    """Estimated particles per object and per emitter (`spec`: a prepared scene, whose shapes are placed)."""
    from .scene.emission import emitter_rates

    dim, dx = spec.dim, spec.dx
    objs = {}
    for name, o in spec.objects.items():
        if o.sampling.count is not None:
            objs[name] = float(o.sampling.count)
        else:
            objs[name] = spec.placed(name).measure / dx**dim * float(o.sampling.ppc)
    emits = {}
    for name, e in spec.emitters.items():
        _, rate = emitter_rates(e, dim, dx)
        stop = min(e.stop if e.stop is not None else math.inf, spec.duration)
        emits[name] = rate * max(stop - e.start, 0.0)
    return objs, emits


def memory_need(spec: Any) -> Need:
    dim = spec.dim
    objs, emits = _particles(spec)
    n = sum(objs.values()) + sum(emits.values())
    nodes = math.prod(int(round(s / spec.dx)) + 2 * spec.domain.padding + 2 for s in spec.domain.size)
    per_particle = PARTICLE_BYTES_PER_DIM2 * dim * dim + PARTICLE_BYTES
    per_node = NODE_BYTES_PER_DIM * dim + NODE_BYTES
    return Need(particles=int(n), grid_nodes=int(nodes), bytes=int(n * per_particle + nodes * per_node))


def check_memory(spec: Any, limit: int | None = None) -> None:
    """Refuse a scene whose particles and grid would not fit in the machine's memory, naming the cause."""
    limit = int(MEMORY_FRACTION * (limit or machine_memory()))
    need = memory_need(spec)
    if need.bytes <= limit:
        return
    objs, emits = _particles(spec)
    biggest = max([(n, f"objects.{k}.sampling") for k, n in objs.items()]
                  + [(n, f"emitters.{k}.rate") for k, n in emits.items()], default=(0, "objects"))
    grid_bytes = need.grid_nodes * (NODE_BYTES_PER_DIM * spec.dim + NODE_BYTES)
    where = "domain.n_grid" if grid_bytes > need.bytes / 2 else biggest[1]
    raise ConfigError(f"needs about {need.bytes / 2**30:.3g} GiB ({need.particles:.3g} particles, "
                      f"{need.grid_nodes:.3g} grid nodes), more than {limit / 2**30:.3g} GiB "
                      f"({MEMORY_FRACTION:.0%} of this machine's memory)", where=where)


def substeps_estimate(spec: Any) -> float:
    """Substeps the run will take (`experiments.cost.estimate` of the resolved scene: duration over the
    CFL step of the fastest wave plus the fastest initial, emitted or free-fall speed)."""
    from .cost import estimate

    return estimate(spec.to_dict()).substeps


def check_substeps(spec: Any, *, force: bool = False, limit: float = MAX_SUBSTEPS) -> None:
    """Refuse a run estimated at more than `limit` substeps (a stiffness that runs for ever) unless forced."""
    n = substeps_estimate(spec)
    if force or n <= limit:
        return
    stiff = max([*spec.objects.items(), *spec.emitters.items()], key=lambda kv: make_speed(kv[1]))
    kind = "objects" if stiff[0] in spec.objects else "emitters"
    where = "time.fixed_dt" if spec.time.fixed_dt is not None else f"{kind}.{stiff[0]}.material"
    raise ConfigError(f"would take about {n:.3g} substeps (more than {limit:.3g}: wave speed "
                      f"{make_speed(stiff[1]):.3g} m/s on cells of {spec.dx:.3g} m); lower the stiffness or "
                      "pass --force", where=where)


def make_speed(body: Any) -> float:
    from .scene.materials import make

    return make(body.material).p_wave_speed()


def check_output_dir(path: str | os.PathLike, where: str = "--out") -> None:
    """Refuse an output folder that cannot be made or written, before anything is written there."""
    p = Path(path)
    for part in p.parts:
        if len(os.fsencode(part)) > 255:
            raise ConfigError(f"the folder name {part[:40]}... is {len(os.fsencode(part))} bytes long; file names "
                              "have at most 255 (shorten the experiment name or give --out)", where=where)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{p} exists and is not a folder", where=where)
    base = p
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise ConfigError(f"{base} is a file, so {p} cannot be made", where=where)
    if not os.access(base, os.W_OK | os.X_OK) or _read_only(base):
        raise ConfigError(f"{base} is not writable", where=where)


def _read_only(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except OSError:
        return False
