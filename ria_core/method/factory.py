"""Building the objects of a run from its :class:`~ria_core.method.config.Config`: the model (the
class its method needs), a saved model, and the MPC agent that plans with a model.

The trainer, the evaluation, the analysis and the notebooks build through here, so that which
class serves which method is decided in one place.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ria_core.envs import get_family
from ria_core.method.config import Config, ModelConfig
from ria_core.method.dynamics import ContextualDynamics, checkpoint_method, read_checkpoint
from ria_core.method.methods import MethodSpec, get_method
from ria_core.method.tmcl import TMCLDynamics
from ria_core.planning.mpc import MPCAgent
from ria_core.planning.scoring import model_agent


def model_class(method: MethodSpec) -> type[ContextualDynamics]:
    """The model class of ``method``: TMCL's multi-head model for a method with several
    prediction heads, the single-head model otherwise."""
    return TMCLDynamics if method.n_heads > 1 else ContextualDynamics


def build_dynamics(
    obs_dim: int,
    act_dim: int,
    cfg: ModelConfig,
    method: MethodSpec,
    param_box: tuple[np.ndarray, np.ndarray] | None = None,
) -> ContextualDynamics:
    """The untrained model of ``method`` for observations of ``obs_dim`` and actions of
    ``act_dim`` numbers, with the network sizes ``cfg`` (and, for the known-parameters
    control only, the family's training box ``param_box``)."""
    cls = model_class(method)
    if method.knows_parameters:
        return cls(obs_dim, act_dim, cfg, method, param_box=param_box)
    return cls(obs_dim, act_dim, cfg, method)


def build_model(config: Config) -> ContextualDynamics:
    """The untrained model of ``config.method`` for ``config.env``."""
    spec = get_family(config.env)
    method = get_method(config.method)
    box = spec.param_box() if method.knows_parameters else None
    return build_dynamics(spec.obs_dim, spec.act_dim, config.model, method, param_box=box)


def resolve_device(name: str) -> torch.device:
    """``cpu`` | ``cuda`` | ``auto`` -> a torch device (auto: a GPU when present)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' was asked for but no CUDA GPU is available; use 'auto'")
    return torch.device(name)


def load_model(path: str | Path, map_location: str | torch.device = "cpu") -> ContextualDynamics:
    """The model saved at ``path``, as the class of the method it was trained with, on the
    device ``map_location``.

    Runs no code from the file (:func:`ria_core.method.dynamics.read_checkpoint`); a damaged or
    foreign file raises :class:`ria_core.files.DamagedRunError`, which names it.
    """
    blob = read_checkpoint(path, map_location)
    model = model_class(checkpoint_method(blob, path)).from_checkpoint(blob, path)
    return model.to(map_location)


def action_bounds(env_name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(low [da], high [da])`` of a family's action space
    (:meth:`ria_core.envs.FamilySpec.action_bounds`)."""
    return get_family(env_name).action_bounds()


def make_agent(model: ContextualDynamics, config: Config, seed: int) -> MPCAgent:
    """An MPC agent that plans with ``model`` and the family's known reward."""
    spec = get_family(config.env)
    low, high = spec.action_bounds()
    return model_agent(model, spec.reward_fn, low, high, config.planner, seed=seed)
