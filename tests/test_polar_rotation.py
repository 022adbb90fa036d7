"""The fixed-corotated rotation R = U V^T without an SVD (engine.materials.polar): the closed form in 2D and
Newton's polar iteration in 3D agree with the rotation-variant SVD's U V^T, computed in f64 by NumPy, to
f32 round-off over small strains, large stretches, near-collapse and inverted F (the quaternion route
for inverted and collapsing F included, and on its own for every case) and stay rotations for degenerate
ones;
and the corotated stress of a stiff body's tiny strain keeps its digits."""

from functools import cache

import numpy as np
import pytest
import taichi as ti

from engine import runtime
from engine.materials.polar import nearest_rotation3, rotation_funcs
from engine.materials.strain import strain_funcs


@cache
def _kernel(dim: int, n: int):
    rotation, s = rotation_funcs(dim), strain_funcs(dim)
    F_in, R_out, R_svd, tau, R_quat = (ti.Matrix.field(dim, dim, float, n) for _ in range(5))

    @ti.kernel
    def run(mu: float, lam: float):
        for i in range(n):
            R_out[i] = rotation(F_in[i])
            U, sig, V = ti.svd(F_in[i])
            R_svd[i] = U @ V.transpose()
            tau[i] = s.corotated_tau(mu, lam, F_in[i], R_out[i])
            if ti.static(dim == 3):
                R_quat[i] = nearest_rotation3(F_in[i])

    return run, F_in, R_out, R_svd, tau, R_quat


def evaluate(F: np.ndarray, mu: float = 1.0, lam: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R, Taichi's f32 SVD U V^T, corotated tau) at each F."""
    runtime.init()
    run, F_in, R_out, R_svd, tau, _ = _kernel(F.shape[1], len(F))
    F_in.from_numpy(F.astype(np.float32))
    run(mu, lam)
    return tuple(f.to_numpy().astype(np.float64) for f in (R_out, R_svd, tau))


def quaternion_route(F: np.ndarray) -> np.ndarray:
    """nearest_rotation3 at each 3x3 F (as f32), whatever Newton's iteration would have done."""
    runtime.init()
    run, F_in, _, _, _, R_quat = _kernel(3, len(F))
    F_in.from_numpy(F.astype(np.float32))
    run(1.0, 1.0)
    return R_quat.to_numpy().astype(np.float64)


def svd_rotation(F: np.ndarray) -> np.ndarray:
    """U V^T of the rotation-variant SVD (U, V proper rotations; the smallest singular value negative for an
    inverted F), in f64."""
    U, _, Vt = np.linalg.svd(F)
    for k in range(len(F)):
        if np.linalg.det(U[k]) < 0:
            U[k][:, -1] *= -1
        if np.linalg.det(Vt[k]) < 0:
            Vt[k][-1] *= -1
    return U @ Vt


def rotations(rng, dim: int, n: int) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(n, dim, dim)))
    Q[np.linalg.det(Q) < 0, :, 0] *= -1
    return Q


def deformations(rng, dim: int, n: int, lo: float, hi: float, flip: bool = False) -> np.ndarray:
    """U diag(sigma) V^T with sigma uniform in [lo, hi] (the last one negative with flip)."""
    sig = rng.uniform(lo, hi, (n, dim))
    if flip:
        sig[:, -1] *= -1
    return rotations(rng, dim, n) @ (sig[:, :, None] * rotations(rng, dim, n))


