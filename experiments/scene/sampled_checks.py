"""The checks of a scene that need its placed shapes and sampled particles, run when it is prepared
(`experiments.scene.prepared`): every body lies inside the domain and has particles, velocity fields are
finite at the particles, a body started under its own weight (`hydrostatic`, `self_weight`) is stiff enough
to hold it; overlapping bodies and under one particle per cell only warn."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .checks import MIN_PPC, TOL, Problems, SceneWarning, box_text, vector_text


def check_placed(scene: Any, err: Problems) -> None:
    """Each placed body inside the domain [0, size]."""
    size = np.asarray(scene.domain.size)
    for name in scene.objects:
        lo, hi = scene.placed(name).bounds()
        if np.any(lo < -TOL) or np.any(hi > size + TOL):
            err(f"objects.{name}.position", f"object extends outside the domain {box_text(size)}: its bounding box "
                                            f"is {vector_text(lo)} .. {vector_text(hi)} m")


def check_particles(scene: Any, err: Problems) -> None:
    """Every body has particles, a finite velocity field at them and about one per cell or more (a warning)."""
    dim, dx = scene.dim, scene.dx
    for name, o in scene.objects.items():
        where, shape, x = f"objects.{name}", scene.placed(name), scene.positions(name)
        if len(x) == 0:
            err(f"{where}.sampling", f"object has no particles: the shape ({shape.measure:.3g} m^{dim}) is too "
                                     "small for the particle spacing; raise sampling.ppc or the grid resolution")
            continue
        if o.velocity_field is not None:
            for key, message in o.velocity_field.problems(dim, x):
                err(".".join(filter(None, (f"{where}.velocity_field", key))), message)
        check_initial_state(scene, name, x, err)
        per_cell = len(x) * dx**dim / shape.measure
        if per_cell < MIN_PPC:
            warnings.warn(f"{where}: only {per_cell:.2g} particles per cell ({len(x)} particles in "
                          f"{shape.measure / dx**dim:.3g} cells): fewer than about one particle per cell, "
                          "the body may break apart numerically", SceneWarning, stacklevel=4)


def warn_overlaps(scene: Any) -> None:
    names = list(scene.objects)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            sa, sb = scene.placed(a), scene.placed(b)
            (la, ha), (lb, hb) = sa.bounds(), sb.bounds()
            if np.any(ha < lb) or np.any(hb < la):
                continue
            inside = int(sb.contains(scene.positions(a)).sum())
            if inside:
                warnings.warn(f"objects {a!r} and {b!r} overlap: {inside} particles of {a!r} lie inside {b!r}",
                              SceneWarning, stacklevel=4)


def check_initial_state(scene: Any, name: str, x: np.ndarray, err: Problems) -> None:
    """The initial J (`hydrostatic`) or F (`self_weight`) of an object can be formed: its modulus holds its
    depth under its own weight."""
    from .build import initial_F, initial_J

    o = scene.objects[name]
    for key, make in (("hydrostatic", initial_J), ("self_weight", initial_F)):
        if getattr(o, key) not in (None, False):
            try:
                make(scene, name, x)
            except ValueError as e:
                err(f"objects.{name}.{key}", str(e))
