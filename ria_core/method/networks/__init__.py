"""Neural building blocks: normaliser, context encoder g, dynamics model f, relational heads h."""

from ria_core.method.networks.encoder import ContextEncoder
from ria_core.method.networks.ensemble import (
    PETS_WEIGHT_DECAY,
    Z_INJECTIONS,
    EnsembleLinear,
    GaussianEnsemble,
    ProbabilisticEnsemble,
    ZInjection,
    pets_weight_decay,
)
from ria_core.method.networks.heads import (
    HEAD_KINDS,
    ConcatRelationalHead,
    HeadKind,
    SymmetricRelationalHead,
    make_relational_head,
)
from ria_core.method.networks.normalizer import Normalizer

__all__ = [
    "HEAD_KINDS",
    "PETS_WEIGHT_DECAY",
    "Z_INJECTIONS",
    "ConcatRelationalHead",
    "ContextEncoder",
    "EnsembleLinear",
    "GaussianEnsemble",
    "HeadKind",
    "Normalizer",
    "ProbabilisticEnsemble",
    "SymmetricRelationalHead",
    "ZInjection",
    "make_relational_head",
    "pets_weight_decay",
]
