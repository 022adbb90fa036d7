"""Exceptions the engine raises."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SimulationDiverged(RuntimeError):
    """The run became unstable. Carries where, when and why, so it can be recorded."""

    check: str  # non_finite | j_range | cfl | outside_domain | energy
    time: float
    step: int
    particle: int
    detail: str
    cfl: dict = field(default_factory=dict)

    def __str__(self) -> str:
        cfl = ", ".join(f"{k}={v:.3g}" for k, v in self.cfl.items())
        return (f"simulation diverged: check '{self.check}' failed at t={self.time:.6g} s, step {self.step}, "
                f"particle {self.particle}: {self.detail} ({cfl})")
