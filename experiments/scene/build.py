"""From a prepared scene (`experiments.scene.prepared`: a spec with its shapes placed and its particles
sampled) to engine objects: initial velocities and J, particle sets, emitters, a Simulation."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from .emission import emitter_rates
from .initial_state import confined_column_F, hydrostatic_J, lattice_top, top_of
from .materials import make as make_material
from .names import SIDES
from .schema import color_int

__all__ = ["build_simulation", "emitter_rates", "initial_F", "initial_J", "initial_velocities", "make_emitter",
           "particle_sets"]


def initial_velocities(spec: Any, name: str, x: np.ndarray) -> np.ndarray:
    """Rigid motion (the centre-of-mass velocity plus the spin omega x (x - com)) plus the object's
    `velocity_field` at the particle positions, if it has one."""
    o = spec.objects[name]
    v = np.zeros_like(x) + np.asarray(o.velocity if o.velocity is not None else [0.0] * spec.dim, float)
    r = x - x.mean(axis=0)
    if spec.dim == 2:
        w = float(o.angular_velocity)
        v += w * np.stack([-r[:, 1], r[:, 0]], axis=1)
    else:
        v += np.cross(np.asarray(o.angular_velocity, float), r)
    if o.velocity_field is not None:
        v += o.velocity_field.velocities(x)
    return v


def free_top(spec: Any, name: str, x: np.ndarray) -> float:
    """Height (m, along -gravity) of an object's free top: its highest point, or for lattice particles the
    top of the highest row's cells."""
    shape, g = spec.placed(name), np.asarray(spec.gravity, float)
    if spec.objects[name].sampling.method == "lattice":
        return lattice_top(x, g, spec.spacing(name))
    return top_of(shape.to_world(shape.shape.hull_points()), g)


def initial_J(spec: Any, name: str, x: np.ndarray) -> np.ndarray | None:
    """The hydrostatic J of a water object marked `hydrostatic` (its free surface: `free_top`)."""
    o = spec.objects[name]
    if not o.hydrostatic:
        return None
    return hydrostatic_J(x, free_top(spec, name, x), np.asarray(spec.gravity, float), o.material.density,
                         o.material.bulk_modulus)


def initial_F(spec: Any, name: str, x: np.ndarray) -> np.ndarray | None:
    """The static F of an elastic object marked `self_weight: confined`: a laterally confined column at rest
    under its weight, its free top at `free_top` (experiments.scene.initial_state.confined_column_F)."""
    o = spec.objects[name]
    if o.self_weight is None:
        return None
    moduli = make_material(o.material).values()
    return confined_column_F(x, free_top(spec, name, x), np.asarray(spec.gravity, float), o.material.density,
                             moduli["lam"] + 2 * moduli["mu"])


def particle_sets(spec: Any) -> list:
    from engine import ParticleSet

    out = []
    for name, o in spec.objects.items():
        x = spec.positions(name)
        out.append(ParticleSet(name, x.copy(), make_material(o.material), volume=spec.placed(name).measure,
                               velocities=initial_velocities(spec, name, x), color=color_int(o.color),
                               J=initial_J(spec, name, x), F=initial_F(spec, name, x)))
    return out


def make_emitter(spec: Any, name: str):
    from engine import Emitter

    e = spec.emitters[name]
    pv, rate = emitter_rates(e, spec.dim, spec.dx)
    stop = min(e.stop if e.stop is not None else math.inf, spec.duration)
    if stop <= e.start:
        warnings.warn(f"emitters.{name}: starts at {e.start} s, after the run ends ({spec.duration} s); "
                      "it emits nothing", stacklevel=2)
        stop = e.start + 1e-6
    return Emitter(name, tuple(e.position), tuple(e.direction), e.width, e.speed, rate, make_material(e.material),
                   particle_volume=pv, start=e.start, stop=stop, color=color_int(e.color))


def build_simulation(spec: Any, *, arch: str = "cpu", threads: int | None = None, attach: bool = True):
    from engine import Domain, Numerics, Simulation, TimeStepping, Wall, Walls

    d, t, n = spec.domain, spec.time, spec.numerics
    sides = SIDES[: 2 * spec.dim]
    walls = Walls(**{s: Wall(spec.walls.side(s).type, spec.walls.side(s).friction) for s in sides})
    return Simulation(
        Domain(dim=d.dim, size=tuple(d.size), n_grid=d.n_grid, padding=d.padding),
        spec.sample(),
        emitters=[make_emitter(spec, name) for name in spec.emitters],
        walls=walls,
        numerics=Numerics(kernel=n.kernel, transfer=n.transfer, flip_ratio=n.flip_ratio, precision=n.precision,
                          boundary=n.boundary),
        time=TimeStepping(cfl=t.cfl, fixed_dt=t.fixed_dt, max_dt=t.max_dt, check_every=t.check_every),
        gravity=tuple(spec.gravity),
        mass_model=n.mass_model,
        arch=arch,
        threads=threads,
        emitter_duration=spec.duration,
        attach=attach,
    )
