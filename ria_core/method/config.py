"""All knobs of a run in one dataclass, and the one place that decides problem size.

The problem size is set by the ``RIA_SCALE`` environment variable, read only by
:func:`current_scale`: ``smoke`` (CI, seconds), ``book`` (the built book, minutes), ``study``
(the paper's model learning without its planner: minutes per run, the stored study),
``returns`` (Algorithm 1 with MPC collection and zero-shot test returns, with a planner sized
for a CPU) or ``paper`` (the paper's protocol, hours). Notebooks and scripts ask for
their configuration with ``Config.for_scale()`` and never hard-code sizes, so one variable
rescales everything.

Example::

    cfg = Config.for_scale("book", env="pendulum", method="no_intervention", seed=1)
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from ria_core.envs import families
from ria_core.hints import check_fields, field_value
from ria_core.method.methods import METHODS
from ria_core.planning.cem import CEMConfig
from ria_core.planning.mpc import PlannerConfig

SCALES = ("smoke", "book", "study", "returns", "shared", "paper")
"""Allowed problem sizes: ``smoke`` for CI (seconds), ``book`` for the built book (minutes),
``study`` for the model-learning study (the paper's networks and losses, many gradient steps,
random-action data, no planner; minutes per run), ``returns`` for Algorithm 1 with MPC
collection and zero-shot returns (chapter 6), ``paper`` for the paper's protocol (hours)."""


DEVICES = ("cpu", "cuda", "auto")
"""Allowed values of ``Config.device``."""


MAX_SEED = 2**32 - 1
"""The largest seed: numpy's legacy seeding and scikit-learn's ``random_state`` take seeds in
``[0, 2**32 - 1]``."""


def current_scale() -> str:
    """Return the scale named by the ``RIA_SCALE`` environment variable (default ``book``)."""
    scale = os.environ.get("RIA_SCALE", "book").strip().lower()
    if scale not in SCALES:
        raise ValueError(f"RIA_SCALE={scale!r} is not a known scale; allowed: {', '.join(SCALES)}")
    return scale


def cache_dir() -> Path:
    """Folder where trained runs are cached between notebooks (``RIA_CACHE_DIR``)."""
    default = Path.home() / ".cache" / "ria_core"
    return Path(os.environ.get("RIA_CACHE_DIR", default)).expanduser()


@dataclass
class ModelConfig:
    """Sizes of the three learned functions: encoder g, dynamics f, relational head h."""

    history_len: int = 10
    """k: number of past transitions the context encoder sees (paper: 10)."""
    history_features: Literal["obs_act_delta", "delta_act"] = "obs_act_delta"
    """What each history row holds: ``obs_act_delta`` = [s, a, s' - s] (the paper's tau holds
    (s, a) pairs), or ``delta_act`` = [s' - s, a] (the authors' released code)."""
    z_dim: int = 10
    """Dimension of the context vector z_hat (paper: 10)."""
    encoder_hidden: tuple[int, ...] = (256, 128, 64)
    """Hidden widths of the encoder MLP (reference code: 256-128-64, ReLU)."""
    ensemble_size: int = 5
    """Members of the probabilistic ensemble f (reference code: 5)."""
    hidden_dim: int = 200
    """Width of each hidden layer of f (paper: 200)."""
    n_hidden: int = 4
    """Number of hidden layers of f (paper: 4)."""
    z_injection: Literal["late", "input", "none"] = "late"
    """Where z enters f: ``late`` (last hidden layer, released RIA code), ``input`` (CaDM) or
    ``none`` (no context, PETS). Methods may override it."""
    head: Literal["concat", "symmetric"] = "concat"
    """Relational head: ``concat`` (the paper's linear layer on [z_i; z_j]) or ``symmetric``."""


