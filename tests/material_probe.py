"""Calls a registered material kind's own Taichi functions (update, energy, wave speed) on a batch of states.

Not a NumPy copy: the kernel below traces exactly the functions the solver compiles."""


from functools import cache

import numpy as np
import taichi as ti

from engine import runtime
from engine.materials import KINDS, N_PARAMS, Material


@cache
def _kernel(kind: int, dim: int, n: int):
    f = KINDS[kind].funcs(dim, False)
    F_in = ti.Matrix.field(dim, dim, float, n)
    J_in, a_in = ti.field(float, n), ti.field(float, n)
    tau, F_out = ti.Matrix.field(dim, dim, float, n), ti.Matrix.field(dim, dim, float, n)
    J_out, a_out, dW, psi, psi_out, c2 = (ti.field(float, n) for _ in range(6))
    prm = ti.Vector.field(N_PARAMS, float, ())

    @ti.kernel
    def run(dt: float):
        for i in range(n):
            p = prm[None]
            t_, Fe, Je, ae, w = f.update(F_in[i], J_in[i], a_in[i], ti.Matrix.zero(float, dim, dim), p, dt)
            tau[i], F_out[i], J_out[i], a_out[i], dW[i] = t_, Fe, Je, ae, w
            psi[i] = f.energy(F_in[i], J_in[i], a_in[i], p)
            psi_out[i] = f.energy(Fe, Je, ae, p)
            c2[i] = f.wave_speed2(F_in[i], J_in[i], a_in[i], p)

    return run, dict(F_in=F_in, J_in=J_in, a_in=a_in, tau=tau, F_out=F_out, J_out=J_out, a_out=a_out, dW=dW,
                     psi=psi, psi_out=psi_out, c2=c2, prm=prm)


def probe(material: Material, F: np.ndarray, J: np.ndarray | None = None, aux: np.ndarray | None = None,
          dt: float = 0.0) -> dict[str, np.ndarray]:
    """update/energy/wave_speed2 of `material`'s kind at each F (n, d, d): tau, F_out, J_out, a_out, dW, psi
    (of the input), psi_out (of the output), c2, all as float64 arrays."""
    fdt = np.float64 if runtime.init()["precision"] == "f64" else np.float32
    F = np.asarray(F, float)
    n, dim = F.shape[0], F.shape[1]
    spec = KINDS[int(material.kind)]
    J = np.linalg.det(F) if J is None else np.asarray(J, float)
    aux = np.full(n, spec.aux_init) if aux is None else np.asarray(aux, float)
    size = max(128, 1 << max(n - 1, 1).bit_length())  # one compiled size for every small batch
    run, fl = _kernel(int(material.kind), dim, size)
    pad = size - n
    fl["F_in"].from_numpy(np.concatenate([F, np.broadcast_to(np.eye(dim), (pad, dim, dim))]).astype(fdt))
    fl["J_in"].from_numpy(np.concatenate([J, np.ones(pad)]).astype(fdt))
    fl["a_in"].from_numpy(np.concatenate([aux, np.full(pad, spec.aux_init)]).astype(fdt))
    row = np.zeros(N_PARAMS)
    row[:len(material.columns)] = material.row()
    fl["prm"].from_numpy(row.astype(fdt))
    run(dt)
    out = {k: fl[k].to_numpy().astype(np.float64)[:n] for k in ("tau", "F_out", "J_out", "a_out", "dW", "psi",
                                                                 "psi_out", "c2")}
    return out


def random_rotation(rng: np.random.Generator, dim: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(dim, dim)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_F(rng: np.random.Generator, dim: int, n: int, lo: float, hi: float) -> np.ndarray:
    """n deformation gradients R1 diag(s) R2 with singular values s uniform in [lo, hi]."""
    return np.stack([random_rotation(rng, dim) @ np.diag(rng.uniform(lo, hi, dim)) @ random_rotation(rng, dim)
                     for _ in range(n)])
