"""Many simulations of one compiled structure stepped together: `Batch`.

    sims = [spec.build(attach=False) for spec in specs]      # Simulations without fields yet
    batch = Batch(sims)                                       # worlds of one batched solver
    for i, event in batch.frames(duration=1.0, fps=60):       # event: a Frame of sims[i], or the
        ...                                                   # SimulationDiverged that ended it

Each simulation is one world: its own particles, grid, parameter rows, walls, gravity and time step.
A world that diverges leaves the batch (its error is yielded once) and the others go on. After the
batch, every simulation's own methods (particles(), state(), diagnostics()) read its world.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from .errors import SimulationDiverged
from .simulation import Frame, Simulation
from .solver import get_solver


class Batch:
    """Worlds of one compiled structure and size bucket (Simulation.batch_key), stepped together."""

    def __init__(self, sims: Sequence[Simulation]):
        self.sims = list(sims)
        if not self.sims:
            raise ValueError("batch: needs at least one simulation")
        keys = {s.batch_key for s in self.sims}
        if len(keys) > 1:
            raise ValueError("batch: simulations of different structures or size buckets cannot share a batch "
                             "(group them by Simulation.batch_key)")
        if any(s.solver is not None for s in self.sims):
            raise ValueError("batch: build the simulations with attach=False")

    def frames(self, duration: float | Sequence[float], fps: float | Sequence[float], *,
               sync_every: int | Sequence[int] = 1) -> Iterator[tuple[int, Frame | SimulationDiverged]]:
        """(index of the simulation, its next Frame) for every frame of every world, frame 0 first; a world
        whose check fails yields (index, the SimulationDiverged) and leaves the batch."""
        n = len(self.sims)
        durations, rates, syncs = (_per_world(a, n) for a in (duration, fps, sync_every))
        for i, sim in enumerate(self.sims):  # one world after the other (the batched solver is not in yet)
            sim.attach(get_solver(sim.structure, sim.sizes), 0)
            try:
                for frame in sim.frames(durations[i], rates[i], sync_every=syncs[i]):
                    yield i, frame
            except SimulationDiverged as err:
                yield i, err


def _per_world(value, n: int) -> list:
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ValueError(f"batch: {len(value)} values for {n} worlds")
        return list(value)
    return [value] * n
