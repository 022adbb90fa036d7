"""A simulation's checkpoint state: everything that changes while stepping, so that restoring it on a
Simulation built from the same scene continues bit for bit (particle fields, the scatter binning, the
host-side stepping state)."""

import numpy as np

from .materials import AUX_STATES

STATE_FIELDS = ("x", "v", "C", "F", "J", *AUX_STATES, "plastic_work", "mass", "vol", "obj", "kind", "birth",
                "pid", "order", "slab_start", "n_active", "n_binned")
PER_WORLD = ("slab_start", "n_active", "n_binned")  # one row per world; the rest: the world's pool slots
STATE_SCALARS = ("t", "step_count", "_injected", "_last_dt", "_travel", "_n_binned", "_n_active",
                 "_energy_scale")


def take_state(sim) -> dict[str, np.ndarray]:
    """The state as numpy arrays and scalars (names prefixed `field.`, `host.`, `initial.`)."""
    s = sim.solver
    out: dict[str, np.ndarray] = {}
    for name in STATE_FIELDS:
        f = getattr(s, name, None)
        if f is not None:
            out[f"field.{name}"] = _world_part(sim, name, f.to_numpy())
    for name in STATE_SCALARS:
        out[f"host.{name}"] = np.asarray(getattr(sim, name, 0))
    out["host._maxima"] = np.array(sim._maxima, dtype=np.float64)  # a copy: the substep rewrites its buffer
    out["host._emitted"] = np.asarray(sim._emitted, dtype=np.int64)
    for k, v in sim.initial_diagnostics.items():
        out[f"initial.{k}"] = np.asarray(v)
    return out


def restore_state(sim, state: dict[str, np.ndarray]) -> None:
    """Put back a `take_state` of a Simulation of the same scene (same fields and sizes)."""
    s = sim.solver
    for name in STATE_FIELDS:
        f = getattr(s, name, None)
        key = f"field.{name}"
        if f is None:
            continue
        whole = f.to_numpy()
        if key not in state or tuple(state[key].shape) != _world_part(sim, name, whole).shape:
            raise ValueError(f"checkpoint: field {name} missing or of another shape (not this scene?)")
        value = np.asarray(state[key])
        if name in PER_WORLD:
            whole[sim.world] = value
        else:
            lo = sim.world * s.stride
            whole[lo:lo + s.sz.capacity] = value + (lo if name == "order" else 0)
        f.from_numpy(whole)
    for name in STATE_SCALARS:
        setattr(sim, name, np.asarray(state[f"host.{name}"]).item())
    sim._maxima = np.asarray(state["host._maxima"], dtype=np.float64).copy()
    sim._emitted = [int(n) for n in np.asarray(state["host._emitted"]).reshape(-1)]
    sim.initial_diagnostics = {k.split(".", 1)[1]: (v.item() if v.ndim == 0 else v.copy())
                               for k, v in state.items() if k.startswith("initial.")}


def _world_part(sim, name: str, whole: np.ndarray) -> np.ndarray:
    """The simulation's own world of a field's array (its pool slots, as offsets within the world: the same
    shapes whatever the number of worlds, so a world's state restores into a simulation alone)."""
    if name in PER_WORLD:
        return np.asarray(whole[sim.world])
    lo = sim.world * sim.solver.stride
    part = whole[lo:lo + sim.solver.sz.capacity]
    return part - lo if name == "order" else part
