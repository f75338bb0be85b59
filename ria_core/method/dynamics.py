"""The model wrapper: encoder g, dynamics ensemble f, relational head h and normalisers in one
module, with the interface the trainer, the ACDE and the planner use.

Layers (as mbrl-lib): ``ria_core.method.networks`` holds the networks; this wrapper owns
normalisation and the meaning of inputs and outputs; ``ria_core.planning`` plans with it through the
:class:`ria_core.planning.PlanningModel` protocol.

Spaces: f predicts the *normalised* state difference ``(next_obs - obs - mean) / std`` from the
normalised ``[obs, act]``. The ACDE is measured in that normalised target space, so every state
dimension counts on the same scale.

:class:`DynamicsModel` states what a model gives the trainer, the ACDE and the planner.
:class:`ContextualDynamics` is the single-head model of every method but TMCL, whose
multi-head model, :class:`ria_core.method.tmcl.TMCLDynamics`, overrides what differs;
:func:`ria_core.method.factory.build_dynamics` picks the class for a method.
"""

from __future__ import annotations

import pickle
import re
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import torch
from torch import Tensor, nn

from ria_core.files import DamagedRunError, atomic_write, check_zip
from ria_core.method.config import ModelConfig
from ria_core.method.data import TransitionDataset
from ria_core.method.intervention import PairwiseMeanModel
from ria_core.method.methods import MethodSpec, get_method
from ria_core.method.networks import (
    ContextEncoder,
    GaussianEnsemble,
    Normalizer,
    ProbabilisticEnsemble,
    make_relational_head,
)
from ria_core.planning.scoring import Context, PlanningModel


def history_feature_dim(obs_dim: int, act_dim: int, kind: str) -> int:
    """Width of one encoder input row for a history feature ``kind``."""
    return {"obs_act_delta": 2 * obs_dim + act_dim, "delta_act": obs_dim + act_dim}[kind]


@runtime_checkable
class DynamicsModel(PairwiseMeanModel, PlanningModel, Protocol):
    """What a dynamics model gives the trainer, the ACDE and the planner.

    The ACDE's part is :class:`~ria_core.method.intervention.PairwiseMeanModel` (``pairwise_mean``,
    ``backward_pairwise_mean``), the planner's :class:`~ria_core.planning.PlanningModel`
    (``encode``, ``predict_next_obs``); the rest is the trainer's and the evaluation's. Shapes
    use E = ensemble size and N = rows; predictions are in the normalised state-difference
    space of :meth:`target`.
    """

    obs_dim: int
    act_dim: int
    history_len: int
    method: MethodSpec
    head: nn.Module | None
    """The relational head h (``pairwise_logits(z [B, dz]) -> [B, B]``), or None."""
    backward_model: GaussianEnsemble | None
    """The backward model b(s', a, z) -> s - s', or None."""

    def fit_normalizers(self, dataset: TransitionDataset) -> None:
        """Set the normalisers' statistics from all data so far."""
        ...

    def target(self, obs: Tensor, next_obs: Tensor) -> Tensor:
        """``[N, ds]`` -> ``[N, ds]`` the normalised state difference."""
        ...

    def __call__(self, obs: Tensor, act: Tensor, z: Tensor | None) -> tuple[Tensor, Tensor]:
        """f on the same rows for every member: ``[N, .]`` -> mean, log_var ``[E, N, ds]``."""
        ...

    def regularization(self) -> Tensor:
        """PETS' regulariser of f, a scalar."""
        ...

    def backward(self, next_obs: Tensor, act: Tensor, z: Tensor | None) -> tuple[Tensor, Tensor]:
        """The backward model: ``[N, .]`` -> mean, log_var ``[E, N, ds]`` of ``s - s'``."""
        ...

    def planning_context(self, history: Tensor, params: Tensor | None = None) -> Context:
        """What the planner holds fixed over the horizon, from the real history ``[n, k, .]``
        (and, for the known-parameters control only, the settings' ``params [n, P]``;
        :class:`ria_core.planning.PlanningModel`)."""
        ...

    def per_member(self, t: Tensor) -> Tensor:
        """``[N, ...] -> [E, N, ...]``: the same rows for every member."""
        ...


