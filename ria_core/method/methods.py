"""Methods are configurations of one trainer, not copies of it.

Each :class:`MethodSpec` says which parts of the model exist and which loss terms are on. The
trainer (``ria_core.experiment.training``) reads only these flags, so RIA, its ablations and the
baselines share the data pipeline, the networks, the optimiser and the planner.

======================  =========  ==============  ===========================  ===========
method                  context    z injection     relation loss                dist loss
======================  =========  ==============  ===========================  ===========
``ria``                 yes        late            eq. 6, trajectory + ACDE w   trajectory
``no_intervention``     yes        late            eq. 2, trajectory labels     off
``true_label``          yes        late            eq. 2, TRUE environment ids  environment
``pets``                no         none            off                          off
``cadm``                yes        input           off (+ backward model)       off
``tmcl``                yes        3 heads         off (winner-take-all heads)  off
``tmcl_no_adapt``       yes        3 heads         as tmcl; mean over heads     off
``ria_backward``        yes        late            eq. 6, w from fwd + bwd      trajectory
``ria_no_dist``         yes        late            eq. 6, trajectory + ACDE w   off
``known_params``        KNOWN      late            off                          off
======================  =========  ==============  ===========================  ===========

``known_params`` is the control the context methods are read against: its z is not learned but
the setting's true physical parameters, scaled so that the training box spans [-1, 1]
(:meth:`ria_core.envs.FamilySpec.param_box`). No encoder, no relational head, no relation or
dist loss: it is the best a context can give f, so its returns are the ceiling of the context
methods and its test prediction error their floor (for a family with a categorical parameter,
Cripple HalfCheetah's joint index, the scaled index is a weak code, not a ceiling).

Every method with a relation loss uses the paper's relational head (one linear layer on
``[z_i; z_j]``) unless its name ends in ``_symmetric``: ``ria_symmetric``,
``no_intervention_symmetric`` and ``true_label_symmetric`` are the same methods with the
symmetric head of :class:`ria_core.method.networks.heads.SymmetricRelationalHead`, whose logit falls
with the distance between the two contexts. The concat head is additive in z_i and z_j, so at its
optimum the relation loss gives z almost no gradient (chapter 4 measures it).

``ria_backward`` is ``ria`` with a backward model b(s', a, z) -> s - s' trained beside f (weight
``Config.backward_weight``, 0.5 as CaDM's), whose ACDE is averaged with the forward one before
it becomes the weights w, as in the authors' released code; the dist loss still uses the
forward ACDE only.

``tmcl`` and ``tmcl_no_adapt`` train identically; they differ only at test time.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from ria_core.hints import check_fields

PairKind = Literal["trajectory", "environment"]
"""Which pairs of a batch a loss treats as the same: those from one trajectory (what an
unsupervised method knows), or from one environment setting (the oracle's true labels)."""

Relation = Literal["none", "trajectory", "intervention", "true_label"]
Dist = Literal["none", "trajectory", "true_label"]

PAIRS_OF: dict[str, PairKind | None] = {
    "none": None,
    "trajectory": "trajectory",
    "intervention": "trajectory",
    "true_label": "environment",
}
"""The positive pairs of each ``relation`` and the matched pairs of each ``dist`` value (None:
no such loss). The intervention's positives are the same-trajectory pairs; eq. 6 weights the
others by w."""


@dataclass(frozen=True)
class MethodSpec:
    """Which model parts and loss terms a method uses."""

    name: str
    """The method's name, as given to ``--method``."""
    description: str
    """One line for tables and ``--help``."""
    uses_context: bool
    """Whether the context encoder g exists and z enters f."""
    z_injection: Literal["late", "input", "none"] | None
    """Where z enters f (``late``/``input``/``none``); None: take ``ModelConfig.z_injection``."""
    relation: Relation
    """Relation loss: ``none``, ``trajectory`` (eq. 2), ``intervention`` (eq. 6) or
    ``true_label`` (eq. 2 with the true environment ids: the paper's oracle)."""
    dist: Dist
    """Dist loss pairs: ``none``, ``trajectory`` (same trajectory) or ``true_label``."""
    backward: bool = False
    """Whether a backward model b(s', a, z) -> s - s' is trained beside f (CaDM); its loss's
    weight is ``Config.backward_weight``, as every loss weight is a knob of the config."""
    backward_in_weights: bool = False
    """Average the backward model's ACDE with the forward one for the weights w (needs
    ``relation="intervention"`` and ``backward=True``)."""
    head: Literal["concat", "symmetric"] | None = None
    """Relational head (``concat`` or ``symmetric``); None: take ``ModelConfig.head``."""
    n_heads: int = 1
    """Prediction heads of f (TMCL: 3, multiple-choice learning over trajectory segments)."""
    adapt_heads: bool = False
    """TMCL at test time: the head with the lowest error on the episode's last <= 9 real
    transitions (True), or the mean over heads (False: ``tmcl_no_adapt``)."""
    context_source: Literal["encoder", "known"] = "encoder"
    """Where z comes from: the context encoder g on the history (``encoder``), or the setting's
    true parameters scaled to the training box (``known``: the known-parameters control)."""

    def __post_init__(self) -> None:
        try:
            check_fields(self)
        except ValueError as err:
            raise ValueError(f"method {self.name!r}: {err}") from None
        if self.context_source == "known" and (
            not self.uses_context or self.relation != "none" or self.dist != "none"
        ):
            raise ValueError(
                f"method {self.name!r}: context_source='known' needs uses_context=True and no "
                f"relation or dist loss, got relation={self.relation!r}, dist={self.dist!r}"
            )
        if self.backward_in_weights and (not self.relation_weighted or not self.backward):
            raise ValueError(
                f"method {self.name!r}: backward_in_weights needs relation='intervention' and "
                f"backward=True, got relation={self.relation!r}, backward={self.backward}"
            )

    @property
    def knows_parameters(self) -> bool:
        """Whether z is the setting's known parameters rather than the encoder's output."""
        return self.context_source == "known"

    @property
    def relation_positives(self) -> PairKind | None:
        """The relation loss's positive pairs (None: no relation loss, :data:`PAIRS_OF`)."""
        return PAIRS_OF[self.relation]

    @property
    def relation_weighted(self) -> bool:
        """Whether the relation loss weights the other pairs by w from the ACDE (eq. 6)."""
        return self.relation == "intervention"

    @property
    def dist_pairs(self) -> PairKind | None:
        """The pairs whose ACDE the dist loss minimises (None: no dist loss)."""
        return PAIRS_OF[self.dist]


METHODS: dict[str, MethodSpec] = {
    m.name: m
    for m in [
        MethodSpec(
            "ria",
            "RIA: prediction + intervention relation loss (eq. 6) + dist loss",
            uses_context=True,
            z_injection=None,
            relation="intervention",
            dist="trajectory",
        ),
        MethodSpec(
            "no_intervention",
            "RIA without the intervention: relation loss on trajectory labels only (eq. 2)",
            uses_context=True,
            z_injection=None,
            relation="trajectory",
            dist="none",
        ),
        MethodSpec(
            "true_label",
            "Oracle: relation + dist loss with the true environment ids",
            uses_context=True,
            z_injection=None,
            relation="true_label",
            dist="true_label",
        ),
        MethodSpec(
            "pets",
            "PETS: probabilistic ensemble without context",
            uses_context=False,
            z_injection="none",
            relation="none",
            dist="none",
        ),
        MethodSpec(
            "cadm",
            "CaDM: context at the input of f, plus a backward model (weight 0.5)",
            uses_context=True,
            z_injection="input",
            relation="none",
            dist="none",
            backward=True,
        ),
        MethodSpec(
            "tmcl",
            "TMCL: 3 heads, trajectory-wise multiple-choice learning, test-time head choice",
            uses_context=True,
            z_injection="late",
            relation="none",
            dist="none",
            n_heads=3,
            adapt_heads=True,
        ),
        MethodSpec(
            "tmcl_no_adapt",
            "TMCL without adaptation: predicts with the mean over its 3 heads",
            uses_context=True,
            z_injection="late",
            relation="none",
            dist="none",
            n_heads=3,
            adapt_heads=False,
        ),
        MethodSpec(
            "ria_backward",
            "RIA + backward model (weight 0.5), w from the mean of forward and backward ACDE",
            uses_context=True,
            z_injection=None,
            relation="intervention",
            dist="trajectory",
            backward=True,
            backward_in_weights=True,
        ),
        MethodSpec(
            "ria_no_dist",
            "RIA without the dist loss: prediction + intervention relation loss (eq. 6) only",
            uses_context=True,
            z_injection=None,
            relation="intervention",
            dist="none",
        ),
        MethodSpec(
            "known_params",
            "Known parameters: z is the setting's true parameters, scaled to the train box",
            uses_context=True,
            z_injection=None,
            relation="none",
            dist="none",
            context_source="known",
        ),
    ]
}


def _symmetric(spec: MethodSpec) -> MethodSpec:
    return replace(
        spec,
        name=f"{spec.name}_symmetric",
        description=f"{spec.description}; symmetric relational head",
        head="symmetric",
    )


METHODS.update(
    {
        f"{name}_symmetric": _symmetric(METHODS[name])
        for name in ("ria", "no_intervention", "true_label")
    }
)


def get_method(name: str) -> MethodSpec:
    """Return the method called ``name`` (ValueError naming the allowed ones otherwise)."""
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; allowed: {', '.join(METHODS)}") from None
