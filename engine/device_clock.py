"""The host's time-stepping bookkeeping on the device, so one launch can run several substeps.

Between two substeps the host (engine.simulation) picks the next dt from the last substep's maxima
(`_next_dt`), adds to its count of cells travelled since the binning and asks whether a re-binning is due
(`_needs_rebin`), and records the substep (`_stepped`, `StepStats.add`). `build_clock`'s `step` does the
same on the device in f64, operation for operation, so a launch of several substeps (engine.substep's
`many`, on engine.owned_schedule's loop) takes the very dt, and so the very bits, that one launch per
substep took. Taichi compiles with fast math,
which may fuse a product into a following sum, reassociate products, or turn two divisions by one value
into a reciprocal and two products; the arithmetic here is laid out so none of that can change a bit: every
sum is of a quotient or of loaded values (never of a product), each division has a divisor of its own
(dx comes twice, from two slots), and the CFL numbers are kept as the largest c dt and |v| dt (the host
divides by dx once: division is monotone, so that is the largest quotient to the bit). Non-finite maxima
are tested on their bits (fast math may assume no NaN) and hand the next substep back to the host.

A launch stops before a substep whose re-binning is due (the host re-bins and launches again), after a
substep at the check cadence (the host runs the checks), at t_end, and after `most_substeps` substeps.
"""

import math

import numpy as np
import taichi as ti

# the clock: one f64 row; inputs the host sets once (constants) or per launch, then state in and out
K = dict.fromkeys(("t_end", "t_reach", "cfl_dx", "adv_dx", "gradv_limit", "max_dt", "fixed_dt", "dx_a", "dx_b",
                   "budget", "check_every", "max_substeps", "tiny", "floor",  # inputs
                   "dt", "c", "v",  # inputs: the first substep's plan (then each next one's)
                   "t", "step", "last_dt", "travel",  # state, in and out
                   "done", "dt_min", "dt_max", "cdt", "vdt"), 0)  # out: substeps run, dt range, max c dt, |v| dt
K = {name: i for i, name in enumerate(K)}
N_CLOCK = len(K)


def new_clock(time_cfg, dx: float, budget: int, gradv_limit: float, advective_limit: float) -> np.ndarray:
    """A clock row with the constants of one simulation set."""
    clock = np.zeros(N_CLOCK, np.float64)
    clock[K["cfl_dx"]] = time_cfg.cfl * dx
    clock[K["adv_dx"]] = advective_limit * dx
    clock[K["gradv_limit"]] = gradv_limit
    clock[K["max_dt"]] = time_cfg.max_dt
    clock[K["fixed_dt"]] = time_cfg.fixed_dt if time_cfg.fixed_dt is not None else -1.0
    clock[K["dx_a"]] = clock[K["dx_b"]] = dx
    clock[K["budget"]] = budget
    clock[K["check_every"]] = time_cfg.check_every
    clock[K["tiny"]], clock[K["floor"]] = 1e-9, 1e-30  # f64 constants (a literal in a kernel is an f32)
    return clock


def one_substep_clock() -> np.ndarray:
    """A clock that ends its launch after one substep (engine.solver's `substep` on the owned schedule)."""
    clock = np.zeros(N_CLOCK, np.float64)
    clock[K["check_every"]] = clock[K["max_substeps"]] = 1
    return clock


def reach(t_end: float) -> float:
    """The time from which t_end counts as reached (engine.simulation's `_reached`)."""
    return t_end - 1e-12 * max(1.0, t_end)