class ContextualDynamics(nn.Module):
    """Everything a method learns, for one dynamics family: the single-head model.

    Implements :class:`DynamicsModel`. TMCL's multi-head model is
    :class:`ria_core.method.tmcl.TMCLDynamics`, a subclass; build either with
    :func:`ria_core.method.factory.build_dynamics`.

    Args:
        obs_dim: ds. act_dim: da.
        cfg: network sizes.
        method: which parts exist (context encoder, relational head, backward model).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        cfg: ModelConfig,
        method: MethodSpec,
        param_box: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> None:
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.cfg, self.method = cfg, method
        self.ensemble_size = cfg.ensemble_size
        self.history_len = cfg.history_len
        z_injection = method.z_injection or cfg.z_injection
        z_dim = cfg.z_dim if method.uses_context else 0
        feat = history_feature_dim(obs_dim, act_dim, cfg.history_features)
        self.param_box: tuple[list[float], list[float]] | None = None
        if method.knows_parameters:
            # The known-parameters control: z is the setting's parameters, so z_dim is their
            # number and there is nothing to encode.
            if param_box is None:
                raise ValueError(
                    f"method {method.name!r} plans with the known parameters and needs "
                    "param_box=(low, high), the family's training box (FamilySpec.param_box)"
                )
            low, high = (list(map(float, b)) for b in param_box)
            if (
                len(low) != len(high)
                or not low
                or any(h <= lo for lo, h in zip(low, high, strict=False))
            ):
                raise ValueError(f"param_box must be (low, high) with high > low, got {param_box}")
            self.param_box = (low, high)
            z_dim = len(low)
            self.register_buffer("param_low", torch.tensor(low))
            self.register_buffer("param_high", torch.tensor(high))

        self.in_norm = Normalizer(obs_dim + act_dim)
        self.out_norm = Normalizer(obs_dim)
        self.hist_norm = Normalizer(feat)
        self.encoder = (
            ContextEncoder(feat, cfg.history_len, cfg.encoder_hidden, cfg.z_dim)
            if method.uses_context and not method.knows_parameters
            else None
        )
        sizes = dict(
            z_dim=z_dim,
            ensemble_size=cfg.ensemble_size,
            hidden_dim=cfg.hidden_dim,
            n_hidden=cfg.n_hidden,
        )
        z_injection = z_injection if method.uses_context else "none"
        self.dynamics = self.build_dynamics_network(sizes, z_injection)
        self.head = (
            make_relational_head(method.head or cfg.head, cfg.z_dim)
            if method.uses_context and method.relation_positives is not None
            else None
        )
        # b(s', a, z) -> s - s': same shape as f, trained beside it (CaDM; optional for RIA).
        self.backward_model = (
            GaussianEnsemble(obs_dim + act_dim, obs_dim, z_injection=z_injection, **sizes)
            if method.backward
            else None
        )

    def build_dynamics_network(
        self, sizes: dict[str, int], z_injection: str
    ) -> ProbabilisticEnsemble:
        """f: one :class:`~ria_core.method.networks.GaussianEnsemble` (a subclass builds
        another)."""
        if self.method.n_heads != 1:
            raise ValueError(
                f"method {self.method.name!r} has {self.method.n_heads} prediction heads; "
                "ContextualDynamics has one: build it with ria_core.method.factory.build_dynamics"
            )
        ds, da = self.obs_dim, self.act_dim
        return GaussianEnsemble(ds + da, ds, z_injection=z_injection, **sizes)

    # ------------------------------------------------------------------ normalisation
    @torch.no_grad()
    def fit_normalizers(self, dataset: TransitionDataset) -> None:
        """Set the input, target and history statistics from all data so far."""
        f = dataset.flat
        dev = self.in_norm.mean.device
        obs, act, next_obs = (torch.as_tensor(f[k], device=dev) for k in ("obs", "act", "next_obs"))
        self.in_norm.fit(torch.cat([obs, act], dim=-1))
        self.out_norm.fit(next_obs - obs)
        raw = torch.cat([obs, act, next_obs], dim=-1)
        self.hist_norm.fit(self._raw_features(raw))

    def _raw_features(self, rows: Tensor) -> Tensor:
        """Raw history rows ``[..., 2ds + da]`` -> encoder features ``[..., feat]``."""
        ds, da = self.obs_dim, self.act_dim
        obs, act, next_obs = rows[..., :ds], rows[..., ds : ds + da], rows[..., ds + da :]
        if self.cfg.history_features == "delta_act":
            return torch.cat([next_obs - obs, act], dim=-1)
        return torch.cat([obs, act, next_obs - obs], dim=-1)

    def model_input(self, obs: Tensor, act: Tensor) -> Tensor:
        """``[..., ds], [..., da] -> [..., ds + da]`` normalised input of f."""
        return self.in_norm(torch.cat([obs, act], dim=-1))

    def target(self, obs: Tensor, next_obs: Tensor) -> Tensor:
        """``[..., ds] -> [..., ds]`` normalised state difference, the target of f."""
        return self.out_norm(next_obs - obs)

    # ------------------------------------------------------------------ context
    def encode(self, history: Tensor, params: Tensor | None = None) -> Tensor | None:
        """``history [n, k, 2ds + da]`` raw rows (zero before the episode start) -> ``z [n, dz]``.

        Rows that are all zero (before the episode start) stay zero after normalisation, so the
        encoder sees "no data" rather than a normalised fake transition. The known-parameters
        control ignores the history and returns its settings' ``params [n, P]`` scaled so that
        the training box spans [-1, 1] (:meth:`known_context`).
        """
        if self.method.knows_parameters:
            return self.known_context(params)
        if self.encoder is None:
            return None
        valid = (history.abs().sum(dim=-1, keepdim=True) > 0).to(history.dtype)
        feats = self.hist_norm(self._raw_features(history)) * valid
        return self.encoder(feats)

    def known_context(self, params: Tensor | None) -> Tensor:
        """``params [n, P]`` true parameters -> ``z [n, P]`` in [-1, 1] over the training box
        (outside it beyond; test settings lie there)."""
        if params is None:
            raise ValueError(
                f"method {self.method.name!r} takes z from the known parameters, and none were "
                "given: pass params= (a Batch's params, or the planner's set_settings)"
            )
        params = params.to(self.param_low)
        return 2 * (params - self.param_low) / (self.param_high - self.param_low) - 1

    # ------------------------------------------------------------------ dynamics
    def per_member(self, t: Tensor) -> Tensor:
        """``[N, ...] -> [E, N, ...]``: the same rows for every member (a view, no copy)."""
        return t.unsqueeze(0).expand(self.ensemble_size, *t.shape)

    def _per_member(self, t: Tensor | None) -> Tensor | None:
        return None if t is None else self.per_member(t)

    def forward(self, obs: Tensor, act: Tensor, z: Tensor | None) -> tuple[Tensor, Tensor]:
        """Every member on the same rows: ``[N, .]`` -> mean, log_var ``[E, N, ds]``
        (normalised state-difference space)."""
        x = self.per_member(self.model_input(obs, act))
        return self.dynamics(x, self._per_member(z))

    def backward(self, next_obs: Tensor, act: Tensor, z: Tensor | None) -> tuple[Tensor, Tensor]:
        """The backward model b(s', a, z) on the same rows for every member: ``[N, .]`` ->
        mean, log_var ``[E, N, ds]`` of the normalised ``s - s'``."""
        if self.backward_model is None:
            raise ValueError(f"method {self.method.name!r} has no backward model")
        x = self.per_member(self.model_input(next_obs, act))
        return self.backward_model(x, self._per_member(z))

    def regularization(self) -> Tensor:
        """PETS' regulariser of f, a scalar (``ProbabilisticEnsemble.regularization``)."""
        return self.dynamics.regularization()

    def planning_context(self, history: Tensor, params: Tensor | None = None) -> Context:
        """What the planner holds fixed over the horizon: z (:meth:`encode`)."""
        return self.encode(history, params)

    def pairwise_mean(
        self, obs: Tensor, act: Tensor, z: Tensor, members: Tensor | None = None
    ) -> Tensor:
        """Mean for every (state i, context j): ``obs [S, ds], z [B, dz] -> [E, S, B, ds]``
        (``[M, S, B, ds]`` for the ``M`` member indices in ``members``)."""
        return self._pairwise(self.dynamics, self.model_input(obs, act), z, members)

    def backward_pairwise_mean(
        self, next_obs: Tensor, act: Tensor, z: Tensor, members: Tensor | None = None
    ) -> Tensor:
        """As :meth:`pairwise_mean` for the backward model b(s', a, z_j): ``[E, S, B, ds]``."""
        if self.backward_model is None:
            raise ValueError(f"method {self.method.name!r} has no backward model")
        return self._pairwise(self.backward_model, self.model_input(next_obs, act), z, members)

    def _pairwise(
        self, net: GaussianEnsemble, x: Tensor, z: Tensor, members: Tensor | None
    ) -> Tensor:
        if members is None:
            return net.pairwise_mean(self.per_member(x), self.per_member(z))
        n = len(members)
        return net.pairwise_mean(
            x.unsqueeze(0).expand(n, -1, -1), z.unsqueeze(0).expand(n, -1, -1), members
        )

    def mean_fn(self, obs: Tensor, act: Tensor, z: Tensor) -> Tensor:
        """Row-wise predicted mean averaged over members (and TMCL heads), ``[N, .] -> [N, ds]``
        (the ``mean_fn`` of :func:`ria_core.method.intervention.acde`)."""
        mean, _ = self.forward(obs, act, z)
        return mean.mean(dim=0)

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Context, sample: bool = False
    ) -> Tensor:
        """PlanningModel: ``obs [E, M, ds], act [E, M, da], z [E, M, dz]`` -> ``[E, M, ds]``."""
        mean, log_var = self.dynamics(self.model_input(obs, act), z)
        return self.next_obs_from(obs, mean, log_var, sample)

    def next_obs_from(self, obs: Tensor, mean: Tensor, log_var: Tensor, sample: bool) -> Tensor:
        """The next observation ``[..., ds]`` from f's Gaussian of the normalised difference:
        its mean, or a draw from it with ``sample``."""
        if sample:
            mean = mean + torch.randn_like(mean) * (0.5 * log_var).exp()
        return obs + self.out_norm.denormalize(mean)

    # ------------------------------------------------------------------ persistence
    def constructor_args(self) -> dict[str, Any]:
        """What :meth:`load` rebuilds the model from (numbers and strings only)."""
        return {
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "cfg": asdict(self.cfg),
            "method": self.method.name,
            **({"param_box": self.param_box} if self.param_box is not None else {}),
        }

    def save(self, path: str | Path) -> None:
        """Write the weights, normalisers and constructor arguments to ``path`` (atomically:
        ``path`` holds the old checkpoint or the new one, never part of one)."""
        with atomic_write(path, "wb") as fh:
            torch.save({"args": self.constructor_args(), "state": self.state_dict()}, fh)

    @classmethod
    def load(cls, path: str | Path, map_location: str | torch.device = "cpu") -> ContextualDynamics:
        """Rebuild the model saved at ``path`` (:func:`read_checkpoint`: no code from the file
        runs), as this class; :func:`ria_core.method.factory.load_model` picks the class itself."""
        return cls.from_checkpoint(read_checkpoint(path, map_location), path)

    @classmethod
    def from_checkpoint(cls, blob: dict[str, Any], path: str | Path) -> ContextualDynamics:
        """The model of a checkpoint read by :func:`read_checkpoint` from ``path`` (named in
        errors). :class:`DamagedRunError` for one that is not a checkpoint of this class."""
        try:
            args = blob["args"]
            cfg = dict(args["cfg"], encoder_hidden=tuple(args["cfg"]["encoder_hidden"]))
            model = cls(
                args["obs_dim"],
                args["act_dim"],
                ModelConfig(**cfg),
                get_method(args["method"]),
                param_box=args.get("param_box"),
            )
            model.load_state_dict(blob["state"])
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            raise DamagedRunError(path, f"not a ria_core checkpoint ({err})") from None
        return model


