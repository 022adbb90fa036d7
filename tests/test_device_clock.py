"""The device's time-stepping bookkeeping (engine.device_clock) against the host's own methods, case by
case: a launch of several substeps must take the dt, the re-binning decision and the step record that one
launch per substep took from engine.simulation, to the bit, whatever fast math does to the kernel's f64
arithmetic. Random maxima over many decades, zeros, fixed and adaptive dt, time steps clipped at t_end."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import taichi as ti

from engine import TimeStepping, runtime
from engine.device_clock import K, build_clock, new_clock, reach
from engine.launch import fast
from engine.simulation import ADVECTIVE_LIMIT, GRADV_LIMIT, Simulation, StepStats


@pytest.fixture(scope="module")
def clock_step():
    runtime.init()
    begin, step = build_clock()

    @ti.kernel
    def probe(clock: ti.types.ndarray(), maxima: ti.types.ndarray(), out: ti.types.ndarray()):
        ti.loop_config(serialize=True)
        for _ in range(1):
            begin(clock)
            out[0] = step(clock, maxima[0], maxima[1], maxima[2])

    return fast(probe)


def cases(rng, n):
    for i in range(n):
        fixed = rng.random() < 0.25
        cfg = TimeStepping(cfl=float(rng.uniform(0.1, 1.0)), max_dt=float(10 ** rng.uniform(-5, -2)),
                           fixed_dt=float(10 ** rng.uniform(-6, -3)) if fixed else None, check_every=10**6)
        dx = float(1.0 / rng.integers(8, 400))
        maxima = (10.0 ** rng.uniform(-8, 8, 3)).astype(np.float32)
        maxima[rng.random(3) < 0.15] = 0.0
        t = float(rng.uniform(0, 2))
        dt_prev = float(10 ** rng.uniform(-6, -2))
        ahead = float(10 ** rng.uniform(-9, -1)) if i % 3 else float(rng.uniform(0, 2e-3))
        yield cfg, dx, maxima, t, dt_prev, t + dt_prev + ahead, float(rng.uniform(0, 3))


def test_the_device_takes_the_hosts_dt_and_rebinning_decision_to_the_bit(clock_step):
    rng = np.random.default_rng(7)
    out = np.zeros(1, np.int32)
    went = rebins = fixed = 0
    for cfg, dx, maxima, t, dt_prev, t_end, travel in cases(rng, 3000):
        budget = 3
        clock = new_clock(cfg, dx, budget, GRADV_LIMIT, ADVECTIVE_LIMIT)
        clock[K["max_substeps"]] = 10**6
        clock[K["t_end"]], clock[K["t_reach"]] = t_end, reach(t_end)
        c_prev, v_prev = float(rng.uniform(0, 50)), float(rng.uniform(0, 5))
        clock[K["dt"]], clock[K["c"]], clock[K["v"]] = dt_prev, c_prev, v_prev
        clock[K["t"]], clock[K["step"]], clock[K["last_dt"]], clock[K["travel"]] = t, 5, 0.0, travel
        clock_step(clock, maxima, out)

        host = SimpleNamespace(time_cfg=cfg, _dx=dx, _maxima=maxima, t=t, _travel=travel, _last_dt=0.0,
                               _colored=True, _n_active=100, _n_binned=100, emitters=[], _slab_budget=budget)
        stats = StepStats()
        stats.add(dt_prev, c_prev, v_prev, dx)  # engine.simulation's _stepped of the substep just done
        host.t += dt_prev
        host._last_dt = dt_prev
        assert clock[K["t"]] == host.t and clock[K["step"]] == 6 and clock[K["last_dt"]] == dt_prev
        assert clock[K["cdt"]] / dx == stats.cfl_wave and clock[K["vdt"]] / dx == stats.cfl_advective
        assert clock[K["dt_min"]] == stats.dt_min == clock[K["dt_max"]] and clock[K["done"]] == 1
        if Simulation._reached(host, t_end):
            assert out[0] == 0
            continue
        dt, c, v = Simulation._next_dt(host, t_end)
        due = Simulation._needs_rebin(host, v, dt)
        assert out[0] == (0 if due else 1)
        if due:
            assert clock[K["travel"]] == travel  # left for the host, which adds the same again
            rebins += 1
        else:
            assert (clock[K["dt"]], clock[K["c"]], clock[K["v"]]) == (dt, c, v)
            assert clock[K["travel"]] == host._travel
            went += 1
            fixed += cfg.fixed_dt is not None
    assert went > 1000 and rebins > 100 and fixed > 200  # every branch taken many times


def test_non_finite_maxima_end_the_launch(clock_step):
    cfg = TimeStepping()
    out = np.zeros(1, np.int32)
    for bad in (math.nan, math.inf):
        clock = new_clock(cfg, 0.01, 3, GRADV_LIMIT, ADVECTIVE_LIMIT)
        clock[K["max_substeps"]] = 100
        clock[K["t_end"]], clock[K["t_reach"]] = 1.0, reach(1.0)
        clock[K["dt"]] = 1e-4
        clock_step(clock, np.array([1.0, bad, 0.0], np.float32), out)
        assert out[0] == 0  # the host plans the next substep (and its checks name the divergence)
        clock_step(clock, np.array([1.0, 1.0, 0.0], np.float32), out)
        assert out[0] == 1


def test_the_check_cadence_and_the_launch_length_end_a_launch(clock_step):
    out = np.zeros(1, np.int32)
    for every, most, step, stops in ((16, 100, 15, True), (16, 100, 14, False), (1000, 1, 3, True)):
        clock = new_clock(TimeStepping(check_every=every), 0.01, 3, GRADV_LIMIT, ADVECTIVE_LIMIT)
        clock[K["max_substeps"]] = most
        clock[K["t_end"]], clock[K["t_reach"]] = 1.0, reach(1.0)
        clock[K["dt"]], clock[K["step"]] = 1e-4, step
        clock_step(clock, np.array([1.0, 1.0, 0.0], np.float32), out)
        assert out[0] == (0 if stops else 1), (every, most, step)