@dataclass
class Config:
    """Everything that defines one run of Algorithm 1 (collect, then train), and its evaluation."""

    env: str = "pendulum"
    """Dynamics family, a name from ``ria_core.envs.families()``."""
    method: str = "ria"
    """Method, a name from ``ria_core.method.methods.METHODS`` (ria, no_intervention, true_label,
    ...)."""
    scale: str = "book"
    """The scale preset this config was built from (informational once built)."""
    seed: int = 0
    """Seed of everything random: parameter draws, network init, batches, planning."""

    iterations: int = 20
    """Outer iterations of Algorithm 1 (paper: 20)."""
    episodes_per_iteration: int = 10
    """Episodes collected per iteration, each in a freshly drawn training setting (paper: 10)."""
    collect: Literal["mpc", "random", "shared"] = "mpc"
    """Collection policy after iteration 0: ``mpc`` (plan with the model, Algorithm 1) or
    ``random`` (uniform actions every iteration; cheaper, for model-only studies). ``shared``:
    no collection by the method at all; every method of a seed trains on one fixed dataset
    (``ria_core.experiment.shared_data``: ``shared_random_episodes`` random-action episodes and
    ``shared_expert_episodes`` of the true-physics planner with action noise), for one
    iteration of ``epochs_per_iteration`` epochs (the shared-data returns protocol)."""
    epochs_per_iteration: int = 50
    """Training epochs over all data so far, after each collection (reference code: 50)."""
    max_steps_per_epoch: int | None = None
    """Cap on gradient steps per epoch (None: one pass over the data). Keeps small scales cheap."""
    steps_per_epoch: int | None = None
    """Exactly this many gradient steps per epoch, whatever the data size (None: one pass over
    the data, capped by ``max_steps_per_epoch``). Fixes the budget of a run across families."""
    batch_size: int = 128
    """Samples per gradient step (paper: 128)."""
    segments_per_trajectory: int = 8
    """Samples drawn from each trajectory in a batch, so every sample has same-trajectory
    positives (batch_size must be a multiple of it)."""
    future_length: int = 1
    """M: transitions t ... t+M-1 that the one context from the window tau_{t-k:t-1} must
    predict, one step each from the true states, in the NLL, the backward loss and the ACDE
    (Algorithm 1's tau_{t:M}; the authors' run script: 5). 1: each context predicts only its
    own next transition."""
    lr: float = 1e-3
    """Adam learning rate (paper: 0.001)."""
    beta: float = 0.6
    """Sensitivity of the similarity w = exp(-d / beta) (paper: 0.6)."""
    relation_weight: float = 1.0
    """Weight of the (intervention) relation loss."""
    dist_weight: float = 1.0
    """Weight of the dist loss (ACDE between same-trajectory contexts)."""
    backward_weight: float = 0.5
    """Weight of the backward loss, for the methods that train a backward model beside f
    (``MethodSpec.backward``: cadm, ria_backward; CaDM: 0.5)."""
    acde_states: int | None = None
    """States averaged over in the ACDE (None: the whole batch; fewer is an unbiased estimate)."""
    acde_members: int | None = None
    """Ensemble members the ACDE is averaged over, drawn afresh each step (None: all E). With
    late injection this divides the intervention's cost by E / acde_members."""
    tmcl_warmup_iterations: int = 3
    """TMCL: iterations in which every head learns from every segment (TMCL: the first 3)."""
    grad_clip: float | None = None
    """Clip the gradient norm to this value (None: no clipping)."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """Network sizes."""
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    """MPC/CEM settings, for collection and for evaluation."""

    eval_returns: bool = True
    """Plan in the test settings and report zero-shot returns (False: model-only evaluation,
    prediction errors and contexts; metrics.json then has ``test_return: null``)."""
    eval_episodes_per_setting: int = 10
    """Zero-shot evaluation: episodes per test setting (reference code: 10)."""
    eval_settings: int | None = None
    """Evaluate on only this many test settings, spread over the groups (None: all)."""
    eval_transitions: int = 2000
    """Held-out transitions per split for the one-step prediction error."""
    open_loop_horizon: int = 20
    """Length h of the open-loop error curve."""
    curve_points: int = 0
    """Points of the learning curve recorded during training (``curve.csv``: gradient steps,
    train/test/pooled ARI of the contexts, train/test prediction error), evenly spaced over
    the run's gradient steps; 0: none."""
    return_curve: bool = False
    """After every iteration of Algorithm 1, evaluate the zero-shot test returns with the final
    evaluation's protocol and seed, and record them (``train.json``'s iterations,
    ``metrics.json``'s ``return_curve``): the paper's Figure 4. The last point is the final
    evaluation itself, so the curve costs one evaluation per earlier iteration."""
    curve_settings: int | None = None
    """With ``return_curve``: evaluate every point of the curve on only this many test
    settings, spread over the groups as ``eval_settings`` spreads them (the same settings and
    episodes at every iteration), and the final evaluation separately on ``eval_settings``.
    None: every point on the final evaluation's settings, the last point being that
    evaluation."""
    curve_every: int = 1
    """With ``return_curve``: plan a point of the curve only after iterations 0, k, 2k, ...
    (k = ``curve_every``). 1: after every iteration, the last included (the returns pilot's
    protocol). k > 1: never after the last iteration, whose point is read from the final
    evaluation instead (its episodes in the curve's settings), so no model is planned twice;
    this is how the ``returns`` preset affords a curve."""
    measurement: Literal["legacy", "balanced"] = "legacy"
    """How a run is measured. ``balanced`` (the study): contexts of held-out episodes
    (``ria_core.method.rollout.HELDOUT_SEEDS``) in a grid of training settings
    (``analysis_grid``) and every test setting, ``analysis_episodes`` each, scored by the
    leave-one-trajectory-out kNN accuracy beside K-means with ``kmeans_restarts`` restarts;
    prediction errors on every setting of each split, the same number of episodes each.
    ``legacy``: the protocol of runs made before it (5 training settings spread over the list
    and one test setting per group, K-means with 10 restarts; errors on ``eval_transitions``
    from the first settings of a split)."""
    analysis_grid: int = 3
    """``balanced`` measurement: values per parameter of the training settings analysed,
    evenly spaced over the training list from its lowest to its highest value, in every
    combination (3 on pendulum: mass and length in {0.75, 1.0, 1.25}, 9 settings); a family
    with one parameter (Cripple HalfCheetah's joints) is analysed on all its settings."""
    analysis_episodes: int = 2
    """Episodes per setting whose contexts the cluster analysis encodes."""
    analysis_contexts: int = 20
    """``balanced`` measurement: contexts encoded per analysed episode, at evenly spaced steps
    (the ``legacy`` analysis encodes 20)."""
    kmeans_restarts: int = 50
    """``balanced`` measurement: K-means restarts; the best is scored and the ARI's spread over
    near-ties reported (``ria_core.analysis.clustering.kmeans_solutions``)."""
    heldout_train_episodes: int = 1
    """``balanced`` measurement: held-out episodes per training setting for prediction errors."""
    heldout_test_episodes: int = 10
    """``balanced`` measurement: held-out episodes per test setting for prediction errors (the
    paper evaluates 10 per setting)."""
    shared_random_episodes: int = 20
    """``collect="shared"``: random-action episodes of the shared dataset, each in a training
    setting drawn at random."""
    shared_expert_episodes: int = 20
    """``collect="shared"``: episodes of the true-physics MPC planner (``planner``'s budget,
    told each episode's setting) with action noise, each in a training setting drawn at random
    (pendulum only: the true physics is the pendulum's)."""
    shared_noise: float = 0.3
    """``collect="shared"``: std of the Gaussian noise added to the expert's actions, as a
    fraction of the action range's half-width (then clipped to the range), so that the data
    cover states near good trajectories, not only on them."""
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    """``cpu``, ``cuda`` or ``auto`` (a GPU when present)."""
    threads: int | None = None
    """torch intra-op threads (None: torch's default)."""

    # ------------------------------------------------------------------ construction
    @classmethod
    def for_scale(cls, scale: str | None = None, **overrides: Any) -> Config:
        """Build the preset of ``scale`` (default: ``RIA_SCALE``), then apply ``overrides``.

        Overrides use the field names of :class:`Config`; nested fields are given as dicts,
        e.g. ``model={"hidden_dim": 64}`` or ``planner={"horizon": 10}``.
        """
        scale = current_scale() if scale is None else scale
        if scale not in SCALES:
            raise ValueError(f"unknown scale {scale!r}; allowed: {', '.join(SCALES)}")
        cfg = _PRESETS[scale]()
        cfg.scale = scale
        if scale == "study":
            cfg = cfg.replace(**STUDY_FAMILY.get(overrides.get("env", cfg.env), {}))
        return cfg.replace(**overrides)

    def replace(self, **overrides: Any) -> Config:
        """Return a copy with ``overrides`` applied (nested dataclasses accept dicts)."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown Config field(s) {unknown}; allowed: {sorted(names)}")
        new = {}
        for key, value in overrides.items():
            current = getattr(self, key)
            if dataclasses.is_dataclass(current) and isinstance(value, dict):
                value = _replace_nested(current, value, f"{key}.")
            else:
                value = field_value(type(self), key, value)
            new[key] = value
        out = dataclasses.replace(self, **new)
        out.validate()
        return out

    def validate(self) -> None:
        """Raise ValueError naming the first bad value and what is allowed."""
        check_fields(self)
        if not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must be a whole number from 0 to {MAX_SEED}, got {self.seed}")
        if self.env not in families():
            raise ValueError(f"unknown env {self.env!r}; allowed: {', '.join(sorted(families()))}")
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; allowed: {', '.join(METHODS)}")
        if self.segments_per_trajectory < 1:
            raise ValueError(
                f"segments_per_trajectory must be >= 1, got {self.segments_per_trajectory}"
            )
        if self.batch_size % self.segments_per_trajectory:
            raise ValueError(
                f"batch_size={self.batch_size} must be a multiple of "
                f"segments_per_trajectory={self.segments_per_trajectory}"
            )
        for name in (
            "steps_per_epoch",
            "max_steps_per_epoch",
            "acde_states",
            "acde_members",
            "eval_settings",
            "threads",
        ):
            if getattr(self, name) is not None and getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1 or None, got {getattr(self, name)}")
        for name in ("eval_episodes_per_setting", "eval_transitions", "open_loop_horizon"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("relation_weight", "dist_weight", "backward_weight", "tmcl_warmup_iterations"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.lr <= 0:
            raise ValueError(f"lr must be > 0, got {self.lr}")
        if self.grad_clip is not None and self.grad_clip <= 0:
            raise ValueError(f"grad_clip must be > 0 or None, got {self.grad_clip}")
        for name in ("iterations", "episodes_per_iteration", "epochs_per_iteration", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.future_length < 1:
            raise ValueError(f"future_length must be >= 1, got {self.future_length}")
        if self.curve_points < 0:
            raise ValueError(f"curve_points must be >= 0, got {self.curve_points}")
        if self.return_curve and not self.eval_returns:
            raise ValueError("return_curve=True needs eval_returns=True (it evaluates returns)")
        if self.curve_settings is not None:
            if not self.return_curve:
                raise ValueError(
                    f"curve_settings={self.curve_settings} needs return_curve=True (it sizes "
                    "the return curve's evaluations)"
                )
            if self.curve_settings < 1:
                raise ValueError(f"curve_settings must be >= 1 or None, got {self.curve_settings}")
        if self.curve_every < 1:
            raise ValueError(f"curve_every must be >= 1, got {self.curve_every}")
        if self.curve_every > 1 and not self.return_curve:
            raise ValueError(
                f"curve_every={self.curve_every} needs return_curve=True (it spaces the return "
                "curve's points)"
            )
        if self.collect == "shared":
            if self.iterations != 1:
                raise ValueError(
                    f"collect='shared' trains once on the fixed dataset: iterations must be 1, "
                    f"got {self.iterations} (set the budget with epochs_per_iteration)"
                )
            if self.shared_expert_episodes > 0 and self.env != "pendulum":
                raise ValueError(
                    f"collect='shared' with shared_expert_episodes > 0 needs the true-physics "
                    f"planner, which only the pendulum has; got env={self.env!r} (set "
                    "shared_expert_episodes=0 for random-action data only)"
                )
        for name in ("shared_random_episodes", "shared_expert_episodes"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.shared_random_episodes + self.shared_expert_episodes < 1 and (
            self.collect == "shared"
        ):
            raise ValueError("collect='shared' needs at least one shared episode")
        if self.shared_noise < 0:
            raise ValueError(f"shared_noise must be >= 0, got {self.shared_noise}")
        if self.beta <= 0:
            raise ValueError(f"beta must be > 0, got {self.beta}")
        for name in ("history_len", "z_dim", "ensemble_size", "hidden_dim", "n_hidden"):
            if getattr(self.model, name) < 1:
                raise ValueError(f"model.{name} must be >= 1, got {getattr(self.model, name)}")
        if not self.model.encoder_hidden or min(self.model.encoder_hidden) < 1:
            raise ValueError(
                "model.encoder_hidden must be one or more widths, each >= 1, got "
                f"{self.model.encoder_hidden!r}"
            )
        for name in (
            "analysis_grid",
            "analysis_episodes",
            "analysis_contexts",
            "kmeans_restarts",
            "heldout_train_episodes",
            "heldout_test_episodes",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")

    # ------------------------------------------------------------------ budget
    def gradient_steps(self, episode_length: int) -> int:
        """Gradient steps a run of this config takes, when every episode lasts ``episode_length``.

        The trainer's schedule: after collection ``i`` (1-based) the data hold
        ``i * episodes_per_iteration * episode_length`` transitions, and each of the
        ``epochs_per_iteration`` epochs takes one pass over them (at least one step), capped at
        ``max_steps_per_epoch``, or exactly ``steps_per_epoch`` steps when that is set.

        Args:
            episode_length: steps per episode, ``FamilySpec.episode_length`` of ``self.env``.
        """
        if episode_length < 1:
            raise ValueError(f"episode_length must be a positive integer, got {episode_length!r}")
        episodes = (
            self.shared_random_episodes + self.shared_expert_episodes
            if self.collect == "shared"
            else self.episodes_per_iteration
        )
        per_iteration = episodes * episode_length
        total = 0
        for i in range(1, self.iterations + 1):
            per_epoch = max(1, i * per_iteration // self.batch_size)
            if self.max_steps_per_epoch is not None:
                per_epoch = min(per_epoch, self.max_steps_per_epoch)
            if self.steps_per_epoch is not None:
                per_epoch = self.steps_per_epoch
            total += per_epoch * self.epochs_per_iteration
        return total

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (tuples become lists), so it compares equal to a reloaded file."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Config:
        """Rebuild and validate a config from :meth:`to_dict`'s output (e.g. ``config.json``)."""
        d = dict(d)
        model = ModelConfig(**{**d.pop("model", {})})
        model.encoder_hidden = tuple(model.encoder_hidden)
        planner_d = dict(d.pop("planner", {}))
        cem = CEMConfig(**planner_d.pop("cem", {}))
        planner = PlannerConfig(cem=cem, **planner_d)
        cfg = cls(model=model, planner=planner, **d)
        cfg.validate()
        return cfg

    def digest(self) -> str:
        """A short hash of the whole configuration (used to name cached runs)."""
        text = json.dumps(self.to_dict(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:12]


def _replace_nested(obj: Any, values: dict[str, Any], prefix: str = "") -> Any:
    names = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(
            f"unknown {type(obj).__name__} field(s) {unknown}; allowed: {sorted(names)}"
        )
    new = {}
    for key, value in values.items():
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            value = _replace_nested(current, value, f"{prefix}{key}.")
        else:
            value = field_value(type(obj), key, value, prefix)
        new[key] = value
    return dataclasses.replace(obj, **new)


def _smoke() -> Config:
    # Seconds per run: tiny networks, two iterations, a short planner. Checks plumbing, not science.
    return Config(
        iterations=2,
        episodes_per_iteration=4,
        epochs_per_iteration=2,
        max_steps_per_epoch=10,
        batch_size=32,
        segments_per_trajectory=8,
        model=ModelConfig(encoder_hidden=(32, 32), ensemble_size=2, hidden_dim=32),
        planner=PlannerConfig(
            horizon=5,
            particles=2,
            cem=CEMConfig(population=16, elites=4, iterations=2),
        ),
        tmcl_warmup_iterations=1,
        eval_episodes_per_setting=1,
        eval_settings=2,
        eval_transitions=200,
        open_loop_horizon=5,
    )


def _book() -> Config:
    # The paper's networks and future segment, fewer iterations and epochs, a lighter planner.
    # 1,540 gradient steps: the learning curves of the study (chapter 5) show the contexts
    # clustering by environment by then. Training takes 1.4 (no_intervention) to 2.7 (CaDM)
    # minutes a run on one core of a 2-core AMD EPYC machine, 8 minutes for the book's six
    # runs two at a time, evaluations included (README: measured on a fresh clone).
    return Config(
        iterations=4,
        episodes_per_iteration=10,
        collect="random",
        epochs_per_iteration=10,
        max_steps_per_epoch=100,
        batch_size=128,
        segments_per_trajectory=8,
        future_length=5,
        # The intervention from 32 states and one random member per step: an unbiased estimate
        # of the full ACDE at about a twentieth of its cost (chapter 3 measures the error).
        acde_states=32,
        acde_members=1,
        tmcl_warmup_iterations=2,
        model=ModelConfig(),
        # Planning dominates the cost of a book run on a CPU: a short horizon and a small
        # population, and two test settings per group instead of all sixteen.
        planner=PlannerConfig(
            horizon=12,
            particles=5,
            cem=CEMConfig(population=32, elites=6, iterations=3),
        ),
        eval_episodes_per_setting=1,
        eval_settings=8,
        eval_transitions=2000,
        open_loop_horizon=20,
        # One thread: these tensors are too small to gain from more, and a fixed count gives the
        # same numbers whether `make book` trains a run in parallel (ria_core.teaching.book_runs) or
        # a chapter trains it (the thread count changes float sums in the last digits).
        threads=1,
    )


STUDY_EPOCHS = 30
"""Epochs of 100 gradient steps in a ``study`` run (chosen from the measured learning curves,
chapter 5)."""


def _study() -> Config:
    # The paper's networks, losses, beta, batch and future segment, with the compute spent on
    # model learning: all data collected with random actions (the study asks what the model
    # and its contexts learn, not how well a planner explores), many gradient steps, no planner.
    return Config(
        iterations=1,
        episodes_per_iteration=40,
        collect="random",
        epochs_per_iteration=STUDY_EPOCHS,
        steps_per_epoch=100,
        batch_size=128,
        segments_per_trajectory=8,
        future_length=5,
        acde_states=32,
        acde_members=1,
        tmcl_warmup_iterations=0,
        model=ModelConfig(),
        eval_returns=False,
        eval_transitions=2000,
        open_loop_horizon=20,
        curve_points=10,
        # Measured on held-out episodes of every test setting and a grid of training ones, 5
        # episodes per analysed setting (the research record, R1, says why).
        measurement="balanced",
        analysis_episodes=5,
        analysis_contexts=10,
        # One thread, whoever runs it: the thread count changes float sums, so it is part of
        # what a run is (ria sweep --jobs does not change it).
        threads=1,
    )


STUDY_FAMILY: dict[str, dict[str, Any]] = {
    "halfcheetah": {"heldout_test_episodes": 2},
    "cripple_halfcheetah": {"heldout_test_episodes": 2},
}
"""The study preset's departures per family: episodes of 1,000 steps afford 2 held-out
episodes per test setting (32,000 transitions on HalfCheetah), not pendulum's 10."""


RETURNS_PLANNER = PlannerConfig(
    horizon=30,
    particles=20,
    cem=CEMConfig(population=50, elites=12, iterations=3, alpha=0.1),
)
"""The ``returns`` preset's planner: the paper's horizon of 30 with 50 candidates and 3 CEM
iterations, 15% of the paper planner's model evaluations per step (19% of its measured
seconds; bench/planner_budget.py, ``bench/results/planner_budget.json``, chapter 6). The
horizon is what the pendulum cannot do without: below 30 the true-dynamics planner loses 12%
(H 25) to 300% (H 10) of its return on the training settings; at 30, fewer candidates and
iterations leave it within about 2% of the paper planner there (this one 1.4% above it, within
one standard error) but lose 12% on the test settings. The paper's planner is the
only budget within 3% on both, at five times this one's cost, which a CPU run cannot afford
(chapter 6 gives the figures): with the true dynamics, this planner's test return is 12%
below the paper planner's, the same planner for every method."""


SHARED_EPOCHS = 50
"""Training epochs over the shared dataset in the ``shared`` preset. A placeholder until the
pilot (results/control_rule.md, rule 6) picks the budget; runs at another budget pass
``--epochs-per-iteration``."""


def _returns() -> Config:
    # Algorithm 1 as the paper runs it, at a budget these CPUs afford: the study's networks,
    # losses, beta, M = 5 and measurement, but iteration 0 collects with random actions and every
    # later one with the MPC agent in freshly drawn training settings, the model training on all
    # data so far. The planner (collection and evaluation) costs most: RETURNS_PLANNER. Every
    # iteration ends with the zero-shot return on the test settings (return_curve), the paper's
    # Figure 4, on fewer points. The pilot's return curves (ria and pets, seed 0, 8 iterations,
    # each point on 4 test settings: `--iterations 8 --curve-settings 4`), read by a
    # rule fixed before they ran, asked for at least 8 iterations (ria still rising); the
    # budget of 20 minutes of one core per run (bench/returns_cost.py) affords 5 with a curve
    # point after iterations 0 and 2 on 4 test settings (one per group), the last point read
    # from the final evaluation on all 16. Chapter 6 states this choice and what it gives up:
    # the table compares the methods after 5 iterations, not at the end of their curves.
    return _study().replace(
        iterations=5,
        episodes_per_iteration=5,
        collect="mpc",
        epochs_per_iteration=6,
        tmcl_warmup_iterations=2,
        planner=copy.deepcopy(RETURNS_PLANNER),  # each config its own, not the constant
        eval_returns=True,
        eval_episodes_per_setting=1,
        return_curve=True,
        curve_settings=4,
        curve_every=2,
        curve_points=0,
    )


def _shared() -> Config:
    # The shared-data returns protocol (issue 39; results/control_rule.md fixes how it is read):
    # the returns preset's networks, losses and planner, but no online collection: every
    # method of a seed trains once on that seed's fixed dataset (ria_core.experiment.shared_data)
    # for SHARED_EPOCHS epochs, then plans zero-shot on all 16 test settings, one episode each.
    return _returns().replace(
        collect="shared",
        iterations=1,
        epochs_per_iteration=SHARED_EPOCHS,
        return_curve=False,
        curve_settings=None,
        curve_every=1,
    )


def _paper() -> Config:
    # The paper's protocol (tables.json: hyperparameters_paper and _reference_code).
    return Config(
        iterations=20,
        episodes_per_iteration=10,
        collect="mpc",
        epochs_per_iteration=50,
        batch_size=128,
        future_length=5,
        model=ModelConfig(),
        # bfloat16 model matmuls where the hardware has them natively (faster batched planning,
        # measured in bench/README.md; candidate returns within 0.3%, tests/test_planning.py),
        # else float32.
        planner=PlannerConfig(
            horizon=30,
            particles=20,
            cem=CEMConfig(population=200, elites=50, iterations=5, alpha=0.1),
            precision="auto",
        ),
        eval_episodes_per_setting=10,
    )


_PRESETS = {
    "smoke": _smoke,
    "book": _book,
    "study": _study,
    "returns": _returns,
    "shared": _shared,
    "paper": _paper,
}
