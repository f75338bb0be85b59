"""ria_core: the Relational Intervention Approach (Guo, Gong, Tao, ICLR 2022) in PyTorch.

Entry points: :func:`train` (Algorithm 1) with a :class:`Config` from ``Config.for_scale()``;
the dynamics families in :mod:`ria_core.envs`; the intervention in
:mod:`ria_core.intervention`; the losses in :mod:`ria_core.losses`; planning in
:mod:`ria_core.planning`.
"""

from ria_core.config import Config, ModelConfig, current_scale
from ria_core.training import TrainResult, load_run, train

__all__ = ["Config", "ModelConfig", "TrainResult", "current_scale", "load_run", "train"]
__version__ = "0.1.0"
