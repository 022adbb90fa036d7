"""The rotation of the polar decomposition F = R S, without an SVD.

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
takes the nearest rotation from the quaternion route of `nearest_rotation3` (for any F, in f64), so the
result is U V^T in every case, and no kernel holds an SVD for it: Taichi's 3x3 SVD, unrolled into the 3D
substep, made that kernel compile about 2 s longer (the cube's empty-cache start). (A one-sided Jacobi
SVD was tried first: as exact, but slower to compile than Taichi's.) Taichi's 2D SVD is not used at all:
for some inverted F it returned a U V^T other than the rotation variant's (|R - U V^T| = 2), which the
closed form gets right.
"""

import taichi as ti

MIN_DET = 1e-3  # det F at or below this: nearest_rotation3 (inversion, near collapse: Newton is slow there)
SQUARINGS = 32  # nearest_rotation3's most: M^(2^32) resolves gaps down to ~1e-8 of |F|
MAX_STEPS = 12  # a threefold stretch takes 6 steps; past this nearest_rotation3 takes over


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
def nearest_rotation3(F):
    """The rotation R maximising tr(R^T F), for any 3x3 F (inverted, collapsed and singular ones included):
    U V^T of F's rotation-variant SVD where that is unique, and otherwise one of the rotations as near.

    As a unit quaternion q, tr(R(q)^T F) = q^T K q with K the symmetric 4x4 matrix below (Horn 1987), so q
    is K's dominant eigenvector. K's eigenvalues lie within +-s, s = sqrt(3) |F|_F >= sigma_1 + sigma_2 +
    sigma_3, so M = (K + s I) / 4s has them in [0, 1/2], the wanted one the largest. M squared and rescaled
    to unit trace k times is M^(2^k) / tr: it converges to the projection onto that eigenvector (the others
    fall as (lambda_2 / lambda_1)^(2^k)), whose largest column is q. The loop stops when tr(M^2) is 1 to 1e-12
    (a projection; about six squarings for a gap of half the spread) or after SQUARINGS (a gap of ~1e-8 of
    s still resolved; a degenerate top pair leaves a q of that pair, as near as any). In f64: the f32 R is
    exact to its last bits. The products loop over the entries, not unrolled: a few statements, where
    Taichi's unrolled SVD here made the 3D substep compile 2 s longer."""
    G = ti.cast(F, ti.f64)
    s = ti.sqrt(3.0 * G.norm_sqr())
    R = ti.Matrix.identity(float, 3)
    if s > 1e-30:  # else F = 0: every rotation is as near
        K = ti.Matrix([
            [G[0, 0] + G[1, 1] + G[2, 2], G[2, 1] - G[1, 2], G[0, 2] - G[2, 0], G[1, 0] - G[0, 1]],
            [G[2, 1] - G[1, 2], G[0, 0] - G[1, 1] - G[2, 2], G[0, 1] + G[1, 0], G[0, 2] + G[2, 0]],
            [G[0, 2] - G[2, 0], G[0, 1] + G[1, 0], G[1, 1] - G[0, 0] - G[2, 2], G[1, 2] + G[2, 1]],
            [G[1, 0] - G[0, 1], G[0, 2] + G[2, 0], G[1, 2] + G[2, 1], G[2, 2] - G[0, 0] - G[1, 1]]], ti.f64)
        M = (K + s * ti.Matrix.identity(ti.f64, 4)) / (4.0 * s)
        for _ in range(SQUARINGS):
            P = ti.Matrix.zero(ti.f64, 4, 4)
            tr = ti.cast(0.0, ti.f64)
            for i in range(4):
                for j in range(4):
                    acc = ti.cast(0.0, ti.f64)
                    for k in range(4):
                        acc += M[i, k] * M[k, j]
                    P[i, j] = acc
                tr += P[i, i]
            for i in range(4):
                for j in range(4):
                    M[i, j] = P[i, j] / tr
            if tr > 1.0 - 1e-12:
                break
        j = 0
        for k in ti.static(range(1, 4)):
            if M[k, k] > M[j, j]:
                j = k
        q = ti.Vector([M[0, j], M[1, j], M[2, j], M[3, j]])
        q = q / q.norm()
        w, a, b, c = q[0], q[1], q[2], q[3]
        R = ti.cast(ti.Matrix([[w * w + a * a - b * b - c * c, 2 * (a * b - w * c), 2 * (a * c + w * b)],
                               [2 * (a * b + w * c), w * w - a * a + b * b - c * c, 2 * (b * c - w * a)],
                               [2 * (a * c - w * b), 2 * (b * c + w * a), w * w - a * a - b * b + c * c]]), float)
    return R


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
                R = nearest_rotation3(F)
        return R

    return rotation
