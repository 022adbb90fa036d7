"""The user-facing driver: particle sets in, frames of state and diagnostics out.

    sim = Simulation(Domain(dim=2, size=(1, 1), n_grid=64), [ParticleSet(...)])
    for frame in sim.frames(duration=1.0, fps=60):
        print(frame.time, frame.diagnostics["total"])
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from . import runtime
from .device_clock import K as CK
from .device_clock import most_substeps, new_clock, reach
from .errors import SimulationDiverged
from .materials import Kind
from .particles import Emitter, ParticleSet
from .readout import diagnostics_columns, diagnostics_row, particle_arrays, static_particle_data
from .settings import WALL_TYPES, Domain, Numerics, TimeStepping, Walls
from .solver import CI, FRAME_BLOCK, Sizes, Structure, bucketed, get_solver, slab_budget
from .state import restore_state, take_state
from .upload import upload
from .worlds import WorldArgs

MASS_MODELS = ("consistent", "legacy")
GRADV_LIMIT = 0.2  # dt <= 0.2 / |grad v| (Sun, Shinar, Schroeder 2020)
ADVECTIVE_LIMIT = 0.5  # dt <= 0.5 dx / |v|


@dataclass
class StepStats:
    """What the time stepper did over one advance: counts, dt range (s), CFL numbers."""

    substeps: int = 0
    dt_min: float = math.inf
    dt_max: float = 0.0
    cfl_wave: float = 0.0  # max (c dt / dx)
    cfl_advective: float = 0.0  # max (|v| dt / dx)
    wall: float = 0.0  # s of wall time spent stepping (substeps and their checks)

    def add(self, dt: float, c: float, v: float, dx: float) -> None:
        self.substeps += 1  # (comparisons rather than min and max: the same values, a third of the time)
        if dt < self.dt_min:
            self.dt_min = dt
        if dt > self.dt_max:
            self.dt_max = dt
        if (wave := c * dt / dx) > self.cfl_wave:
            self.cfl_wave = wave
        if (advective := v * dt / dx) > self.cfl_advective:
            self.cfl_advective = advective


class Frame:
    """One output frame: its index, time (s), the stepping since the last frame (`stats`), its diagnostics
    and whether the simulation's state (particles(), state()) is at this frame rather than a later one
    (`current`). A frame of `Simulation.frames` holds its block's diagnostics as columns (`columns`, row
    `row`: engine.readout.diagnostics_columns) and makes its `diagnostics` dict when it is first read."""

    __slots__ = ("index", "time", "stats", "current", "columns", "row", "_diagnostics")

    def __init__(self, index: int, time: float, stats: StepStats, diagnostics: dict | None = None,
                 current: bool = True, *, columns: dict[str, np.ndarray] | None = None, row: int = 0):
        self.index, self.time, self.stats, self.current = index, time, stats, current
        self.columns, self.row, self._diagnostics = columns, row, diagnostics

    @property
    def diagnostics(self) -> dict:
        """Energies (J), mass (kg), momenta, max speed, J range, per-object mass, centre of mass, velocity
        and bounding box (engine.readout.diagnostics_row)."""
        if self._diagnostics is None:
            self._diagnostics = diagnostics_row(self.columns, self.row) if self.columns is not None else {}
        return self._diagnostics

    def __repr__(self) -> str:
        return f"Frame(index={self.index}, time={self.time!r}, stats={self.stats!r}, current={self.current})"


class Simulation:
    """An MLS-MPM simulation of particle sets and emitters in a box with walls."""

    def __init__(self, domain: Domain, objects: Sequence[ParticleSet], *, emitters: Sequence[Emitter] = (),
                 walls: Walls | None = None, numerics: Numerics | None = None,
                 time: TimeStepping | None = None, gravity: Sequence[float] | None = None,
                 mass_model: str = "consistent", arch: str = "cpu", threads: int | None = None,
                 emitter_duration: float | None = None, attach: bool = True):
        self.domain, self.objects, self.emitters = domain, list(objects), list(emitters)
        self.walls = walls or Walls()
        self.numerics = numerics or Numerics()
        self.time_cfg = time or TimeStepping()
        dim = domain.dim
        self.gravity = np.asarray(gravity if gravity is not None else [0.0, -9.81, 0.0][:dim], dtype=float)
        if self.gravity.shape != (dim,):
            raise ValueError(f"gravity: needs {dim} components, got {self.gravity.tolist()}")
        if mass_model not in MASS_MODELS:
            raise ValueError(f"mass_model: must be one of {MASS_MODELS}, got {mass_model!r}")
        if not self.objects and not self.emitters:
            raise ValueError("objects: a simulation needs at least one object or emitter")
        for o in self.objects:
            if o.dim != dim:
                raise ValueError(f"{o.name}: positions are {o.dim}D in a {dim}D domain")
        self.mass_model = mass_model
        runtime.init(arch=arch, threads=threads, precision=self.numerics.precision)

        kinds = sorted({int(o.material.kind) for o in self.objects} | {int(e.material.kind) for e in self.emitters})
        self.structure = Structure(
            dim=dim, kernel=self.numerics.kernel, transfer=self.numerics.transfer, kinds=tuple(kinds),
            viscous=any(getattr(m.material, "viscosity", 0) > 0 for m in [*self.objects, *self.emitters]),
            emitters=bool(self.emitters), scatter=self._scatter(arch), wall_images=self._wall_images())
        n0 = sum(o.n for o in self.objects)
        self._emit_caps = [e.capacity or self._default_capacity(e, emitter_duration) for e in self.emitters]
        capacity = n0 + sum(self._emit_caps)
        grid = tuple(c + 2 * domain.padding + 2 for c in domain.cells)
        n_obj = len(self.objects) + len(self.emitters)
        self.grid_shape, self.n_objects = grid, n_obj
        self.sizes = Sizes(capacity=capacity, grid=grid, n_objects=n_obj)
        self.capacity, self.n_initial = capacity, n0
        # the substep loop's constants (Python work per substep is host time the cores wait through)
        self._dx = domain.dx
        self._colored = self.structure.scatter == "colored"
        self._slab_budget = slab_budget(dim, self.numerics.stencil)
        self.solver, self.world = None, 0
        if attach:  # attach=False: fields come later, from engine.batch.Batch (a world of a batched solver)
            self.attach(get_solver(self.structure, self.sizes), 0)

    @property
    def batch_key(self) -> tuple:
        """Simulations with equal keys can be worlds of one batched solver (same compiled structure and
        size bucket)."""
        return (self.structure, bucketed(self.sizes))

    def attach(self, solver, world: int) -> None:
        """Take world `world` of `solver` (its fields and kernels) and load the initial state into it."""
        self.solver, self.world = solver, world
        self._io = WorldArgs(solver.worlds, world, self._maxima_dtype(), self.time_cfg.j_range)
        self._maxima, self._n_active = upload(self)
        solver.find_box(self._io.step)  # the first substep's box (later ones come from each G2P)
        self.t, self.step_count = 0.0, 0
        self._emitted = [0] * len(self.emitters)
        self._stats = StepStats()
        self._injected = 0.0  # kinetic + potential energy brought in by emitters (J)
        self._last_dt = 0.0
        self._travel = 0.0  # cells the fastest particle may have moved since the last binning
        self._rebin()
        if solver.many is not None:
            self._clock = new_clock(self.time_cfg, self._dx, self._slab_budget, GRADV_LIMIT, ADVECTIVE_LIMIT)
            self._most_substeps = most_substeps(self.capacity, self.time_cfg.check_every)
        self.solver.run_checks(self._io.check)  # compiled now rather than while stepping
        first = self.diagnostics()
        self.initial_diagnostics = first
        self._energy_scale = (abs(first["kinetic"]) + abs(first["elastic"])
                              + first["mass"] * float(np.linalg.norm(self.gravity)) * max(self.domain.size))

    # ------------------------------------------------------------------ set-up
    def _wall_images(self) -> bool:
        """Whether sticky and slip walls act as mirror images (numerics.boundary 'image')."""
        if self.numerics.boundary != "image":
            return False
        codes, mus = self.walls.table(self.domain.dim)
        if any(c == WALL_TYPES["slip"] and mu > 0 for c, mu in zip(codes, mus, strict=True)):
            raise ValueError("boundary: 'image' walls have no friction; a slip wall with friction needs 'nodes'")
        return True

    def _scatter(self, arch: str) -> str:
        if self.numerics.scatter != "auto":
            return self.numerics.scatter
        return "colored" if arch == "cpu" else "atomic"

    def _default_capacity(self, e: Emitter, duration: float | None) -> int:
        stop = e.stop if math.isfinite(e.stop) else duration
        if stop is None:
            raise ValueError(f"{e.name}: an emitter without stop time needs emitter_duration or capacity")
        return int(math.ceil(e.rate * max(stop - e.start, 0.0))) + 16

    def _maxima_dtype(self) -> type:
        return np.float64 if self.numerics.precision == "f64" else np.float32

    def particle_volume(self, obj: ParticleSet) -> float:
        if self.mass_model == "legacy":
            return (0.5 * self.domain.dx) ** self.domain.dim
        return obj.volume / obj.n

    # ------------------------------------------------------------------ stepping
    @property
    def n_active(self) -> int:
        return self._n_active

    def _next_dt(self, t_end: float) -> tuple[float, float, float]:
        tc, dx = self.time_cfg, self._dx
        c2, v2, g2 = self._maxima.tolist()  # Python floats: NumPy scalars make each operation below slower
        c, v = math.sqrt(max(c2, 0.0)), math.sqrt(max(v2, 0.0))
        if tc.fixed_dt is not None:
            dt = tc.fixed_dt
        else:
            gradv = math.sqrt(max(g2, 0.0))
            dt = tc.max_dt
            if c + v > 0:
                dt = min(dt, tc.cfl * dx / (c + v))
            if v > 0:
                dt = min(dt, ADVECTIVE_LIMIT * dx / v)
            if gradv > 0:
                dt = min(dt, GRADV_LIMIT / gradv)
        remaining = t_end - self.t
        if dt >= remaining or remaining - dt < 1e-9 * max(dt, 1e-30):
            dt = remaining
        return dt, c, v

    def _emit(self, dt: float) -> None:
        s = self.solver
        for k, e in enumerate(self.emitters):
            t_now = min(self.t + dt, e.stop)
            if t_now <= e.start:
                continue
            due = min(int(e.rate * (t_now - e.start)), self._emit_caps[k])
            n_new = min(due - self._emitted[k], self.capacity - self.n_active)
            if n_new <= 0:
                continue
            pv = e.particle_volume if self.mass_model == "consistent" else (0.5 * self.domain.dx) ** self.domain.dim
            pm = pv * e.material.density
            s.emit(self.world, n_new, self.t, list(e.position), list(e.direction), e.width, e.speed, e.speed * dt,
                   len(self.objects) + k, int(e.material.kind), pv, pm)
            self._emitted[k] += n_new
            self._n_active += n_new
            pos = np.asarray(e.position)
            self._injected += n_new * pm * (0.5 * e.speed**2 - float(self.gravity @ pos))

    def _rebin(self) -> None:
        """Sort particles into slabs along the axis of largest extent for the lock-free scatter (on the
        device, `engine.scatter`)."""
        if self.structure.scatter == "colored":
            self.solver.rebin(self._io.rebin)
        self._binned()

    def _binned(self) -> None:
        """The host's record of a re-binning (engine.batch re-bins several worlds in one launch)."""
        self._travel = 0.0
        self._n_binned = self.n_active

    def _needs_rebin(self, v: float, dt: float) -> bool:
        """Whether to re-bin before this substep: before particles could have crossed into another slab's
        writing range."""
        if not self._colored:
            return False
        dx = self._dx
        self._travel += v * self._last_dt / dx
        unbinned = self._n_active - self._n_binned  # emitted since; the substep scatters them with atomics,
        # compiled only where a scene has emitters (engine.substep): without, every particle is binned first
        allowed = 0.1 * self._n_active if self.emitters else 0
        return self._travel + 2.0 * v * dt / dx > self._slab_budget or unbinned > allowed

    def _plan_substep(self, t_end: float) -> tuple[float, float, float, bool]:
        """(dt, wave speed, particle speed, whether to re-bin first) of the next substep towards t_end;
        emits the particles due in it."""
        dt, c, v = self._next_dt(t_end)
        if self.emitters:
            self._emit(dt)
        return dt, c, v, self._needs_rebin(v, dt)

    def _stepped(self, dt: float, c: float, v: float, maxima: np.ndarray, stats: StepStats) -> bool:
        """The host's record of a substep of dt (the squared maxima it wrote); True when the checks are due."""
        self._maxima = maxima
        self._last_dt = dt
        stats.add(dt, c, v, self._dx)
        self.t += dt
        self.step_count += 1
        return self.step_count % self.time_cfg.check_every == 0

    def _many(self, t_end: float, dt: float, c: float, v: float, stats: StepStats) -> bool:
        """Substeps from this one (dt, c, v: the host's plan of it) until the device's clock stops them (a
        re-binning or a check due, t_end); the host's record of them, as `_stepped` made it of each; True
        when the checks are due."""
        clock = self._clock
        clock[CK["t_end"]], clock[CK["t_reach"]] = t_end, reach(t_end)
        clock[CK["dt"]], clock[CK["c"]], clock[CK["v"]] = dt, c, v
        clock[CK["t"]], clock[CK["step"]] = self.t, self.step_count
        clock[CK["last_dt"]], clock[CK["travel"]] = self._last_dt, self._travel
        # a fresh solver's first launch compiles the kernel: one substep, so no stepping is counted as compiling
        clock[CK["max_substeps"]] = self._most_substeps if self.solver.stepped else 1
        self.solver.many(self._io.step, clock)
        (self.t, step, self._last_dt, self._travel, done, dt_min, dt_max, cdt,
         vdt) = clock[CK["t"]:].tolist()
        self.step_count = int(step)
        self._maxima = self._io.step[self.world, 2:]
        stats.substeps += int(done)
        stats.dt_min = min(stats.dt_min, dt_min)
        stats.dt_max = max(stats.dt_max, dt_max)
        dx = self._dx
        if (wave := cdt / dx) > stats.cfl_wave:  # the largest c dt / dx: division is monotone
            stats.cfl_wave = wave
        if (advective := vdt / dx) > stats.cfl_advective:
            stats.cfl_advective = advective
        return self.step_count % self.time_cfg.check_every == 0

    def _reached(self, t_end: float) -> bool:
        return self.t >= reach(t_end)

    def advance(self, t_end: float, *, final_check: bool = True) -> StepStats:
        """Step until time t_end (s). Raises SimulationDiverged when a check fails (the checks of the last
        substep are left to the caller with `final_check=False`, as `frames` does on the device)."""
        s, io, w = self.solver, self._io.step, self.world
        stats = StepStats()
        t0 = time.perf_counter()
        while not self._reached(t_end):
            dt, c, v, rebin = self._plan_substep(t_end)
            if rebin:
                self._rebin()
            io[w, 1] = dt
            if s.many is not None:  # this substep and those after it on the device (engine.device_clock)
                check = self._many(t_end, dt, c, v, stats)
            else:
                s.substep(io)
                check = self._stepped(dt, c, v, io[w, 2:], stats)
            if not s.stepped:  # a fresh solver's first substep compiled the kernel: not stepping time
                s.stepped, t0 = True, time.perf_counter()
            if check:
                self._check(stats)
        stats.wall = time.perf_counter() - t0
        if final_check:
            self._check(stats)
        return stats

    def frames(self, duration: float, fps: float, *, sync_every: int = 1, start: int = 0) -> Iterator[Frame]:
        """Yield frame 0 (the initial state) and one frame every 1/fps s up to `duration`.

        The checks and diagnostics of each frame run in one kernel into a device-side buffer that is pulled
        once per block of frames, so frames come in bursts: while a frame is handled the particle fields
        (`particles()`) are at that frame only for the frames whose index is a multiple of `sync_every` and
        the last one (sync_every=1: every frame). A failed check is raised after the frames before it, with
        the time, step and particle of the frame where it failed. With `start` > 0 (after `restore` of the
        state at frame `start`) only the frames after it."""
        n = int(round(duration * fps))
        sync_every = max(1, int(sync_every))
        if start == 0:
            yield Frame(0, self.t, StepStats(), self.diagnostics())
        pending: list[tuple[int, float, int, StepStats, float]] = []
        for i in range(start + 1, n + 1):
            try:
                stats = self.advance(i / fps, final_check=False)
            except SimulationDiverged:
                yield from self._drain(pending)
                raise
            self._end_frame(len(pending), stats)
            pending.append((i, self.t, self.step_count, stats, self._injected))
            if len(pending) == FRAME_BLOCK or i == n or i % sync_every == 0:
                yield from self._drain(pending)

    # ------------------------------------------------------------------ checks
    def _cfl(self, stats: StepStats) -> dict:
        return {"cfl_wave": stats.cfl_wave, "cfl_advective": stats.cfl_advective}

    def _failure(self, ck: np.ndarray, stats: StepStats, worst) -> tuple[str, int, str] | None:
        """The first failed check of one check vector (and the host's CFL numbers): check, particle, detail.
        `worst()` gives the lowest-index fastest particle (only asked for when the CFL check fails)."""
        lo, hi = self.time_cfg.j_range
        if ck[CI["nan"]] > 0:
            return ("non_finite", int(ck[CI["nan_particle"]]),
                    f"{int(ck[CI['nan']])} particles with NaN/Inf in position, velocity, C or F")
        if ck[CI["j_particle"]] < 1e29:
            return ("j_range", int(ck[CI["j_particle"]]),
                    f"J = det F in [{ck[CI['min_J']]:.3g}, {ck[CI['max_J']]:.3g}], allowed [{lo}, {hi}]")
        if ck[CI["outside"]] > 0:
            return ("outside_domain", int(ck[CI["outside_particle"]]),
                    f"{int(ck[CI['outside']])} particles left the domain")
        if stats.cfl_advective > 1.0:
            return ("cfl", int(worst()), f"advective CFL {stats.cfl_advective:.3g} > 1: particles skip cells")
        return None

    def _worst_now(self) -> float:
        self.solver.worst_particle(self.world, self._maxima[1] * 0.999999)
        return self.solver.check[self.world, CI["worst"]]

    def _check(self, stats: StepStats) -> None:
        self.solver.run_checks(self._io.check)
        self._check_row(self._io.check[self.world, 3:], stats)

    def _check_row(self, ck: np.ndarray, stats: StepStats) -> None:
        """Raise SimulationDiverged when the check vector `ck` (run_checks' row of this world) failed."""
        fail = self._failure(ck, stats, self._worst_now)
        if fail:
            raise SimulationDiverged(check=fail[0], time=self.t, step=self.step_count, particle=fail[1],
                                     detail=fail[2], cfl=self._cfl(stats))

    def _energy_limit(self, injected: float) -> tuple[float, float]:
        """(total energy at the start plus what emitters brought in, allowed growth over it), J."""
        return (self.initial_diagnostics["total"] + injected,
                self.time_cfg.energy_growth * (self._energy_scale + injected))

    def _energy_growth(self, total: float, injected: float) -> tuple[float, float]:
        return total - self.initial_diagnostics["total"] - injected, self._energy_limit(injected)[1]

    def _frame_args(self, io: np.ndarray, stats: StepStats) -> None:
        """This world's row of frame_end's arguments (engine.diagnostics)."""
        base, limit = self._energy_limit(self._injected)
        row = io[self.world]  # element by element: a tuple into a slice costs ~1.5 us more, every frame
        row[3] = self._maxima[1] * 0.999999
        row[4] = base
        row[5] = 0.999 * limit
        row[6] = stats.cfl_advective > 1.0

    def _end_frame(self, row: int, stats: StepStats) -> None:
        self._frame_args(self._io.frame, stats)
        self.solver.frame_end(row, self._io.frame)

    def _drain(self, pending: list, rows: np.ndarray | None = None) -> Iterator[Frame]:
        """Pull the block of frame results (or take `rows`, this world's block already pulled) and yield
        its frames, raising at the first failed check."""
        if not pending:
            return
        if rows is None:
            rows = self.solver.frame.rows(self.world, 0, len(pending))
        n_out = self.solver.n_diag_out
        cols = self._columns(rows[:len(pending), :n_out])
        totals = cols["total"].tolist()
        block, pending[:] = list(pending), []
        ck = rows[:len(block), n_out:n_out + len(CI)]  # the frames whose particle checks all passed, at once
        passed = ((ck[:, CI["nan"]] <= 0) & (ck[:, CI["j_particle"]] >= 1e29) & (ck[:, CI["outside"]] <= 0)).tolist()
        for k, (index, t, step, stats, injected) in enumerate(block):
            row = rows[k]
            fail = None
            if not passed[k] or stats.cfl_advective > 1.0:  # (else _failure finds nothing)
                fail = self._failure(row[n_out:n_out + len(CI)], stats, lambda r=row: r[-1])
            if fail is None:
                growth, limit = self._energy_growth(totals[k], injected)
                if growth > limit:
                    fail = ("energy", int(row[-1]),
                            f"total energy rose by {growth:.4g} J over start plus inflow (limit {limit:.4g} J)")
            if fail:
                raise SimulationDiverged(check=fail[0], time=t, step=step, particle=fail[1], detail=fail[2],
                                         cfl=self._cfl(stats))
            yield Frame(index, t, stats, current=k == len(block) - 1, columns=cols, row=k)

    # ------------------------------------------------------------------ output (engine.readout)
    def diagnostics(self) -> dict:
        """Energies (J), mass (kg), momenta, max speed, and per-object centre of mass, velocity, bbox."""
        s = self.solver  # the frame-end kernel into its scratch row (its checks and worst particle unused)
        s.frame_end(FRAME_BLOCK, self._io.diagnostics)
        rows = s.frame.rows(self.world, FRAME_BLOCK, FRAME_BLOCK + 1)[:, :s.n_diag_out]
        return diagnostics_row(self._columns(rows), 0)

    def _columns(self, bufs: np.ndarray) -> dict[str, np.ndarray]:
        """The diagnostics of the rows of `bufs` (rows of the solver's diagnostics layout) as columns."""
        return diagnostics_columns(bufs, self.domain.dim, self.n_objects, self.solver.sz.n_objects)

    def particles(self, names: Sequence[str] = ("x", "v")) -> dict[str, np.ndarray]:
        """Particle arrays over the whole pool (capacity rows); rows of unborn particles are NaN.

        Names: x (m), v (m/s), C (1/s), F, J, the materials' hardening variables (Jp, ...), stress (von Mises
        Cauchy stress, Pa)."""
        return particle_arrays(self.solver, self.world, names, self.n_active, self.capacity)

    def static_particle_data(self) -> dict[str, np.ndarray]:
        """Per-particle material kind, object id, mass (kg), volume and birth time (s; NaN if unborn)."""
        return static_particle_data(self.solver, self.world, self.n_active, self.capacity)

    # ------------------------------------------------------------------ checkpoint state (engine.state)
    def state(self) -> dict[str, np.ndarray]:
        """The full solver state as numpy arrays and scalars (names prefixed `field.`, `host.`, `initial.`):
        restore(state()) on a Simulation built from the same scene continues bit for bit."""
        return take_state(self)

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Put back a `state()` taken from a Simulation of the same scene (same fields and sizes)."""
        restore_state(self, state)
        self.solver.find_box(self._io.step)
        self._stats = StepStats()


    @property
    def object_names(self) -> list[str]:
        return [o.name for o in self.objects] + [e.name for e in self.emitters]

    @property
    def object_kinds(self) -> list[str]:
        return [Kind(int(m.material.kind)).label for m in [*self.objects, *self.emitters]]
