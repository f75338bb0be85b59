"""Planning: a batched CEM optimiser, the CEM-MPC agent that plans with a score function, the
model's predicted returns as that score function, and a true-physics pendulum model."""

from ria_core.planning.cem import CEMConfig, CEMOptimizer
from ria_core.planning.mpc import MPCAgent, PlannerConfig, ScoreFn, Scorer, resolve_precision
from ria_core.planning.oracle import TruePendulumModel
from ria_core.planning.scoring import (
    Context,
    HeldContext,
    ModelScorer,
    PlanningModel,
    RewardFn,
    map_context,
    model_agent,
)

__all__ = [
    "CEMConfig",
    "CEMOptimizer",
    "Context",
    "HeldContext",
    "MPCAgent",
    "ModelScorer",
    "PlannerConfig",
    "PlanningModel",
    "RewardFn",
    "ScoreFn",
    "Scorer",
    "TruePendulumModel",
    "map_context",
    "model_agent",
    "resolve_precision",
]
