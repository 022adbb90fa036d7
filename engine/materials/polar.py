"""The rotation of the polar decomposition F = R S, without an SVD where it is not needed.

Fixed-corotated elasticity needs only R = U V^T of the rotation-variant SVD (U, V proper rotations, the
smallest singular value negative for an inverted F), not the singular values. That R is the rotation
nearest F, the one that maximises tr(R^T F) (orthogonal Procrustes over rotations), which gives it without
an SVD:
- in 2D, R is the rotation by the angle of (F00 + F11, F10 - F01), exactly, for any F (inverted included:
  tr(R^T F) is a cos t + b sin t there too);
- in 3D, Newton's iteration for the orthogonal polar factor (Higham 1986), X <- (X + X^-T) / 2 from X = F,
  converges quadratically to R (for F = R (I + e), the error e goes to about e^2 / 2 per step: three steps
  at 10 % strain, five or six for a threefold stretch). X^-T is the cofactor matrix over det X (three
  cross products), so a step costs about 60 flops against some 1,500 for Taichi's 3x3 SVD. The iteration
  stops after the step whose change |X_new - X|^2 is below change_tol() (the error left is about its
  square, under the working precision).
An inverted or nearly degenerate 3D F (det F <= MIN_DET) or one that has not converged after MAX_STEPS
falls back to Taichi's SVD (rotation variant), so the result is U V^T in every case. (A one-sided Jacobi
fallback was tried in its place: as exact, but slower to compile than Taichi's SVD, 0.52 s against 0.38 s
for a kernel of nothing else.) Taichi's 2D SVD is not used at all: for some inverted F it returned a U V^T
other than the rotation variant's (|R - U V^T| = 2), which the closed form gets right.
"""

import taichi as ti

from .base import svd

MIN_DET = 1e-3  # det F at or below this: the SVD (inversion, near collapse: Newton converges slowly there)
MAX_STEPS = 12  # a threefold stretch takes 6 steps; past this the SVD takes over


def change_tol() -> float:
    """|X_new - X|^2 below which the last step left an error under the working precision."""
    f64 = ti.lang.impl.get_runtime().default_fp == ti.f64
    return 1e-16 if f64 else 1e-10


@ti.func
def cofactor3(X):
    """The cofactor matrix of a 3x3 matrix (det X * X^-T): its columns are cross products of X's columns."""
    c0, c1, c2 = ti.Vector([X[0, 0], X[1, 0], X[2, 0]]), ti.Vector([X[0, 1], X[1, 1], X[2, 1]]), \
        ti.Vector([X[0, 2], X[1, 2], X[2, 2]])
    a, b, c = c1.cross(c2), c2.cross(c0), c0.cross(c1)
    return ti.Matrix([[a[0], b[0], c[0]], [a[1], b[1], c[1]], [a[2], b[2], c[2]]])


@ti.func
def newton_polar3(F, tol: ti.template()):
    """(R, converged) by Newton's iteration from X = F (det F > 0)."""
    X = F
    done = 0
    for _ in range(MAX_STEPS):
        cof = cofactor3(X)
        det = (X[0, 0] * cof[0, 0] + X[1, 0] * cof[1, 0] + X[2, 0] * cof[2, 0])
        Xn = 0.5 * (X + cof / det)
        change = (Xn - X).norm_sqr()
        X = Xn
        if change < tol:
            done = 1
            break
    return X, done


@ti.func
def rotation2(F):
    """The rotation nearest a 2x2 F, U V^T of its rotation-variant SVD (inverted F too): the angle of (a, b)
    below, which must not both be zero."""
    a, b = F[0, 0] + F[1, 1], F[1, 0] - F[0, 1]
    n = ti.sqrt(a * a + b * b)
    c, s = a / n, b / n
    return ti.Matrix([[c, -s], [s, c]])


@ti.func
def corotated_strain2(F):
    """sum_i (sigma_i - 1)^2 over the signed singular values of a 2x2 F (the smaller one negative where
    det F < 0, as the rotation-variant SVD has them): fixed corotation's |F - R|^2, for any F, without R.

    F is a similarity plus an anti-similarity: with p = |(F00 + F11, F10 - F01)| and q = |(F00 - F11,
    F10 + F01)|, sigma = (p + q) / 2 and (p - q) / 2, so the sum is ((p - 2)^2 + q^2) / 2. An f32 F of order
    one holds each entry to ~6e-8, so sigma - 1 is known to about 1e-7 whichever way it is computed (|F - R|
    as before, or p - 2 here); Taichi's fast math reassociates sums, so rearranging p - 2 gains nothing."""
    a, b = F[0, 0] + F[1, 1], F[1, 0] - F[0, 1]
    c, d = F[0, 0] - F[1, 1], F[1, 0] + F[0, 1]
    pm2 = ti.sqrt(a * a + b * b) - 2.0
    return 0.5 * (pm2 * pm2 + c * c + d * d)


@ti.func
def corotated_strain3(F):
    """sum_i (sigma_i - 1)^2 over the signed singular values of a 3x3 F (the smallest negative where
    det F < 0), from the eigenvalues of F^T F in closed form (Cardano's trigonometric form): no SVD. For the
    frame pass's energy of the particles Newton's iteration does not take (det F <= MIN_DET or not
    converged: large strains, where the form's f32 round-off, ~1e-7 of the largest eigenvalue, is far
    below the strain)."""
    A = F.transpose() @ F
    q = A.trace() / 3.0
    B = A - q * ti.Matrix.identity(float, 3)
    p = ti.sqrt(B.norm_sqr() / 6.0)
    lam = ti.Vector([q, q, q])
    if p > 1e-12 * ti.max(q, 1e-30):
        r = ti.max(-1.0, ti.min(1.0, (B / p).determinant() / 2.0))
        phi = ti.acos(r) / 3.0
        l1 = q + 2.0 * p * ti.cos(phi)
        l3 = q + 2.0 * p * ti.cos(phi + 2.0943951023931953)  # 2 pi / 3
        lam = ti.Vector([l1, 3.0 * q - l1 - l3, l3])
    sig = ti.sqrt(ti.max(lam, 0.0))
    if F.determinant() < 0:
        sig[2] = -sig[2]
    return ((sig - 1.0) ** 2).sum()


def rotation_funcs(dim: int):
    """`rotation(F)`: U V^T of F's rotation-variant SVD, by the cheapest exact route for F."""
    tol = change_tol()

    @ti.func
    def rotation(F):
        R = ti.Matrix.identity(float, dim)
        if ti.static(dim == 2):
            if F[0, 0] + F[1, 1] != 0 or F[1, 0] - F[0, 1] != 0:  # else every rotation is as near: I
                R = rotation2(F)
        else:
            ok = 0
            if F.determinant() > MIN_DET:
                R, ok = newton_polar3(F, tol)
            if not ok:
                U, sig, V = svd(F)
                R = U @ V.transpose()
        return R

    return rotation
