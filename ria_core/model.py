"""The model wrapper: encoder g, dynamics ensemble f, relational head h and normalisers in one
module, with the interface the trainer and the planner use.

Layers (as mbrl-lib): ``ria_core.models`` holds the networks; this wrapper owns normalisation and
the meaning of inputs and outputs; ``ria_core.planning`` plans with it through the
:class:`ria_core.planning.mpc.PlanningModel` protocol.

Spaces: f predicts the *normalised* state difference ``(next_obs - obs - mean) / std`` from the
normalised ``[obs, act]``. The ACDE is measured in that normalised target space, so every state
dimension counts on the same scale.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from ria_core import tmcl
from ria_core.config import ModelConfig
from ria_core.data import TransitionDataset
from ria_core.files import DamagedRunError, atomic_write, check_zip
from ria_core.methods import MethodSpec
from ria_core.models import ContextEncoder, GaussianEnsemble, Normalizer, make_relational_head
from ria_core.models.multihead import MultiHeadGaussianEnsemble


def history_feature_dim(obs_dim: int, act_dim: int, kind: str) -> int:
    """Width of one encoder input row for a history feature ``kind``."""
    return {"obs_act_delta": 2 * obs_dim + act_dim, "delta_act": obs_dim + act_dim}[kind]


class ContextualDynamics(nn.Module):
    """Everything a method learns, for one dynamics family.

    Args:
        obs_dim: ds. act_dim: da.
        cfg: network sizes.
        method: which parts exist (context encoder, relational head, backward model).
    """

    def __init__(self, obs_dim: int, act_dim: int, cfg: ModelConfig, method: MethodSpec) -> None:
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.cfg, self.method = cfg, method
        self.ensemble_size = cfg.ensemble_size
        self.history_len = cfg.history_len
        z_injection = method.z_injection or cfg.z_injection
        z_dim = cfg.z_dim if method.uses_context else 0
        feat = history_feature_dim(obs_dim, act_dim, cfg.history_features)

        self.in_norm = Normalizer(obs_dim + act_dim)
        self.out_norm = Normalizer(obs_dim)
        self.hist_norm = Normalizer(feat)
        self.encoder = (
            ContextEncoder(feat, cfg.history_len, cfg.encoder_hidden, cfg.z_dim)
            if method.uses_context
            else None
        )
        self.is_multihead = method.n_heads > 1
        sizes = dict(
            z_dim=z_dim,
            ensemble_size=cfg.ensemble_size,
            hidden_dim=cfg.hidden_dim,
            n_hidden=cfg.n_hidden,
        )
        z_injection = z_injection if method.uses_context else "none"
        if self.is_multihead:
            self.dynamics = MultiHeadGaussianEnsemble(
                obs_dim + act_dim, obs_dim, n_heads=method.n_heads, **sizes
            )
        else:
            self.dynamics = GaussianEnsemble(
                obs_dim + act_dim, obs_dim, z_injection=z_injection, **sizes
            )
        self.head = (
            make_relational_head(method.head or cfg.head, cfg.z_dim)
            if method.uses_context and method.relation != "none"
            else None
        )
        # b(s', a, z) -> s - s': same shape as f, trained beside it (CaDM; optional for RIA).
        self.backward_model = (
            GaussianEnsemble(obs_dim + act_dim, obs_dim, z_injection=z_injection, **sizes)
            if method.backward_weight > 0
            else None
        )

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
    def encode(self, history: Tensor) -> Tensor | None:
        """``history [n, k, 2ds + da]`` raw rows (zero before the episode start) -> ``z [n, dz]``.

        Rows that are all zero (before the episode start) stay zero after normalisation, so the
        encoder sees "no data" rather than a normalised fake transition.
        """
        if self.encoder is None:
            return None
        valid = (history.abs().sum(dim=-1, keepdim=True) > 0).to(history.dtype)
        feats = self.hist_norm(self._raw_features(history)) * valid
        return self.encoder(feats)

    # ------------------------------------------------------------------ dynamics
    def _expand(self, t: Tensor | None) -> Tensor | None:
        """``[N, f] -> [E, N, f]`` (the same rows for every member)."""
        return None if t is None else t.unsqueeze(0).expand(self.ensemble_size, -1, -1)

    def forward(
        self, obs: Tensor, act: Tensor, z: Tensor | None, head: Tensor | int | None = None
    ) -> tuple[Tensor, Tensor]:
        """Every member on the same rows: ``[N, .]`` -> mean, log_var ``[E, N, ds]``
        (normalised state-difference space). ``head`` picks TMCL heads per row (None: the mean
        over heads); single-head models ignore it."""
        x, zz = self._expand(self.model_input(obs, act)), self._expand(z)
        return self.dynamics(x, zz, head) if self.is_multihead else self.dynamics(x, zz)

    def forward_all(self, obs: Tensor, act: Tensor, z: Tensor | None) -> tuple[Tensor, Tensor]:
        """TMCL: every head, ``[N, .]`` -> mean, log_var ``[E, H, N, ds]``."""
        return self.dynamics.forward_all(self._expand(self.model_input(obs, act)), self._expand(z))

    def head_predictor(
        self, obs: Tensor, act: Tensor, next_obs: Tensor, z: Tensor | None
    ) -> tuple[Tensor, Tensor]:
        """A :data:`ria_core.tmcl.HeadPredictor`: all heads' means and the normalised target."""
        mean_all, _ = self.forward_all(obs, act, z)
        return mean_all, self.target(obs, next_obs)

    def planning_context(self, history: Tensor) -> Tensor | None:
        """What the planner holds fixed over the horizon: z, and for TMCL the chosen head as a
        last column (the adapted head, or the mean-over-heads marker without adaptation)."""
        z = self.encode(history)
        if not self.is_multihead:
            return z
        heads = tmcl.select_heads(
            self.head_predictor,
            history,
            self.obs_dim,
            self.act_dim,
            z,
            adapt=self.method.adapt_heads,
        )
        return torch.cat([z, heads.to(z.dtype).unsqueeze(-1)], dim=-1)

    def pairwise_mean(
        self, obs: Tensor, act: Tensor, z: Tensor, members: Tensor | None = None
    ) -> Tensor:
        """Mean for every (state i, context j): ``obs [S, ds], z [B, dz] -> [E, S, B, ds]``
        (``[M, S, B, ds]`` for the ``M`` member indices in ``members``)."""
        if self.is_multihead:
            # No fast path for TMCL: tile the pairs through the mean over heads.
            n_s, n_b = len(obs), len(z)
            mean = self.mean_fn(
                obs.repeat_interleave(n_b, 0), act.repeat_interleave(n_b, 0), z.repeat(n_s, 1)
            )
            return mean.reshape(1, n_s, n_b, -1)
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
            return net.pairwise_mean(self._expand(x), self._expand(z))
        n = len(members)
        return net.pairwise_mean(
            x.unsqueeze(0).expand(n, -1, -1), z.unsqueeze(0).expand(n, -1, -1), members
        )

    def mean_fn(self, obs: Tensor, act: Tensor, z: Tensor) -> Tensor:
        """Row-wise predicted mean averaged over members (and TMCL heads), ``[N, .] -> [N, ds]``
        (for ``acde``)."""
        mean, _ = self.forward(obs, act, z)
        return mean.mean(dim=0)

    def predict_next_obs(
        self, obs: Tensor, act: Tensor, z: Tensor | None, sample: bool = False
    ) -> Tensor:
        """PlanningModel: ``obs [E, M, ds], act [E, M, da], z [E, M, dz]`` -> ``[E, M, ds]``.

        For TMCL, z carries the head as a last column (see :meth:`planning_context`)."""
        x = self.model_input(obs, act)
        if self.is_multihead:
            # The planner lays out the same rows for every member, so member 0's column is [M].
            z, head = z[..., :-1], z[0, :, -1].long()
            mean, log_var = self.dynamics(x, z, head)
        else:
            mean, log_var = self.dynamics(x, z)
        if sample:
            mean = mean + torch.randn_like(mean) * (0.5 * log_var).exp()
        return obs + self.out_norm.denormalize(mean)

    # ------------------------------------------------------------------ persistence
    def constructor_args(self) -> dict[str, Any]:
        from dataclasses import asdict

        return {
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "cfg": asdict(self.cfg),
            "method": self.method.name,
        }

    def save(self, path: str | Path) -> None:
        """Write the weights, normalisers and constructor arguments to ``path`` (atomically:
        ``path`` holds the old checkpoint or the new one, never part of one)."""
        with atomic_write(path, "wb") as fh:
            torch.save({"args": self.constructor_args(), "state": self.state_dict()}, fh)

    @classmethod
    def load(cls, path: str | Path, map_location: str | torch.device = "cpu") -> ContextualDynamics:
        """Rebuild the model saved at ``path``, running no code from the file.

        The checkpoint holds only dicts of numbers, strings and tensors, so it is read with
        ``weights_only=True``: a pickle that names any other object (a function to call on
        load, say) is refused before anything in it runs. Raises :class:`DamagedRunError` (one
        line) for such a file and for a truncated or corrupted one.
        """
        from ria_core.methods import get_method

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
        try:
            args = blob["args"]
            cfg = dict(args["cfg"], encoder_hidden=tuple(args["cfg"]["encoder_hidden"]))
            model = cls(
                args["obs_dim"], args["act_dim"], ModelConfig(**cfg), get_method(args["method"])
            )
            model.load_state_dict(blob["state"])
        except (KeyError, TypeError, ValueError, RuntimeError) as err:
            raise DamagedRunError(path, f"not a ria_core checkpoint ({err})") from None
        return model
