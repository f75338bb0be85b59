"""The paper's six dynamics families as gymnasium envs whose physical parameters vary.

Public API:
    ``make(name, split="train", seed=None, params=None)`` -> a :class:`FamilyEnv`;
    ``families()``, ``get_family(name)``, ``register_family(spec)``, ``unregister_family(name)``;
    :class:`FamilySpec`; gymnasium ids ``ria_core/Pendulum-v0`` etc. (see ``GYM_IDS``).

Families: ``pendulum``, ``halfcheetah``, ``cripple_halfcheetah``, ``ant``, ``slim_humanoid``,
``hopper``.
"""

from __future__ import annotations

from ria_core.envs.family_env import FamilyEnv, make
from ria_core.envs.gym_ids import GYM_IDS, register_gym_ids
from ria_core.envs.mujoco_families import mujoco_specs
from ria_core.envs.pendulum import pendulum_spec
from ria_core.envs.spec import (
    SPLITS,
    FamilySpec,
    RewardFn,
    families,
    get_family,
    register_family,
    unregister_family,
)

BUILTIN_FAMILIES: tuple[str, ...] = (
    "pendulum",
    "halfcheetah",
    "cripple_halfcheetah",
    "ant",
    "slim_humanoid",
    "hopper",
)
"""Names of the paper's six families, in the paper's order."""


def _register_builtins() -> None:
    # overwrite=True: importlib.reload of this package must not fail on its own families.
    for spec in [pendulum_spec(), *mujoco_specs()]:
        register_family(spec, overwrite=True)


_register_builtins()
register_gym_ids()

__all__ = [
    "BUILTIN_FAMILIES",
    "GYM_IDS",
    "SPLITS",
    "FamilyEnv",
    "FamilySpec",
    "RewardFn",
    "families",
    "get_family",
    "make",
    "register_family",
    "unregister_family",
]
