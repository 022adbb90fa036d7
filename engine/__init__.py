"""Taichi MLS-MPM engine: particles, grids, materials, time stepping, walls and diagnostics.

It never reads configuration files or writes results; the experiments layer does that.
"""

import os as _os

_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")  # keep Taichi's banner out of command output

from .batch import Batch
from .errors import SimulationDiverged
from .materials import Elastic, Kind, Material, Sand, Snow, Water, lame, make_material
from .particles import Emitter, ParticleSet
from .runtime import compiled_kernel_count
from .runtime import init as init_runtime
from .settings import Domain, Numerics, TimeStepping, Wall, Walls
from .simulation import Frame, Simulation, StepStats

ENGINE_VERSION = "0.1.0"

__all__ = [
    "Batch", "ENGINE_VERSION", "Domain", "Elastic", "Emitter", "Frame", "Kind", "Material", "Numerics", "ParticleSet",
    "Sand", "Simulation", "SimulationDiverged", "Snow", "StepStats", "TimeStepping", "Wall", "Walls", "Water",
    "compiled_kernel_count", "init_runtime", "lame", "make_material",
]
