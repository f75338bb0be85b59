"""Planning: a batched CEM optimiser, the CEM-MPC agent, and a true-physics pendulum model."""

from ria_core.planning.cem import CEMConfig, CEMOptimizer
from ria_core.planning.mpc import (
    Context,
    MPCAgent,
    PlannerConfig,
    PlanningContext,
    PlanningModel,
    map_context,
    resolve_precision,
)
from ria_core.planning.oracle import TruePendulumModel

__all__ = [
    "CEMConfig",
    "CEMOptimizer",
    "Context",
    "MPCAgent",
    "PlannerConfig",
    "PlanningContext",
    "resolve_precision",
    "PlanningModel",
    "TruePendulumModel",
    "map_context",
]
