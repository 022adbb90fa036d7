"""Whole-scene checks on the data alone (no shape is built, no particle sampled): dimensions agree,
names are unique, nozzles lie inside the domain. Impossible scenes raise one `ConfigErrors`; a jet much
denser or thinner than its material only warns. The checks that need placed shapes and sampled particles
are in `experiments.scene.sampled_checks`, run when a scene is prepared."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from experiments.errors import ConfigError, ConfigErrors

from .emission import emitter_rates, nozzle_area
from .names import NAME, SIDES

TOL = 1e-9


class SceneWarning(UserWarning):
    """A scene that loads but is probably not what was meant."""

MIN_PPC = 0.9  # warn below about one particle per cell


def box_text(size) -> str:
    return " x ".join(f"[0, {s:g}]" for s in size)


def vector_text(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in np.atleast_1d(v)) + "]"


class Problems(list):
    """ConfigErrors collected so far; call it to add one."""

    def __call__(self, where: str, message: str) -> None:
        self.append(ConfigError(message, where=where))


def check_scene(spec: Any) -> None:
    """Every data check of a validated `SceneSpec`; fills in resolved defaults (velocity, 3D rotations)."""
    err = errors = Problems()
    dim = spec.dim

    if len(spec.gravity) != dim:
        err("gravity", f"needs {dim} components, got {len(spec.gravity)}")
    if dim == 2:
        for side in ("back", "front"):
            if getattr(spec.walls, side) is not None:
                err(f"walls.{side}", "only exists in 3D (2D sides: left right bottom top)")
    if spec.numerics.boundary == "image":
        for side in SIDES[: 2 * dim]:
            if spec.walls.side(side).type == "slip" and spec.walls.side(side).friction > 0:
                err(f"walls.{side}.friction", "image walls have no friction: a slip wall with friction needs "
                                              "numerics.boundary 'nodes'")
    for name in spec.objects:
        if not _name_ok(name):
            err(f"objects.{name}", "object names may use only letters, digits, '_' and '-'")
        if name in spec.emitters:
            err(f"emitters.{name}", "an object of the same name exists; names must be unique")
    if not spec.objects and not spec.emitters:
        err("objects", "a scene needs at least one object or emitter")
    for name in spec.objects:
        _check_object(spec, name, err)
    for name in spec.emitters:
        _check_emitter(spec, name, err)
    if errors:
        raise ConfigErrors(errors)


def _name_ok(name: str) -> bool:
    return bool(NAME.match(name))


def _vec_ok(v, dim: int) -> bool:
    return isinstance(v, list) and len(v) == dim


def _check_object(spec: Any, name: str, err) -> None:
    o, dim, where = spec.objects[name], spec.dim, f"objects.{name}"
    before = len(err)
    if not _vec_ok(o.position, dim):
        err(f"{where}.position", f"needs {dim} coordinates, got {o.position}")
    if dim not in o.shape.dims:
        err(f"{where}.shape.type", f"shape {o.shape.type!r} is not available in {dim}D")
    elif o.shape.size_dims() not in (None, dim):
        err(f"{where}.shape.size", f"needs {dim} entries in {dim}D, got {o.shape.size_dims()}")
    if dim == 2 and isinstance(o.rotation, list):
        err(f"{where}.rotation", f"is one angle (degrees) in 2D, got {o.rotation}")
    if dim == 3 and not (_vec_ok(o.rotation, 3) or o.rotation == 0):
        err(f"{where}.rotation", f"needs [rx, ry, rz] degrees in 3D, got {o.rotation}")
    if o.velocity is not None and not _vec_ok(o.velocity, dim):
        err(f"{where}.velocity", f"needs {dim} components, got {o.velocity}")
    if dim == 2 and isinstance(o.angular_velocity, list):
        err(f"{where}.angular_velocity", f"is one rate (rad/s) in 2D, got {o.angular_velocity}")
    if dim == 3 and not (_vec_ok(o.angular_velocity, 3) or o.angular_velocity == 0):
        err(f"{where}.angular_velocity", f"needs a 3-vector (rad/s) in 3D, got {o.angular_velocity}")
    if len(err) > before:
        return
    if o.velocity is None:  # resolved, so that sweeps can address objects.<name>.velocity[i]
        o.velocity = [0.0] * dim
    if dim == 3 and not isinstance(o.rotation, list):
        o.rotation = [0.0, 0.0, 0.0]
    if dim == 3 and not isinstance(o.angular_velocity, list):
        o.angular_velocity = [0.0, 0.0, 0.0]


def _check_emitter(spec: Any, name: str, err) -> None:
    e, dim, where = spec.emitters[name], spec.dim, f"emitters.{name}"
    bad = False
    if not _vec_ok(e.position, dim):
        err(f"{where}.position", f"needs {dim} coordinates, got {e.position}")
        bad = True
    if not _vec_ok(e.direction, dim) or not np.any(np.asarray(e.direction) != 0):
        err(f"{where}.direction", f"needs {dim} components, not all zero, got {e.direction}")
        bad = True
    if bad:
        return
    p, d = np.asarray(e.position, float), np.asarray(e.direction, float)
    d = d / np.linalg.norm(d)
    size = np.asarray(spec.domain.size)
    across = _across(d) * 0.5 * e.width
    ends = np.vstack([p, p + across, p - across])
    if np.any(ends < -TOL) or np.any(ends > size + TOL):
        err(f"{where}.position", f"emitter outside the domain {box_text(size)}: its nozzle spans "
                                 f"{vector_text(ends.min(axis=0))} .. {vector_text(ends.max(axis=0))} m")
        return
    pv, rate = emitter_rates(e, dim, spec.dx)
    ratio = rate * pv / (e.speed * nozzle_area(e, dim))
    if not 0.5 <= ratio <= 2.0:
        warnings.warn(f"{where}: the jet carries {ratio:.2g} x the volume its nozzle passes at this speed "
                      "(rate x particle volume vs speed x width): it starts far from rest density",
                      SceneWarning, stacklevel=4)


def _across(d: np.ndarray) -> np.ndarray:
    """Unit vector(s) across the nozzle: the normal in 2D, two tangents stacked in 3D."""
    if len(d) == 2:
        return np.array([-d[1], d[0]])
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(d, helper)
    a /= np.linalg.norm(a)
    return np.vstack([a, np.cross(d, a)])
