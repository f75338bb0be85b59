"""Planning: a batched CEM optimiser, the CEM-MPC agent, and a true-physics pendulum model."""

from ria_core.planning.cem import CEMConfig, CEMOptimizer
from ria_core.planning.mpc import MPCAgent, PlannerConfig, PlanningModel, resolve_precision
from ria_core.planning.oracle import TruePendulumModel

__all__ = [
    "CEMConfig",
    "CEMOptimizer",
    "MPCAgent",
    "PlannerConfig",
    "resolve_precision",
    "PlanningModel",
    "TruePendulumModel",
]