def most_substeps(n_particles: int, check_every: int) -> int:
    """Substeps one launch may run: the check cadence bounds them, and the schedule's cumulative counters
    (particles done, an i32) must not overflow."""
    return max(1, min(check_every, (2**31 - 1) // max(n_particles, 1) - 1, 4096))


def build_clock():
    """ti.funcs over a clock ndarray: (begin, step): begin(clock) before the first substep of a launch;
    step(clock, maxima) after each, with the substep's squared maxima (c^2, |v|^2, |grad v|^2): True when
    the launch goes on, the next dt then in clock['dt']."""

    @ti.func
    def finite(x):
        bits = ti.bit_cast(ti.cast(x, ti.f64), ti.i64)
        return ((bits >> 52) & 0x7FF) != 0x7FF  # the exponent bits: all ones for an Inf or a NaN

    @ti.func
    def begin(clock: ti.template()):
        clock[K["done"]] = 0.0
        clock[K["dt_min"]] = math.inf
        clock[K["dt_max"]] = 0.0
        clock[K["cdt"]] = 0.0
        clock[K["vdt"]] = 0.0

    @ti.func
    def record(clock: ti.template()):
        """engine.simulation's `_stepped` and StepStats.add of the substep just run."""
        dt, c, v = clock[K["dt"]], clock[K["c"]], clock[K["v"]]
        clock[K["last_dt"]] = dt
        clock[K["done"]] += 1.0
        if dt < clock[K["dt_min"]]:
            clock[K["dt_min"]] = dt
        if dt > clock[K["dt_max"]]:
            clock[K["dt_max"]] = dt
        cdt, vdt = c * dt, v * dt
        if cdt > clock[K["cdt"]]:
            clock[K["cdt"]] = cdt
        if vdt > clock[K["vdt"]]:
            clock[K["vdt"]] = vdt
        clock[K["t"]] += dt
        clock[K["step"]] += 1.0

    @ti.func
    def next_dt(clock: ti.template(), c2, v2, g2):
        """engine.simulation's `_next_dt` in f64, the same operations in the same order."""
        c = ti.sqrt(ti.select(0.0 > c2, 0.0, c2))
        v = ti.sqrt(ti.select(0.0 > v2, 0.0, v2))
        dt = clock[K["fixed_dt"]]
        if dt < 0.0:
            gradv = ti.sqrt(ti.select(0.0 > g2, 0.0, g2))
            dt = clock[K["max_dt"]]
            if c + v > 0.0:
                q = clock[K["cfl_dx"]] / (c + v)
                if q < dt:
                    dt = q
            if v > 0.0:
                q = clock[K["adv_dx"]] / v
                if q < dt:
                    dt = q
            if gradv > 0.0:
                q = clock[K["gradv_limit"]] / gradv
                if q < dt:
                    dt = q
        remaining = clock[K["t_end"]] - clock[K["t"]]
        floor = ti.select(clock[K["floor"]] > dt, clock[K["floor"]], dt)
        if dt >= remaining or remaining - dt < clock[K["tiny"]] * floor:
            dt = remaining
        return dt, c, v

    @ti.func
    def step(clock: ti.template(), c2_, v2_, g2_) -> ti.i32:
        record(clock)
        go = 1
        every = ti.cast(clock[K["check_every"]], ti.i64)
        if ti.cast(clock[K["step"]], ti.i64) % every == 0 or clock[K["done"]] >= clock[K["max_substeps"]]:
            go = 0
        if clock[K["t"]] >= clock[K["t_reach"]]:
            go = 0
        if not (finite(c2_) and finite(v2_) and finite(g2_)):
            go = 0
        if go:
            c2, v2, g2 = ti.cast(c2_, ti.f64), ti.cast(v2_, ti.f64), ti.cast(g2_, ti.f64)
            dt, c, v = next_dt(clock, c2, v2, g2)
            travel = clock[K["travel"]] + v * clock[K["last_dt"]] / clock[K["dx_a"]]
            if travel + 2.0 * v * dt / clock[K["dx_b"]] > clock[K["budget"]]:
                go = 0  # a re-binning is due first: the host does it (and this sum again)
            else:
                clock[K["travel"]] = travel
                clock[K["dt"]] = dt
                clock[K["c"]] = c
                clock[K["v"]] = v
        return go

    return begin, step
