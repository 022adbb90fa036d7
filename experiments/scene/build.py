"""From a validated `SceneSpec` to engine objects: placed shapes, particle sets, emitters, a Simulation."""

from __future__ import annotations

import math
import warnings

import numpy as np

from .initial_state import hydrostatic_J, top_of
from .materials import make as make_material
from .sampling import sample, spacing_for
from .schema import SIDES, EmitterSpec, SceneSpec, color_int
from .shapes import Placed


def placed(spec: SceneSpec, name: str) -> Placed:
    """The object's shape moved to its position and rotated (cached on the spec)."""
    if name not in spec._placed:
        o = spec.objects[name]
        rot = o.rotation if spec.dim == 3 else float(o.rotation)
        spec._placed[name] = Placed(o.shape.make(), o.position, rot)
    return spec._placed[name]


def object_positions(spec: SceneSpec, name: str) -> np.ndarray:
    o, shape = spec.objects[name], placed(spec, name)
    s = spacing_for(shape.measure, spec.dim, dx=spec.dx, ppc=o.sampling.ppc, count=o.sampling.count)
    return sample(shape, s, o.sampling.method, o.sampling.seed)


def initial_velocities(spec: SceneSpec, name: str, x: np.ndarray) -> np.ndarray:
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


def initial_J(spec: SceneSpec, name: str, x: np.ndarray) -> np.ndarray | None:
    """The hydrostatic J of a water object marked `hydrostatic` (its highest point is the free surface)."""
    o = spec.objects[name]
    if not o.hydrostatic:
        return None
    shape, g = placed(spec, name), np.asarray(spec.gravity, float)
    top = top_of(shape.to_world(shape.shape.hull_points()), g)
    return hydrostatic_J(x, top, g, o.material.density, o.material.bulk_modulus)


def particle_sets(spec: SceneSpec) -> list:
    from engine import ParticleSet

    out = []
    for name, o in spec.objects.items():
        x = spec.positions(name)
        out.append(ParticleSet(name, x.copy(), make_material(o.material), volume=placed(spec, name).measure,
                               velocities=initial_velocities(spec, name, x), color=color_int(o.color),
                               J=initial_J(spec, name, x)))
    return out


def nozzle_area(e: EmitterSpec, dim: int) -> float:
    """Cross-section of the jet: the width in 2D (m), the disk area in 3D (m^2)."""
    return e.width if dim == 2 else math.pi * (0.5 * e.width) ** 2


def emitter_rates(e: EmitterSpec, dim: int, dx: float) -> tuple[float, float]:
    """(particle volume m^d, rate particles/s): volume dx^d / ppc; rate given, or flux / particle volume."""
    pv = dx**dim / e.ppc
    if e.rate is not None:
        return pv, e.rate
    flux = e.volume_flux if e.volume_flux is not None else e.speed * nozzle_area(e, dim)
    return pv, flux / pv


def make_emitter(spec: SceneSpec, name: str):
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


def build_simulation(spec: SceneSpec, *, arch: str = "cpu", threads: int | None = None):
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
    )