CASES = {  # singular value ranges
    "small strain": (0.99, 1.01, False),
    "moderate": (0.7, 1.4, False),
    "large stretch": (0.3, 4.0, False),
    "near collapse": (0.05, 0.2, False),
    "inverted": (0.5, 1.5, True),
}


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("case", sorted(CASES))
def test_rotation_is_the_svd_rotation(dim, case):
    lo, hi, flip = CASES[case]
    F = deformations(np.random.default_rng(3 + dim), dim, 512, lo, hi, flip)
    R, R_svd, _ = evaluate(F)
    ref = svd_rotation(F)
    err = np.abs(R - ref).max(axis=(1, 2))
    # a rotation is determined to the precision of F over the gap between singular values, here the smallest
    # sigma_i + sigma_j (signed: an inverted F near sigma_1 = -sigma_3 leaves it ill-determined)
    sig = np.linalg.svd(F, compute_uv=False)
    sig[:, -1] *= np.sign(np.linalg.det(F))
    gap = np.min([sig[:, i] + sig[:, j] for i in range(dim) for j in range(i + 1, dim)], axis=0)
    worst = (err * gap).argmax()
    assert (err * gap).max() < 2e-6, f"{case}: |R - U V^T| = {err[worst]:.3g} at gap {gap[worst]:.3g}, F = {F[worst]}"
    tol = 3e-5 if case not in ("near collapse", "inverted") else 5e-4
    assert err.max() < tol, f"{case}: worst |R - U V^T| = {err.max():.3g} at F = {F[err.argmax()]}"
    np.testing.assert_allclose(np.einsum("kij,kil->kjl", R, R), np.broadcast_to(np.eye(dim), R.shape),
                               atol=3e-5)
    assert (np.linalg.det(R) > 0).all()


def signed_gap(F: np.ndarray) -> np.ndarray:
    """The smallest sigma_i + sigma_j over the signed singular values: what determines the rotation."""
    sig = np.linalg.svd(F, compute_uv=False)
    sig[:, -1] *= np.sign(np.linalg.det(F))
    dim = F.shape[1]
    return np.min([sig[:, i] + sig[:, j] for i in range(dim) for j in range(i + 1, dim)], axis=0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_quaternion_route_is_the_svd_rotation_to_f32_round_off(case):
    """The route inverted and collapsing 3D F take (engine.materials.polar.nearest_rotation3), on every case:
    computed in f64 from the f32 F, it is U V^T of that F to the f32 rounding of the result (3e-8), gaps
    down to 1e-4 included (Taichi's f32 SVD: 5e-7 for these F, 1e-4 for the inverted ones)."""
    lo, hi, flip = CASES[case]
    F = deformations(np.random.default_rng(17), 3, 512, lo, hi, flip).astype(np.float32).astype(np.float64)
    if flip:  # the inverted set holds nearly ill-determined F
        assert signed_gap(F).min() < 1e-3
    R = quaternion_route(F)
    err = np.abs(R - svd_rotation(F)).max(axis=(1, 2))
    assert err.max() < 1e-7, f"{case}: worst |R - U V^T| = {err.max():.3g} at F = {F[err.argmax()]}"
    assert (np.linalg.det(R) > 0).all()


@pytest.mark.parametrize("dim", [2, 3])
def test_rotation_of_a_degenerate_f_is_still_the_nearest_rotation(dim):
    """F = 0, rank one, rank two and det F ~ 1e-9 (collapsed particles): R is a finite rotation, and one
    nearest F (tr(R^T F) as large as U V^T's), never NaN."""
    rng = np.random.default_rng(5)
    Fs = [np.zeros((dim, dim))]
    for rank in range(1, dim + 1):
        for _ in range(20):
            sig = np.zeros(dim)
            sig[:rank] = rng.uniform(0.3, 2.0, rank)
            if rank == dim:
                sig[-1] = 1e-9 * rng.choice([-1, 1])
            Fs.append(rotations(rng, dim, 1)[0] @ np.diag(sig) @ rotations(rng, dim, 1)[0])
    F = np.array(Fs)
    R, _, _ = evaluate(F)
    assert np.isfinite(R).all()
    np.testing.assert_allclose(np.einsum("kij,kil->kjl", R, R), np.broadcast_to(np.eye(dim), R.shape), atol=3e-6)
    assert (np.linalg.det(R) > 0).all()
    best = np.einsum("kij,kij->k", svd_rotation(F), F)
    assert (np.einsum("kij,kij->k", R, F) >= best - 1e-5).all()


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("strain", [1e-6, 1e-5, 1e-3])
def test_stiff_tiny_strain_stress_keeps_its_digits(dim, strain):
    """E = 1e10 Pa at strains down to 1e-6 (the stability study's stiffest point near rest), F in f32: the
    corotated stress (f32 throughout) is as close to the exact f64 stress as the one from Taichi's f32 SVD
    (its rotation, the stress then formed in f64), and at 1e-5 within 1 %."""
    rng = np.random.default_rng(11)
    E, nu = 1e10, 0.3
    mu, lam = E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))
    eps = rng.uniform(-strain, strain, (256, dim, dim))
    F = rotations(rng, dim, 256) @ (np.eye(dim) + 0.5 * (eps + eps.transpose(0, 2, 1)))
    F = F.astype(np.float32).astype(np.float64)  # the F the kernel sees
    _, R_svd, tau = evaluate(F, mu, lam)
    J = np.linalg.det(F)

    def stress(R):
        return 2 * mu * (F - R) @ F.transpose(0, 2, 1) + (lam * J * (J - 1))[:, None, None] * np.eye(dim)

    exact = stress(svd_rotation(F))
    scale = np.abs(exact).max(axis=(1, 2))
    new = np.median(np.abs(tau - exact).max(axis=(1, 2)) / scale)
    old = np.median(np.abs(stress(R_svd) - exact).max(axis=(1, 2)) / scale)
    assert new <= 1.25 * old, f"median relative error {new:.3g} against the SVD's {old:.3g}"
    if strain >= 1e-5:
        assert new < 0.01 * (1e-5 / strain)


