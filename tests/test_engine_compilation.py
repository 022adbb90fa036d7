"""Kernels are specialised to what a scene uses, and reused across parameter values.

Both facts are read from Taichi itself (its table of compiled kernel instances) and from a counter
bumped each time an SVD is traced into a kernel being compiled.
"""

import numpy as np
import taichi as ti

from engine import Domain, Elastic, ParticleSet, Simulation, Snow, Water, compiled_kernel_count, runtime
from engine.constitutive import SVD_TRACE_COUNT
from engine.materials.base import svd
from engine.materials.elastic import corotated_funcs


def lattice(n, lo=0.3, size=0.2):
    g = lo + (np.arange(n) + 0.5) / n * size
    X, Y = np.meshgrid(g, g, indexing="ij")
    return np.stack([X.ravel(), Y.ravel()], axis=1)


def run(material, n, n_grid):
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=n_grid),
                     [ParticleSet("body", lattice(n), material, volume=0.04)])
    for _ in sim.frames(duration=0.02, fps=100):
        pass
    return sim


def test_water_only_scene_compiles_no_svd():
    before_kernels, before_svd = compiled_kernel_count(), SVD_TRACE_COUNT["n"]
    run(Water(), n=13, n_grid=24)  # sizes unused elsewhere: a fresh solver is compiled
    assert compiled_kernel_count() > before_kernels  # kernels really were compiled ...
    assert SVD_TRACE_COUNT["n"] == before_svd  # ... and none of them contains an SVD
    run(Snow(E=1e4), n=13, n_grid=24)  # control: snow's return mapping needs one
    assert SVD_TRACE_COUNT["n"] > before_svd


def test_corotated_solid_compiles_no_svd():
    """A 2D fixed-corotated solid takes its rotation from a closed form, for any F, and its energy from
    two invariants: no SVD anywhere in its kernels (engine.materials.polar)."""
    before = SVD_TRACE_COUNT["n"]
    run(Elastic(E=1e4), n=13, n_grid=26)
    assert SVD_TRACE_COUNT["n"] == before


def test_3d_corotated_material_traces_no_svd():
    """In 3D the corotated rotation is Newton's polar iteration with the quaternion route for an inverted or
    collapsing F, and the energy's fallback a closed form: the material's stress update and energy, traced
    into a kernel, hold no SVD (the 3D substep compiled 2 s longer with Taichi's)."""
    runtime.init()
    f = corotated_funcs(3, False)
    F_in, tau_out = ti.Matrix.field(3, 3, float, 4), ti.Matrix.field(3, 3, float, 4)
    e_out = ti.field(float, 4)

    @ti.kernel
    def probe():
        for i in range(4):
            prm = ti.Vector([1.0, 1.0, 1000.0])
            C = ti.Matrix.zero(float, 3, 3)
            tau, F, J, aux, pw = f.update(F_in[i], 1.0, 0.0, C, prm, 1e-4)
            tau_out[i] = tau
            e_out[i] = f.energy(F_in[i], 1.0, 0.0, prm)

    before = SVD_TRACE_COUNT["n"]
    F_in.from_numpy(np.array([np.eye(3), -np.eye(3), 0.01 * np.eye(3), np.diag([2.0, 1.0, -0.5])], np.float32))
    probe()
    assert np.isfinite(tau_out.to_numpy()).all() and np.isfinite(e_out.to_numpy()).all()
    assert SVD_TRACE_COUNT["n"] == before

    @ti.kernel
    def control():  # the counter sees an SVD where one is traced
        for i in range(4):
            U, sig, V = svd(F_in[i])
            tau_out[i] = U @ V.transpose()

    control()
    assert SVD_TRACE_COUNT["n"] == before + 1


def test_second_scene_with_another_E_compiles_nothing_new():
    first = run(Elastic(E=1e4), n=11, n_grid=20)
    after_first = compiled_kernel_count()
    second = run(Elastic(E=1e6), n=11, n_grid=20)
    assert compiled_kernel_count() == after_first
    assert second.solver is first.solver  # the same fields and kernels, new values in the parameter field
    # and the new value really is in use: the stiffer body took more substeps
    assert second.step_count > 3 * first.step_count


def test_scene_without_plasticity_keeps_no_plastic_state():
    sim = run(Elastic(E=1e4), n=11, n_grid=20)
    assert sim.solver.Jp is None and sim.solver.plastic_work is None
    water = run(Water(), n=11, n_grid=20)
    assert water.solver.F is None  # water tracks J only
