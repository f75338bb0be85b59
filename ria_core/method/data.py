"""Trajectories, the replay dataset, history windows and the batch sampler.

A sample is one transition ``(obs, act, next_obs)`` at time t of a trajectory, together with the
*history window* tau_{t-k:t-1}: the k raw transitions before t, each row ``[obs, act, next_obs]``,
zero rows before the episode start, and the *future segment* tau_{t:t+M-1}: the M transitions
from t on (Algorithm 1's tau_{t:M}; M = ``future_length``). The one context encoded from the
window must predict all M of them, so it cannot lean on what is local to the window.

The sampler builds batches of several samples from each of
a few trajectories, so every sample has same-trajectory positives for the relation loss (the
authors' code formed positives only by chance).

The environment id of each trajectory is stored for evaluation and for the ``true_label`` oracle
only; RIA itself never reads it.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from ria_core.files import DamagedRunError, atomic_write, check_zip


@dataclass
class Trajectory:
    """One episode in one concrete parameter setting.

    Attributes:
        obs: ``[T, ds]`` observations s_t.
        act: ``[T, da]`` actions a_t (as sent to the environment).
        next_obs: ``[T, ds]`` observations s_{t+1}.
        rew: ``[T]`` rewards r_t.
        params: the parameter setting, e.g. ``{"mass": 0.8, "length": 1.1}``.
        env_id: index of that setting in ``spec.settings(split)``.
        split: ``"train"`` or ``"test"``.
    """

    obs: np.ndarray
    act: np.ndarray
    next_obs: np.ndarray
    rew: np.ndarray
    params: dict[str, float]
    env_id: int
    split: str

    def __len__(self) -> int:
        return len(self.obs)

    @property
    def episode_return(self) -> float:
        return float(self.rew.sum())


@dataclass
class Batch:
    """A mini-batch of B samples (torch tensors on one device).

    Attributes:
        obs: ``[B, ds]``; act: ``[B, da]``; next_obs: ``[B, ds]``: the transition at t, right
            after the history window.
        history: ``[B, k, 2*ds + da]`` raw history windows (zero rows before the episode start).
        traj: ``[B]`` index of each sample's trajectory in the dataset.
        env_id: ``[B]`` true environment id (evaluation and the oracle only).
        future_obs, future_act, future_next_obs: ``[B, M, .]``, the transitions t ... t+M-1 of
            the same trajectory (``future_obs[:, 0] == obs``); None when not gathered.
        params: ``[B, P]`` the true parameters of each sample's setting, in the dataset's
            :attr:`TransitionDataset.param_names` order (the known-parameters control's z,
            before scaling; no other method reads it).
    """

    obs: Tensor
    act: Tensor
    next_obs: Tensor
    history: Tensor
    traj: Tensor
    env_id: Tensor
    future_obs: Tensor | None = None
    future_act: Tensor | None = None
    future_next_obs: Tensor | None = None
    params: Tensor | None = None

    @property
    def future_length(self) -> int:
        """M, the transitions each context predicts (1 when no future segment was gathered)."""
        return 1 if self.future_obs is None else self.future_obs.shape[1]

    def future_rows(self) -> tuple[Tensor, Tensor, Tensor]:
        """The future segments flattened, sample-major: ``obs, act, next_obs [B*M, .]``; row
        ``b * M + m`` is transition t+m of sample b (the row order of
        ``z.repeat_interleave(M, 0)``)."""
        if self.future_obs is None:
            return self.obs, self.act, self.next_obs
        return (
            self.future_obs.flatten(0, 1),
            self.future_act.flatten(0, 1),
            self.future_next_obs.flatten(0, 1),
        )

    def same_trajectory(self) -> Tensor:
        """``[B, B]`` bool: True where two samples come from the same trajectory."""
        return self.traj[:, None] == self.traj[None, :]

    def same_environment(self) -> Tensor:
        """``[B, B]`` bool: True where two samples come from the same environment setting."""
        return self.env_id[:, None] == self.env_id[None, :]

    def same(self, kind: str) -> Tensor:
        """``[B, B]`` bool: :meth:`same_trajectory` for ``"trajectory"``,
        :meth:`same_environment` for ``"environment"`` (a method's
        :data:`~ria_core.method.methods.PairKind`)."""
        if kind == "trajectory":
            return self.same_trajectory()
        if kind == "environment":
            return self.same_environment()
        raise ValueError(f"pairs must be 'trajectory' or 'environment', got {kind!r}")


class TransitionDataset:
    """All transitions collected so far, stored flat, with per-trajectory offsets."""

    def __init__(self, history_len: int = 10) -> None:
        self.history_len = history_len
        self.trajectories: list[Trajectory] = []
        self._flat: dict[str, np.ndarray] | None = None

    def add(self, trajectories: Sequence[Trajectory]) -> None:
        """Append trajectories (all must have the same obs/act dims)."""
        self.trajectories.extend(trajectories)
        self._flat = None

    def __len__(self) -> int:
        return sum(len(t) for t in self.trajectories)

    @property
    def n_trajectories(self) -> int:
        return len(self.trajectories)

    @property
    def param_names(self) -> tuple[str, ...]:
        """The parameter names of the settings, in the order of the first trajectory's
        ``params`` (ValueError if the trajectories disagree on them)."""
        if not self.trajectories:
            raise ValueError("the dataset is empty: add trajectories first")
        names = tuple(self.trajectories[0].params)
        for t in self.trajectories:
            if tuple(t.params) != names:
                raise ValueError(
                    f"trajectories disagree on their parameters: {names} against {tuple(t.params)}"
                )
        return names

    @property
    def flat(self) -> dict[str, np.ndarray]:
        """Concatenated arrays: obs, act, next_obs ``[N, .]``, rows ``[N, 2ds + da]`` (the three
        side by side, what a history window holds), traj, env_id, t ``[N]``, params ``[N, P]``
        (outside :meth:`digest`, which stored runs keep)."""
        if self._flat is None:
            if not self.trajectories:
                raise ValueError("the dataset is empty: add trajectories first")
            trajs = self.trajectories
            self._flat = {
                "obs": np.concatenate([t.obs for t in trajs]).astype(np.float32),
                "act": np.concatenate([t.act for t in trajs]).astype(np.float32),
                "next_obs": np.concatenate([t.next_obs for t in trajs]).astype(np.float32),
                "traj": np.concatenate([np.full(len(t), i) for i, t in enumerate(trajs)]),
                "env_id": np.concatenate([np.full(len(t), t.env_id) for t in trajs]),
                "t": np.concatenate([np.arange(len(t)) for t in trajs]),
                "offset": np.cumsum([0] + [len(t) for t in trajs])[:-1],
                "params": np.concatenate(
                    [
                        np.tile(
                            np.array([t.params[k] for k in self.param_names], np.float32),
                            (len(t), 1),
                        )
                        for t in trajs
                    ]
                ),
            }
            f = self._flat
            f["rows"] = np.concatenate([f["obs"], f["act"], f["next_obs"]], axis=1)
        return self._flat

    def digest(self) -> str:
        """A SHA-256 (first 16 hex digits) of every transition and its setting, in order: two
        runs trained on the same data have the same digest, whatever else differs."""
        import hashlib

        h = hashlib.sha256()
        f = self.flat
        for key in ("obs", "act", "next_obs", "env_id", "offset"):
            h.update(key.encode())
            h.update(np.ascontiguousarray(f[key]).tobytes())
        return h.hexdigest()[:16]

    def history(self, index: np.ndarray) -> np.ndarray:
        """Raw history windows of the samples at flat ``index [B]`` -> ``[B, k, 2*ds + da]``.

        Row j of a window is the transition at time ``t - k + j``; rows before the episode start
        are zero. Gathered on the fly from the flat arrays, so no ``[N, k, .]`` copy is stored.
        """
        f, k = self.flat, self.history_len
        steps = f["t"][index][:, None] - k + np.arange(k)[None, :]  # [B, k] times in the episode
        valid = steps >= 0
        flat_idx = np.where(valid, index[:, None] - k + np.arange(k)[None, :], 0)
        return f["rows"][flat_idx] * valid[..., None]

    def batch(
        self,
        index: np.ndarray,
        device: torch.device | str | None = None,
        future_length: int | None = None,
    ) -> Batch:
        """The samples at flat ``index [B]`` as a :class:`Batch` on ``device`` (None: torch's
        default device; callers that feed a model pass the model's device).

        With ``future_length`` M, also gather each sample's future segment (transitions
        t ... t+M-1); every sample must have M transitions left in its trajectory
        (:class:`SegmentSampler` draws only such steps).
        """
        f = self.flat
        index = np.asarray(index)

        def as_t(x: np.ndarray) -> Tensor:
            return torch.as_tensor(x, device=device)

        out = Batch(
            obs=as_t(f["obs"][index]),
            act=as_t(f["act"][index]),
            next_obs=as_t(f["next_obs"][index]),
            history=as_t(self.history(index).astype(np.float32)),
            traj=as_t(f["traj"][index]),
            env_id=as_t(f["env_id"][index]),
            params=as_t(f["params"][index]),
        )
        if future_length is not None:
            if future_length < 1:
                raise ValueError(f"future_length must be >= 1, got {future_length}")
            fut = index[:, None] + np.arange(future_length)[None, :]  # [B, M]
            lengths = np.array([len(t) for t in self.trajectories])
            left = lengths[f["traj"][index]] - f["t"][index]  # transitions from t to the end
            short = np.flatnonzero(left < future_length)
            if len(short):
                i = int(index[short[0]])
                raise ValueError(
                    f"sample {i} (step {int(f['t'][i])} of a trajectory of "
                    f"{int(lengths[f['traj'][i]])}) has only {int(left[short[0]])} transitions "
                    f"left, fewer than future_length={future_length}"
                )
            out.future_obs = as_t(f["obs"][fut])
            out.future_act = as_t(f["act"][fut])
            out.future_next_obs = as_t(f["next_obs"][fut])
        return out

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        """Write every trajectory to one ``.npz`` file (atomically; ``.npz`` is appended to a
        name without it, as :func:`numpy.savez` does)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        arrays: dict[str, np.ndarray] = {}
        for i, t in enumerate(self.trajectories):
            for name in ("obs", "act", "next_obs", "rew"):
                arrays[f"{i}/{name}"] = getattr(t, name)
        meta = [
            {"params": t.params, "env_id": int(t.env_id), "split": t.split}
            for t in self.trajectories
        ]
        # A string (read back with ast.literal_eval), not an object array: loading then needs
        # no pickle.
        arrays["meta"] = np.array(repr(meta))
        arrays["history_len"] = np.array(self.history_len)
        with atomic_write(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> TransitionDataset:
        """Read a file written by :meth:`save`, running no code from it (``allow_pickle=False``;
        the metadata is parsed with :func:`ast.literal_eval`, which only reads literals).

        Raises :class:`DamagedRunError` (one line) for a truncated or corrupted file.
        """
        import ast

        path = Path(path)
        check_zip(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = ast.literal_eval(str(z["meta"]))
                trajectories = [
                    Trajectory(
                        obs=z[f"{i}/obs"],
                        act=z[f"{i}/act"],
                        next_obs=z[f"{i}/next_obs"],
                        rew=z[f"{i}/rew"],
                        params=m["params"],
                        env_id=m["env_id"],
                        split=m["split"],
                    )
                    for i, m in enumerate(meta)
                ]
                ds = cls(history_len=int(z["history_len"]))
            ds.add(trajectories)
        except (KeyError, TypeError, ValueError, SyntaxError, OSError, EOFError) as err:
            # ValueError covers a pickled array, which allow_pickle=False refuses to load.
            raise DamagedRunError(path, f"truncated or corrupted data file ({err})") from None
        return ds


class SegmentSampler:
    """Batches of ``batch_size`` samples: ``per_trajectory`` random steps from each of
    ``batch_size // per_trajectory`` distinct trajectories.

    An epoch visits about as many samples as the dataset holds; trajectories are drawn without
    replacement within a batch, steps without replacement within a trajectory. Only steps with
    ``future_length`` transitions left are drawn (with ``future_length=1``, every step).
    """

    def __init__(
        self,
        dataset: TransitionDataset,
        batch_size: int,
        per_trajectory: int,
        rng: np.random.Generator,
        future_length: int = 1,
    ) -> None:
        if batch_size % per_trajectory:
            raise ValueError(
                f"batch_size={batch_size} must be a multiple of per_trajectory={per_trajectory}"
            )
        if future_length < 1:
            raise ValueError(f"future_length must be >= 1, got {future_length}")
        self.dataset = dataset
        self.batch_size = batch_size
        self.per_trajectory = per_trajectory
        self.rng = rng
        self.future_length = future_length

    def sample_index(self) -> np.ndarray:
        """Flat indices ``[batch_size]`` of one batch."""
        ds = self.dataset
        f = ds.flat
        n_traj = self.batch_size // self.per_trajectory
        # Start steps with a whole future segment left: T - M + 1 of them per trajectory.
        lengths = np.array([len(t) for t in ds.trajectories]) - (self.future_length - 1)
        if (lengths < self.per_trajectory).any():
            raise ValueError(
                f"a trajectory of {int(lengths.min()) + self.future_length - 1} steps has fewer "
                f"than per_trajectory={self.per_trajectory} start steps with "
                f"future_length={self.future_length} transitions left"
            )
        replace = n_traj > ds.n_trajectories
        trajs = self.rng.choice(ds.n_trajectories, size=n_traj, replace=replace)
        steps = [
            self.rng.choice(lengths[i], size=self.per_trajectory, replace=False) for i in trajs
        ]
        return (f["offset"][trajs][:, None] + np.stack(steps)).reshape(-1)

    def epoch(self, max_steps: int | None = None, steps: int | None = None) -> Iterator[np.ndarray]:
        """Yield the flat indices of each batch of one epoch: ``steps`` batches when given,
        else one pass over the data (``len // batch_size`` batches) capped at ``max_steps``."""
        n = max(1, len(self.dataset) // self.batch_size)
        if max_steps is not None:
            n = min(n, max_steps)
        if steps is not None:
            n = steps
        for _ in range(n):
            yield self.sample_index()