@cache
def _strain_kernel(dim: int, n: int):
    """The corotated strain sum of dim (engine.materials.polar: 2D closed form, 3D from F^T F)."""
    from engine.materials.polar import corotated_strain2, corotated_strain3

    strain = corotated_strain2 if dim == 2 else corotated_strain3
    F_in, out = ti.Matrix.field(dim, dim, float, n), ti.field(float, n)

    @ti.kernel
    def run():
        for i in range(n):
            out[i] = strain(F_in[i])

    return run, F_in, out


def strain_sums(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the kernel's strain sum of each f32 F, NumPy's sum (sigma_i - 1)^2 over the signed singular values)."""
    runtime.init()
    run, F_in, out = _strain_kernel(F.shape[1], len(F))
    F_in.from_numpy(F.astype(np.float32))
    run()
    sig = np.linalg.svd(F, compute_uv=False)
    sig[:, -1] *= np.sign(np.linalg.det(F))  # the rotation variant: the smallest one negative when inverted
    return out.to_numpy().astype(np.float64), ((sig - 1.0) ** 2).sum(axis=1)


NEAR_IDENTITY = "near identity, strains 1e-6..1e-2"


@pytest.mark.parametrize("case", [*sorted(CASES), NEAR_IDENTITY])
def test_2d_corotated_strain_is_the_signed_singular_value_sum(case):
    """sum (sigma_i - 1)^2 over the signed singular values (the 2D energy's closed form, no R, no branch)
    against NumPy's f64 SVD of the same f32 F, inverted F included, to what an f32 F can hold: each entry of
    order one carries ~6e-8, so sigma - 1 is known to ~1e-7 absolute (the form |F|^2 - 2 tr(R^T F) + 2 would
    leave nothing but round-off below strains of 3e-4)."""
    rng = np.random.default_rng(7)
    if case == NEAR_IDENTITY:
        F = np.eye(2) + rng.uniform(-1, 1, (400, 2, 2)) * np.logspace(-6, -2, 400)[:, None, None]
    else:
        lo, hi, flip = CASES[case]
        F = deformations(rng, 2, 400, lo, hi, flip)
    got, want = strain_sums(F.astype(np.float32).astype(np.float64))  # the f32 F the kernel sees
    tol = 2e-6 * want + 1e-6 * np.sqrt(want) + 1e-13
    assert np.all(np.abs(got - want) <= tol), np.max(np.abs(got - want) / tol)


@pytest.mark.parametrize("case", ["inverted", "near collapse", "large stretch", "moderate"])
def test_3d_corotated_strain_without_newton_is_the_signed_singular_value_sum(case):
    """The frame pass's 3D energy where Newton's iteration does not take F (inverted, collapsing, not
    converged): sum (sigma_i - 1)^2 from the eigenvalues of F^T F in closed form, against NumPy's signed
    singular values, to 5e-5 relative (f32, strains of order one)."""
    lo, hi, flip = CASES[case]
    got, want = strain_sums(deformations(np.random.default_rng(9), 3, 512, lo, hi, flip).astype(np.float32)
                            .astype(np.float64))
    assert np.max(np.abs(got - want) / want) < 5e-5
