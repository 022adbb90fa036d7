"""Scheduling: the cost estimate from a resolved scene, longest first, and a warm worker's own structure."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
from sweep_helpers import SCENE

from experiments.cost import compile_key, estimate
from experiments.executors import Job, longest_first, next_job
from experiments.scene import load_scene


def resolved(**sets):
    return load_scene(copy.deepcopy(SCENE), sets=sets).to_dict()


def test_substeps_follow_the_wave_speed_over_dx():
    adaptive = {"time.fixed_dt": None, "time.cfl": 0.4}
    soft, stiff = estimate(resolved(**adaptive)), estimate(resolved(**adaptive, **{"objects.block.material.E": 1e7}))
    c_soft, c_stiff = math.sqrt(1e3 * 1.346 / 1000), math.sqrt(1e7 * 1.346 / 1000)  # (lambda + 2 mu) / E at nu 0.3
    dx = 1.0 / 16
    assert stiff.substeps == pytest.approx(0.1 * (c_stiff + math.sqrt(2 * 9.81)) / (0.4 * dx), rel=0.01)
    assert stiff.substeps / soft.substeps > 0.9 * (c_stiff + 4.43) / (c_soft + 4.43)
    fine = estimate(resolved(**adaptive, **{"objects.block.material.E": 1e7, "domain.n_grid": 32}))
    assert fine.substeps == pytest.approx(2 * stiff.substeps, rel=1e-6)  # half the dx, twice the substeps


def test_fixed_dt_and_particle_count():
    est = estimate(resolved())  # fixed_dt 2e-3 for 0.1 s, 48 sampled particles
    assert est.substeps == pytest.approx(50) and est.particles == 48 and est.work == pytest.approx(2400)
    by_ppc = estimate(resolved(**{"objects.block.sampling.count": None, "objects.block.sampling.ppc": 4}))
    assert by_ppc.particles == pytest.approx(4 * 0.25 * 0.25 * 16**2)  # ppc x box area / dx^2


def test_compile_key_ignores_parameter_values_only():
    base = compile_key(resolved())
    assert compile_key(resolved(**{"objects.block.material.E": 5e5})) == base
    assert compile_key(resolved(**{"domain.n_grid": 32})) != base
    assert compile_key(resolved(**{"numerics.transfer": "pic"})) != base


def test_longest_first_and_a_workers_own_group():
    def job(key, cost, group):
        return Job(key=key, dir=Path(key), label=key, cost=cost, group=group)

    pending = longest_first([job("a", 1.0, "x"), job("b", 10.0, "y"), job("c", 6.0, "x"), job("d", 3.0, "x")])
    assert [j.key for j in pending] == ["b", "c", "d", "a"]
    assert next_job(pending, "x").key == "c"  # its own group, at least half as long as the longest (b)
    assert next_job(pending, "x").key == "b"  # d is under half of b: the longest goes first
    assert next_job(pending, None).key == "d"
