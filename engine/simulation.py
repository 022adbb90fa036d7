"""The user-facing driver: particle sets in, frames of state and diagnostics out.

    sim = Simulation(Domain(dim=2, size=(1, 1), n_grid=64), [ParticleSet(...)])
    for frame in sim.frames(duration=1.0, fps=60):
        print(frame.time, frame.diagnostics["total"])
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import runtime
from .errors import SimulationDiverged
from .materials import AUX_STATES, Kind
from .particles import Emitter, ParticleSet
from .settings import WALL_TYPES, Domain, Numerics, TimeStepping, Walls
from .solver import CI, DI, FRAME_BLOCK, SLAB_WIDTH, Sizes, Structure, get_solver, slab_budget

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
        self.substeps += 1
        self.dt_min = min(self.dt_min, dt)
        self.dt_max = max(self.dt_max, dt)
        self.cfl_wave = max(self.cfl_wave, c * dt / dx)
        self.cfl_advective = max(self.cfl_advective, v * dt / dx)


@dataclass
class Frame:
    index: int
    time: float
    stats: StepStats
    diagnostics: dict = field(default_factory=dict)
    current: bool = True  # the simulation's state (particles(), state()) is at this frame, not a later one


class Simulation:
    """An MLS-MPM simulation of particle sets and emitters in a box with walls."""

    def __init__(self, domain: Domain, objects: Sequence[ParticleSet], *, emitters: Sequence[Emitter] = (),
                 walls: Walls | None = None, numerics: Numerics | None = None,
                 time: TimeStepping | None = None, gravity: Sequence[float] | None = None,
                 mass_model: str = "consistent", arch: str = "cpu", threads: int | None = None,
                 emitter_duration: float | None = None):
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
        self.solver = get_solver(self.structure, Sizes(capacity=capacity, grid=grid, n_objects=n_obj))
        self.capacity, self.n_initial = capacity, n0
        self._upload()
        self.t, self.step_count = 0.0, 0
        self._emitted = [0] * len(self.emitters)
        self._stats = StepStats()
        self._injected = 0.0  # kinetic + potential energy brought in by emitters (J)
        self._last_dt = 0.0
        self._travel = 0.0  # cells the fastest particle may have moved since the last binning
        self._rebin()
        self.solver.run_checks(*self.time_cfg.j_range)  # compiled now rather than while stepping
        first = self.diagnostics()
        self.initial_diagnostics = first
        self._energy_scale = (abs(first["kinetic"]) + abs(first["elastic"])
                              + first["mass"] * float(np.linalg.norm(self.gravity)) * max(domain.size))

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

    def particle_volume(self, obj: ParticleSet) -> float:
        if self.mass_model == "legacy":
            return (0.5 * self.domain.dx) ** self.domain.dim
        return obj.volume / obj.n

    def _upload(self) -> None:
        s, dim, dom = self.solver, self.domain.dim, self.domain
        fdt = np.float64 if self.numerics.precision == "f64" else np.float32
        n0 = self.n_initial
        xs = np.zeros((max(n0, 1), dim), fdt)
        vs = np.zeros_like(xs)
        ms = np.zeros(max(n0, 1), fdt)
        vols = np.zeros_like(ms)
        objs = np.zeros(max(n0, 1), np.int32)
        kinds = np.zeros_like(objs)
        js = np.ones_like(ms)
        i = 0
        params = np.zeros((s.sz.n_objects, s.obj_param.n), dtype=np.float64)
        for o_id, o in enumerate(self.objects):
            sl = slice(i, i + o.n)
            xs[sl], vs[sl] = o.positions, o.velocities
            pv = self.particle_volume(o)
            if o.J is not None:  # compressed start: reference volume = current share / J
                js[sl] = o.J
                pv = pv / o.J
            vols[sl], ms[sl] = pv, pv * o.material.density
            objs[sl], kinds[sl] = o_id, int(o.material.kind)
            row = o.material.row()  # each material's own columns; the rest of the table row unused
            params[o_id, :len(row)] = row
            i += o.n
        for k, e in enumerate(self.emitters):
            row = e.material.row()
            params[len(self.objects) + k, :len(row)] = row
        s.reset()
        s.obj_param.from_numpy(params.astype(fdt))
        s.load(xs, vs, ms, vols, objs, kinds, js, n0)
        s.grid_n[None] = list(self.grid_shape)
        s.n_obj[None] = self.n_objects
        codes, mus = self.walls.table(dim)
        s.wall_type.from_numpy(np.asarray(codes, np.int32))
        s.wall_mu.from_numpy(np.asarray(mus, fdt))
        s.gravity[None] = self.gravity.tolist()
        s.origin[None] = [-dom.padding * dom.dx] * dim
        s.upper[None] = list(dom.size)
        s.dx[None] = dom.dx
        s.pad[None] = dom.padding
        s.flip_ratio[None] = self.numerics.flip_ratio
        v2 = max([float(np.max(np.sum(o.velocities**2, axis=1))) for o in self.objects]
                 + [e.speed**2 for e in self.emitters])
        c0 = max(m.material.p_wave_speed() for m in [*self.objects, *self.emitters])
        # squared maxima of wave speed, particle speed and |grad v| from the last substep (host copy)
        self._maxima = np.array([c0**2, v2, 0.0])
        self._n_active = n0

    # ------------------------------------------------------------------ stepping
    @property
    def n_active(self) -> int:
        return self._n_active

    def _next_dt(self, t_end: float) -> tuple[float, float, float]:
        tc, dx = self.time_cfg, self.domain.dx
        c2, v2, g2 = self._maxima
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
            s.emit(n_new, self.t, list(e.position), list(e.direction), e.width, e.speed, e.speed * dt,
                   len(self.objects) + k, int(e.material.kind), pv, pm)
            self._emitted[k] += n_new
            self._n_active += n_new
            pos = np.asarray(e.position)
            self._injected += n_new * pm * (0.5 * e.speed**2 - float(self.gravity @ pos))

    def _rebin(self) -> None:
        """Sort particles into slabs along the axis of largest extent for the lock-free scatter."""
        s = self.solver
        self._travel = 0.0
        if self.structure.scatter != "colored":
            return
        n = self.n_active
        x = s.x.to_numpy()[:n].astype(np.float64)
        shift = 0.5 if self.numerics.kernel == "quadratic" else 1.0
        base = np.floor((x + self.domain.padding * self.domain.dx) / self.domain.dx - shift)
        hi = np.asarray(self.grid_shape) - self.numerics.stencil
        base = np.clip(np.nan_to_num(base, nan=0.0), 0, hi).astype(np.int64)
        axis = int(np.argmax(np.ptp(x, axis=0))) if n else 0
        slab = base[:, axis] // SLAB_WIDTH
        order = np.zeros(s.sz.capacity, np.int32)
        order[:n] = np.argsort(slab, kind="stable")
        start = np.zeros(s.n_slabs + 1, np.int32)
        start[1:] = np.cumsum(np.bincount(slab, minlength=s.n_slabs)[:s.n_slabs])
        s.order.from_numpy(order)
        s.slab_start.from_numpy(start)
        s.n_binned[None] = n
        self._n_binned = n

    def _maybe_rebin(self, v: float, dt: float) -> None:
        """Re-bin before particles could have crossed into another slab's writing range."""
        if self.structure.scatter != "colored":
            return
        dx = self.domain.dx
        self._travel += v * self._last_dt / dx
        unbinned = self._n_active - self._n_binned
        if self._travel + 2.0 * v * dt / dx > slab_budget(self.numerics.stencil) or unbinned > 0.1 * self.n_active:
            self._rebin()

    def advance(self, t_end: float, *, final_check: bool = True) -> StepStats:
        """Step until time t_end (s). Raises SimulationDiverged when a check fails (the checks of the last
        substep are left to the caller with `final_check=False`, as `frames` does on the device)."""
        s, tc, dx = self.solver, self.time_cfg, self.domain.dx
        stats = StepStats()
        t0 = time.perf_counter()
        while self.t < t_end - 1e-12 * max(1.0, t_end):
            dt, c, v = self._next_dt(t_end)
            if self.emitters:
                self._emit(dt)
            self._maybe_rebin(v, dt)
            self._maxima = s.substep(dt).to_numpy()
            if not s.stepped:  # a fresh solver's first substep compiled the kernel: not stepping time
                s.stepped, t0 = True, time.perf_counter()
            self._last_dt = dt
            stats.add(dt, c, v, dx)
            self.t += dt
            self.step_count += 1
            if self.step_count % tc.check_every == 0:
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
        self.solver.worst_particle(self._maxima[1] * 0.999999)
        return self.solver.check[CI["worst"]]

    def _check(self, stats: StepStats) -> None:
        lo, hi = self.time_cfg.j_range
        fail = self._failure(self.solver.run_checks(lo, hi).to_numpy(), stats, self._worst_now)
        if fail:
            raise SimulationDiverged(check=fail[0], time=self.t, step=self.step_count, particle=fail[1],
                                     detail=fail[2], cfl=self._cfl(stats))

    def _energy_limit(self, injected: float) -> tuple[float, float]:
        """(total energy at the start plus what emitters brought in, allowed growth over it), J."""
        return (self.initial_diagnostics["total"] + injected,
                self.time_cfg.energy_growth * (self._energy_scale + injected))

    def _energy_growth(self, total: float, injected: float) -> tuple[float, float]:
        return total - self.initial_diagnostics["total"] - injected, self._energy_limit(injected)[1]

    def _end_frame(self, row: int, stats: StepStats) -> None:
        lo, hi = self.time_cfg.j_range
        base, limit = self._energy_limit(self._injected)
        self.solver.frame_end(row, lo, hi, self._maxima[1] * 0.999999, base, 0.999 * limit,
                              int(stats.cfl_advective > 1.0))

    def _drain(self, pending: list) -> Iterator[Frame]:
        """Pull the block of frame results and yield its frames, raising at the first failed check."""
        if not pending:
            return
        rows = self.solver.frame_buf.to_numpy()
        n_out = self.solver.n_diag_out
        diags = self._unpack(rows[:len(pending), :n_out])
        block, pending[:] = list(pending), []
        for k, (index, t, step, stats, injected) in enumerate(block):
            row, diag = rows[k], diags[k]
            fail = self._failure(row[n_out:n_out + len(CI)], stats, lambda r=row: r[-1])
            if fail is None:
                growth, limit = self._energy_growth(diag["total"], injected)
                if growth > limit:
                    fail = ("energy", int(row[-1]),
                            f"total energy rose by {growth:.4g} J over start plus inflow (limit {limit:.4g} J)")
            if fail:
                raise SimulationDiverged(check=fail[0], time=t, step=step, particle=fail[1], detail=fail[2],
                                         cfl=self._cfl(stats))
            yield Frame(index, t, stats, diag, current=k == len(block) - 1)

    # ------------------------------------------------------------------ output
    def diagnostics(self) -> dict:
        """Energies (J), mass (kg), momenta, max speed, and per-object centre of mass, velocity, bbox."""
        s = self.solver  # the frame-end kernel into its scratch row (its checks and worst particle unused)
        s.frame_end(FRAME_BLOCK, -math.inf, math.inf, math.inf, 0.0, math.inf, 0)
        return self._unpack(s.frame_buf.to_numpy()[FRAME_BLOCK:, :s.n_diag_out])[0]

    def _unpack(self, bufs: np.ndarray) -> list[dict]:
        """One diagnostics dict per row of `bufs` (rows of the solver's diagnostics layout)."""
        s, dim, n_obj = self.solver, self.domain.dim, self.n_objects
        d = bufs[:, :len(DI)]
        per = bufs[:, len(DI):].reshape(len(bufs), s.sz.n_objects, 1 + 4 * dim)[:, :n_obj]
        om = per[:, :, 0]
        safe = np.where(om > 0, om, np.nan)[:, :, None]
        com, vel = per[:, :, 1:1 + dim] / safe, per[:, :, 1 + dim:1 + 2 * dim] / safe
        lo, hi = per[:, :, 1 + 2 * dim:1 + 3 * dim].copy(), per[:, :, 1 + 3 * dim:].copy()
        lo[om == 0] = np.nan
        hi[om == 0] = np.nan
        total = d[:, DI["kinetic"]] + d[:, DI["gravitational"]] + d[:, DI["elastic"]]
        scalars = {k: d[:, DI[k]].tolist() for k in ("kinetic", "gravitational", "elastic", "plastic", "mass",
                                                     "max_speed", "min_J", "max_J")}
        momentum = d[:, DI["px"]:DI["px"] + dim].copy()
        angular = d[:, DI["lz"]].copy() if dim == 2 else d[:, DI["lx"]:DI["lz"] + 1].copy()
        out = []
        for k in range(len(bufs)):
            row = {name: vals[k] for name, vals in scalars.items()}
            row.update(total=float(total[k]), momentum=momentum[k], angular_momentum=angular[k],
                       object_mass=om[k], object_com=com[k], object_velocity=vel[k], object_bbox_min=lo[k],
                       object_bbox_max=hi[k])
            out.append(row)
        return out

    def particles(self, names: Sequence[str] = ("x", "v")) -> dict[str, np.ndarray]:
        """Particle arrays over the whole pool (capacity rows); rows of unborn particles are NaN.

        Names: x (m), v (m/s), C (1/s), F, J, the materials' hardening variables (Jp, ...), stress (von Mises
        Cauchy stress, Pa)."""
        s, n = self.solver, self.n_active
        out = {}
        for name in names:
            if name == "stress":
                s.particle_stress()
                a = s.stress_out.to_numpy()[:self.capacity].astype(np.float64)
                a[n:] = np.nan
                out[name] = a
                continue
            if name not in ("x", "v", "F", "C", "J", *AUX_STATES):
                raise KeyError(name)
            f = getattr(s, name)
            if f is None:
                continue
            a = f.to_numpy()[:self.capacity].astype(np.float64)
            a[n:] = np.nan
            out[name] = a
        return out

    def static_particle_data(self) -> dict[str, np.ndarray]:
        """Per-particle material kind, object id, mass (kg), volume and birth time (s; NaN if unborn)."""
        s, n = self.solver, self.n_active
        cap = self.capacity
        birth = s.birth.to_numpy()[:cap].astype(np.float64)
        birth[n:] = np.nan
        mass = s.mass.to_numpy()[:cap].astype(np.float64)
        mass[n:] = np.nan
        return {"kind": s.kind.to_numpy()[:cap], "object": s.obj.to_numpy()[:cap], "mass": mass,
                "volume": s.vol.to_numpy()[:cap].astype(np.float64), "birth": birth}

    # ------------------------------------------------------------------ checkpoint state
    # Everything that changes while stepping, so that restore(state()) on a Simulation built from the same
    # scene continues bit for bit: particle fields, the scatter binning, the host-side stepping state.
    _STATE_FIELDS = ("x", "v", "C", "F", "J", *AUX_STATES, "plastic_work", "mass", "vol", "obj", "kind", "birth",
                     "order", "slab_start", "n_active", "n_binned")
    _STATE_SCALARS = ("t", "step_count", "_injected", "_last_dt", "_travel", "_n_binned", "_n_active",
                      "_energy_scale")

    def state(self) -> dict[str, np.ndarray]:
        """The full solver state as numpy arrays and scalars (names prefixed `field.`, `host.`, `initial.`)."""
        s = self.solver
        out: dict[str, np.ndarray] = {}
        for name in self._STATE_FIELDS:
            f = getattr(s, name, None)
            if f is not None:
                out[f"field.{name}"] = f.to_numpy()
        for name in self._STATE_SCALARS:
            out[f"host.{name}"] = np.asarray(getattr(self, name, 0))
        out["host._maxima"] = np.asarray(self._maxima, dtype=np.float64)
        out["host._emitted"] = np.asarray(self._emitted, dtype=np.int64)
        for k, v in self.initial_diagnostics.items():
            out[f"initial.{k}"] = np.asarray(v)
        return out

    def restore(self, state: dict[str, np.ndarray]) -> None:
        """Put back a `state()` taken from a Simulation of the same scene (same fields and sizes)."""
        s = self.solver
        for name in self._STATE_FIELDS:
            f = getattr(s, name, None)
            key = f"field.{name}"
            if f is None:
                continue
            if key not in state or tuple(state[key].shape) != tuple(f.to_numpy().shape):
                raise ValueError(f"checkpoint: field {name} missing or of another shape (not this scene?)")
            f.from_numpy(np.asarray(state[key]))
        for name in self._STATE_SCALARS:
            setattr(self, name, np.asarray(state[f"host.{name}"]).item())
        self._maxima = np.asarray(state["host._maxima"], dtype=np.float64).copy()
        self._emitted = [int(n) for n in np.asarray(state["host._emitted"]).reshape(-1)]
        self.initial_diagnostics = {k.split(".", 1)[1]: (v.item() if v.ndim == 0 else v.copy())
                                    for k, v in state.items() if k.startswith("initial.")}
        self._stats = StepStats()

    @property
    def object_names(self) -> list[str]:
        return [o.name for o in self.objects] + [e.name for e in self.emitters]

    @property
    def object_kinds(self) -> list[str]:
        return [Kind(int(m.material.kind)).label for m in [*self.objects, *self.emitters]]
