"""Many simulations of one compiled structure stepped together: `Batch`.

    sims = [spec.build(attach=False) for spec in specs]      # Simulations without fields yet
    batch = Batch(sims)                                       # worlds of one batched solver
    for i, event in batch.frames(duration=1.0, fps=60):       # event: a Frame of sims[i], or the
        ...                                                   # SimulationDiverged that ended it

Each simulation is one world (engine.worlds): its own particles, grid, parameter rows, walls, gravity and
time step. Every substep launch steps all worlds still short of their next frame, each by its own dt; a
world that has reached it waits (is not selected) until the others have, then one frame-end launch does
every world's checks and diagnostics. A world that diverges leaves the batch (its error is yielded once,
after its frames before it) and the others go on. Each world gives the bits it gives alone: its sums run
over its own particles in the same order, and nothing of another world enters them.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import replace

from .diagnostics import FRAME_BLOCK
from .errors import SimulationDiverged
from .simulation import Frame, Simulation, StepStats
from .solver import get_solver
from .worlds import WorldArgs


class Batch:
    """Worlds of one compiled structure and size bucket (Simulation.batch_key), stepped together."""

    def __init__(self, sims: Sequence[Simulation]):
        self.sims = list(sims)
        if not self.sims:
            raise ValueError("batch: needs at least one simulation")
        if len({s.batch_key for s in self.sims}) > 1:
            raise ValueError("batch: simulations of different structures or size buckets cannot share a batch "
                             "(group them by Simulation.batch_key)")
        if any(s.solver is not None for s in self.sims):
            raise ValueError("batch: build the simulations with attach=False")
        structure, sizes = self.sims[0].batch_key
        self.solver = get_solver(structure, replace(sizes, worlds=len(self.sims)))
        for i, sim in enumerate(self.sims):
            sim.attach(self.solver, i)
        self.io = WorldArgs(self.solver.worlds, None, self.sims[0]._maxima_dtype())
        for i, sim in enumerate(self.sims):
            self.io.set_j_range(i, sim.time_cfg.j_range)

    def frames(self, duration: float | Sequence[float], fps: float | Sequence[float], *,
               sync_every: int | Sequence[int] = 1) -> Iterator[tuple[int, Frame | SimulationDiverged]]:
        """(index of the simulation, its next Frame) for every frame of every world: frame 0 of each, then
        frame 1 of each, ...; a world whose check fails yields its frames before the failure, then (index,
        the SimulationDiverged), and leaves the batch. Frames come in bursts as from Simulation.frames: the
        particle fields are at a world's frame for the frames whose index is a multiple of its `sync_every`,
        its last, and the last of every burst (Frame.current)."""
        sims, n_w = self.sims, len(self.sims)
        durations, rates, syncs = (_per_world(a, n_w) for a in (duration, fps, sync_every))
        n = [int(round(d * f)) for d, f in zip(durations, rates, strict=True)]
        syncs = [max(1, int(k)) for k in syncs]
        pending: dict[int, list] = {i: [] for i in range(n_w)}
        live = list(range(n_w))
        for i, sim in enumerate(sims):
            yield i, Frame(0, sim.t, StepStats(), sim.diagnostics())
        for k in range(1, max(n) + 1):
            stepping = [i for i in live if k <= n[i]]
            if not stepping:
                break
            stats, diverged = self._advance(stepping, {i: k / rates[i] for i in stepping})
            for i, err in diverged.items():  # its frames before, as Simulation.frames drains them
                failed = False
                for event in self._drained(i, pending[i], None):
                    failed = isinstance(event[1], SimulationDiverged)
                    yield event
                if not failed:  # (a frame-end check that failed before it is the error it reports)
                    yield i, err
                live.remove(i)
            stepping = [i for i in stepping if i not in diverged]
            if not stepping:
                continue
            row = len(pending[stepping[0]])  # every world still stepping has drained at the same frames
            self.io.select(stepping, self.io.frame)
            for i in stepping:
                sims[i]._frame_args(self.io.frame, stats[i])
            self.solver.frame_end(row, self.io.frame)
            for i in stepping:
                pending[i].append((k, sims[i].t, sims[i].step_count, stats[i], sims[i]._injected))
            if any(len(pending[i]) == FRAME_BLOCK or k == n[i] or k % syncs[i] == 0 for i in stepping):
                rows = self.solver.frame.pull()
                for i in stepping:
                    for event in self._drained(i, pending[i], rows[i]):
                        yield event
                        if isinstance(event[1], SimulationDiverged):
                            live.remove(i)

    def _drained(self, i: int, pending: list, rows) -> Iterator[tuple[int, Frame | SimulationDiverged]]:
        try:
            for frame in self.sims[i]._drain(pending, rows):
                yield i, frame
        except SimulationDiverged as err:
            yield i, err

    def _advance(self, worlds: list[int], t_end: dict[int, float]) -> tuple[dict, dict]:
        """Step `worlds` until each reaches its t_end (s); returns each world's StepStats (the launches'
        wall time shared among the worlds they stepped) and the SimulationDiverged of the worlds that
        failed a check on the way (they stop there)."""
        sims, s, io = self.sims, self.solver, self.io
        stats = {i: StepStats() for i in worlds}
        diverged: dict[int, SimulationDiverged] = {}
        going = [i for i in worlds if not sims[i]._reached(t_end[i])]
        wall = {i: 0.0 for i in worlds}
        while going:
            t0 = time.perf_counter()
            plans = {i: sims[i]._plan_substep(t_end[i]) for i in going}
            rebin = [i for i in going if plans[i][3]]
            if rebin:
                io.select(rebin, io.rebin)
                s.rebin(io.rebin)
                for i in rebin:
                    sims[i]._binned()
            io.select(going, io.step)
            for i in going:
                io.step[i, 1] = plans[i][0]
            s.substep(io.step)
            compiled = not s.stepped  # a fresh solver's first substep compiled the kernel: not stepping time
            s.stepped = True
            due = [i for i in going if sims[i]._stepped(plans[i][0], plans[i][1], plans[i][2], io.step[i, 2:],
                                                         stats[i])]
            if due:
                io.select(due, io.check)
                s.run_checks(io.check)
                for i in due:
                    try:
                        sims[i]._check_row(io.check[i, 3:], stats[i])
                    except SimulationDiverged as err:
                        diverged[i] = err
            if not compiled:
                share = (time.perf_counter() - t0) / len(going)
                for i in going:
                    wall[i] += share
            going = [i for i in going if i not in diverged and not sims[i]._reached(t_end[i])]
        for i in worlds:
            stats[i].wall = wall[i]
        return stats, diverged


def _per_world(value, n: int) -> list:
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ValueError(f"batch: {len(value)} values for {n} worlds")
        return list(value)
    return [value] * n