def read_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The dict a model's :meth:`ContextualDynamics.save` wrote, running no code from the file.

    The checkpoint holds only dicts of numbers, strings and tensors, so it is read with
    ``weights_only=True``: a pickle that names any other object (a function to call on load,
    say) is refused before anything in it runs. Raises :class:`DamagedRunError` (one line) for
    such a file and for a truncated or corrupted one.
    """
    path = Path(path)
    check_zip(path)  # torch.load does not check the checksums of the tensors
    try:
        blob = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as err:
        found = re.search(r"Unsupported global: GLOBAL (\S+)", str(err))
        what = f" ({found.group(1)})" if found else ""
        raise DamagedRunError(
            path,
            f"refused: its pickle holds code or objects{what}, not only tensors, numbers "
            "and strings, and nothing in it was run",
        ) from None
    except (RuntimeError, OSError, EOFError, ValueError) as err:
        raise DamagedRunError(path, f"truncated or corrupted checkpoint ({err})") from None
    if not isinstance(blob, dict):
        raise DamagedRunError(path, "not a ria_core checkpoint (no dict)")
    return blob


def checkpoint_method(blob: dict[str, Any], path: str | Path) -> MethodSpec:
    """The method a checkpoint read by :func:`read_checkpoint` was trained with."""
    try:
        return get_method(blob["args"]["method"])
    except (KeyError, TypeError, ValueError) as err:
        raise DamagedRunError(path, f"not a ria_core checkpoint ({err})") from None
