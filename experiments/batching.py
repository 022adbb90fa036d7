"""Which points of a sweep run together as one batch (`sweep run --batch N|auto`), decided in the supervisor.

    size = parse_batch("auto")                   # 1 (default: no batches), an int >= 1, or "auto"
    units = [Unit(p.key, est.work, est.particles, batch_group(p.scene)) for p ...]
    plan_batches(units, size, slots=2)           # [[key, key, key], [key], ...]: longest first

Points may share a batch when their scenes differ only in what a batched solver holds per world (material
parameters, initial velocities, walls' friction, gravity, time step settings, duration): `batch_group`
is a cheap key from the resolved scene, the compiled-structure key of experiments.cost (dimension, grid,
numerics, material kinds, emitters) plus the numerics block and a bucket of the estimated particle count.
The worker splits a batch again by the engine's exact `Simulation.batch_key`, so a point the cheap key
put in the wrong batch only runs in a smaller one.

`--batch auto` on the CPU: enough worlds that a batch holds about `AUTO_PARTICLES` particles (by the
estimate of experiments.cost), at most `AUTO_MAX`, and no more estimated work than the larger of one
point's and the sweep's share of one job slot (total / slots, `AUTO_SLACK` over), so that the slots finish
together: on the CPU the worlds of a
batch share its cores, so a batch costs about the sum of its worlds (docs/sweeps.md says why). On a GPU
(`--arch cuda` ...) the worlds of a batch run side by side in each launch, and a small scene fills a few
percent of the device: `--batch auto` there aims at `AUTO_PARTICLES_GPU` particles, at most `AUTO_MAX_GPU`
worlds, with no cap on work (a batch costs about its longest world). The GPU rule is not measured yet (no
GPU has been lent to this project; benchmarks/gpu_check.py times it where one is).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

from .cost import compile_key
from .errors import ConfigError

AUTO = "auto"
AUTO_PARTICLES = 50_000  # particles a batch aims at with --batch auto (CPU)
AUTO_MAX = 16  # worlds a batch holds at most with --batch auto
AUTO_SLACK = 1.1  # a batch's work may pass a slot's share by this factor
AUTO_PARTICLES_GPU = 2_000_000  # ... on a GPU (one launch holds millions of particles)
AUTO_MAX_GPU = 64
ARCHES = ("cpu", "cuda", "gpu", "vulkan", "metal")  # `sweep run --arch`
BUCKETS_PER_OCTAVE = 4  # particle-count buckets of the cheap key (the engine buckets sizes on 2^(1/4) too)


def parse_batch(value: str | int | None, where: str = "--batch") -> int | str:
    """`--batch`'s value: a whole number >= 1, or "auto"; one clear ConfigError otherwise."""
    if value is None:
        return 1
    text = str(value).strip()
    if text.lower() == AUTO:
        return AUTO
    try:
        n = int(text)
    except ValueError:
        raise ConfigError(f"must be a whole number >= 1 or 'auto', got {text!r}", where=where) from None
    if n < 1:
        raise ConfigError(f"must be >= 1 (points per batch) or 'auto', got {n}", where=where)
    return n


def batch_group(scene: dict, particles: float) -> str:
    """The cheap key of a point's resolved scene: points with equal keys may share a batch (see above)."""
    bucket = round(BUCKETS_PER_OCTAVE * math.log2(max(particles, 1.0)))
    return "|".join((compile_key(scene), json.dumps(scene.get("numerics") or {}, sort_keys=True), str(bucket)))


@dataclass(frozen=True)
class Unit:
    """A point to schedule: its key, estimated work (the longest first), particles and cheap batch key."""

    key: str
    cost: float
    particles: float
    group: str


def auto_size(particles: float, arch: str = "cpu") -> int:
    """`--batch auto`'s most points a batch of points of about `particles` particles each (before its cap
    on work)."""
    target, most = (AUTO_PARTICLES, AUTO_MAX) if arch == "cpu" else (AUTO_PARTICLES_GPU, AUTO_MAX_GPU)
    return max(1, min(most, math.floor(target / max(particles, 1.0))))


def plan_batches(units: Sequence[Unit], size: int | str, slots: int, arch: str = "cpu") -> list[list[str]]:
    """The keys of `units` in batches of up to `size` (or the auto size of their group) points of one
    cheap key, each batch the next longest points of its group; batches longest first (summed cost)."""
    if size == 1:
        return [[u.key] for u in sorted(units, key=lambda u: -u.cost)]
    groups: dict[str, list[Unit]] = {}
    for u in sorted(units, key=lambda u: -u.cost):
        groups.setdefault(u.group, []).append(u)
    work_cap = math.inf
    if size == AUTO and units and arch == "cpu":
        work_cap = AUTO_SLACK * max(max(u.cost for u in units), sum(u.cost for u in units) / max(1, slots))
    batches: list[list[Unit]] = []
    for members in groups.values():
        n = auto_size(max(u.particles for u in members), arch) if size == AUTO else int(size)
        batches += _chunks(members, n, work_cap)
    batches.sort(key=lambda b: -sum(u.cost for u in b))
    return [[u.key for u in b] for b in batches]


def _chunks(members: list[Unit], n: int, work_cap: float) -> list[list[Unit]]:
    """`members` in order, cut into runs of at most `n` points and `work_cap` summed cost (at least one point)."""
    out: list[list[Unit]] = []
    for u in members:
        if out and len(out[-1]) < n and sum(v.cost for v in out[-1]) + u.cost <= work_cap:
            out[-1].append(u)
        else:
            out.append([u])
    return out
