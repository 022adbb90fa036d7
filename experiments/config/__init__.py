"""Experiment configs: the schema (`schema`), profiles and `--set` (`profiles`), reading and validating
(`load`), expansion of the sweep into points (`expansion`, `plan`); conditions on axis values are in
`experiments.conditions`.

    plan = load_plan("configs/youngs_modulus.yaml", profile="quick", sets={"repeats": 2})
    for p in plan.points:
        p.key, p.values, p.scene      # content hash, {alias: value}, resolved scene dict

Every check runs before any point runs; each problem is a ConfigError naming the key path and the file.
See docs/sweeps.md for the file format.
"""

from ..conditions import expected_divergence
from .expansion import load_plan, select
from .load import load_experiment, read_experiment
from .plan import Dim, Plan, Point
from .schema import Axis, Experiment, MetricSpec, RecordSpec

__all__ = ["Axis", "Dim", "Experiment", "MetricSpec", "Plan", "Point", "RecordSpec", "expected_divergence",
           "load_experiment", "load_plan", "read_experiment", "select"]
