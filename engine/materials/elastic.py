"""Hyperelastic solids: fixed corotated (Stomakhin et al. 2012) and compressible neo-Hookean."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace
from typing import ClassVar

import taichi as ti

from .base import Elasticity, KindSpec
from .polar import MIN_DET, change_tol, corotated_strain2, corotated_strain3, newton_polar3, rotation_funcs
from .strain import LAM, MU, lame_wave_speed2, strain_funcs


@dataclass(frozen=True)
class Elastic(Elasticity):
    """Hyperelastic solid: fixed corotated (default) or neo-Hookean."""

    model: str = "corotated"
    type_name: ClassVar[str] = "elastic"

    @property
    def kind_id(self) -> int:  # type: ignore[override]  # the model picks the compiled branch
        return 2 if self.model == "neo_hookean" else 1

    def validate(self) -> None:
        super().validate()
        if self.model not in ("corotated", "neo_hookean"):
            raise ValueError(f"model: must be 'corotated' or 'neo_hookean', got {self.model!r}")


@cache
def corotated_funcs(dim: int, viscous: bool) -> SimpleNamespace:
    s = strain_funcs(dim)
    rotation = rotation_funcs(dim)  # R = U V^T without an SVD (engine.materials.polar)
    tol = change_tol()

    @ti.func
    def update(F, J, aux, C, prm, dt):
        return s.corotated_tau(prm[MU], prm[LAM], F, rotation(F)), F, J, aux, 0.0

    @ti.func
    def energy(F, J, aux, prm):
        """mu sum (sigma_i - 1)^2 + lam/2 (J - 1)^2. The first term in 2D from F's two invariants of a
        similarity (engine.materials.polar.corotated_strain2: no R, no branch, inverted F too); in 3D as
        |F - R|^2 with Newton's R (R = U V^T, so F - R = U (Sigma - I) V^T), F - R formed first:
        |F|^2 - 2 tr(R^T F) + d cancels to nothing in f32 for a stiff body's small strains. Where Newton does
        not take F (inverted, collapsing, not converged: large strains) the eigenvalues of F^T F in closed
        form (corotated_strain3), so the frame pass compiles no SVD (cube: 2.75 -> 1.8 s of compiling)."""
        Jf = F.determinant()
        strain = 0.0
        if ti.static(dim == 2):  # the block drop's frame pass: 0.136 ms with R (and an SVD branch), 0.11 without
            strain = corotated_strain2(F)
        else:  # Newton's R where it converges, else the closed form: no SVD in the frame pass
            R, ok = ti.Matrix.identity(float, dim), 0
            if Jf > MIN_DET:
                R, ok = newton_polar3(F, tol)
            if ok:
                strain = (F - R).norm_sqr()
            else:
                strain = corotated_strain3(F)
        e = prm[MU] * strain + 0.5 * prm[LAM] * (Jf - 1.0) ** 2
        return e

    return SimpleNamespace(update=update, energy=energy, wave_speed2=lame_wave_speed2)


@cache
def neo_hookean_funcs(dim: int, viscous: bool) -> SimpleNamespace:

    @ti.func
    def update(F, J, aux, C, prm, dt):
        """tau = mu (F F^T - I) + lam ln J I."""
        Jf = F.determinant()
        eye = ti.Matrix.identity(float, dim)
        return prm[MU] * (F @ F.transpose() - eye) + prm[LAM] * ti.log(ti.max(Jf, 1e-8)) * eye, F, J, aux, 0.0

    @ti.func
    def energy(F, J, aux, prm):
        """psi = mu/2 (tr F^T F - d) - mu ln J + lam/2 (ln J)^2."""
        lnJ = ti.log(ti.max(F.determinant(), 1e-8))
        return 0.5 * prm[MU] * ((F.transpose() @ F).trace() - dim) - prm[MU] * lnJ + 0.5 * prm[LAM] * lnJ**2

    return SimpleNamespace(update=update, energy=energy, wave_speed2=lame_wave_speed2)


KINDS = (
    KindSpec(id=1, name="COROTATED", label="elastic", flag="elastic_corotated", color="#ff8800", material=Elastic,
             funcs=corotated_funcs, costly_update=True),
    KindSpec(id=2, name="NEO_HOOKEAN", label="elastic", flag="elastic_neo_hookean", color="#ffb347",
             material=Elastic, funcs=neo_hookean_funcs),
)
