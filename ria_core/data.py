"""Trajectories, the replay dataset, history windows and the batch sampler.

A sample is one transition ``(obs, act, next_obs)`` at time t of a trajectory, together with the
*history window* tau_{t-k:t-1}: the k raw transitions before t, each row ``[obs, act, next_obs]``,
zero rows before the episode start. The sampler builds batches of several samples from each of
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
        obs: ``[B, ds]``; act: ``[B, da]``; next_obs: ``[B, ds]``.
        history: ``[B, k, 2*ds + da]`` raw history windows (zero rows before the episode start).
        traj: ``[B]`` index of each sample's trajectory in the dataset.
        env_id: ``[B]`` true environment id (evaluation and the oracle only).
    """

    obs: Tensor
    act: Tensor
    next_obs: Tensor
    history: Tensor
    traj: Tensor
    env_id: Tensor

    def same_trajectory(self) -> Tensor:
        """``[B, B]`` bool: True where two samples come from the same trajectory."""
        return self.traj[:, None] == self.traj[None, :]

    def same_environment(self) -> Tensor:
        """``[B, B]`` bool: True where two samples come from the same environment setting."""
        return self.env_id[:, None] == self.env_id[None, :]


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
    def flat(self) -> dict[str, np.ndarray]:
        """Concatenated arrays: obs, act, next_obs ``[N, .]``, rows ``[N, 2ds + da]`` (the three
        side by side, what a history window holds), traj, env_id, t ``[N]``."""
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
            }
            f = self._flat
            f["rows"] = np.concatenate([f["obs"], f["act"], f["next_obs"]], axis=1)
        return self._flat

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

    def batch(self, index: np.ndarray, device: torch.device | str = "cpu") -> Batch:
        """The samples at flat ``index [B]`` as a :class:`Batch`."""
        f = self.flat

        def as_t(x: np.ndarray) -> Tensor:
            return torch.as_tensor(x, device=device)

        return Batch(
            obs=as_t(f["obs"][index]),
            act=as_t(f["act"][index]),
            next_obs=as_t(f["next_obs"][index]),
            history=as_t(self.history(index).astype(np.float32)),
            traj=as_t(f["traj"][index]),
            env_id=as_t(f["env_id"][index]),
        )

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        """Write every trajectory to one ``.npz`` file."""
        arrays: dict[str, np.ndarray] = {}
        for i, t in enumerate(self.trajectories):
            for name in ("obs", "act", "next_obs", "rew"):
                arrays[f"{i}/{name}"] = getattr(t, name)
        meta = [
            {"params": t.params, "env_id": int(t.env_id), "split": t.split}
            for t in self.trajectories
        ]
        arrays["meta"] = np.array(repr(meta))
        arrays["history_len"] = np.array(self.history_len)
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> TransitionDataset:
        import ast

        with np.load(path) as z:
            meta = ast.literal_eval(str(z["meta"]))
            ds = cls(history_len=int(z["history_len"]))
            ds.add(
                [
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
            )
        return ds


class SegmentSampler:
    """Batches of ``batch_size`` samples: ``per_trajectory`` random steps from each of
    ``batch_size // per_trajectory`` distinct trajectories.

    An epoch visits about as many samples as the dataset holds; trajectories are drawn without
    replacement within a batch, steps without replacement within a trajectory.
    """

    def __init__(
        self,
        dataset: TransitionDataset,
        batch_size: int,
        per_trajectory: int,
        rng: np.random.Generator,
    ) -> None:
        if batch_size % per_trajectory:
            raise ValueError(
                f"batch_size={batch_size} must be a multiple of per_trajectory={per_trajectory}"
            )
        self.dataset = dataset
        self.batch_size = batch_size
        self.per_trajectory = per_trajectory
        self.rng = rng

    def sample_index(self) -> np.ndarray:
        """Flat indices ``[batch_size]`` of one batch."""
        ds = self.dataset
        f = ds.flat
        n_traj = self.batch_size // self.per_trajectory
        lengths = np.array([len(t) for t in ds.trajectories])
        replace = n_traj > ds.n_trajectories
        trajs = self.rng.choice(ds.n_trajectories, size=n_traj, replace=replace)
        steps = [
            self.rng.choice(lengths[i], size=self.per_trajectory, replace=False) for i in trajs
        ]
        return (f["offset"][trajs][:, None] + np.stack(steps)).reshape(-1)

    def epoch(self, max_steps: int | None = None) -> Iterator[np.ndarray]:
        """Yield the flat indices of each batch of one epoch."""
        n = max(1, len(self.dataset) // self.batch_size)
        if max_steps is not None:
            n = min(n, max_steps)
        for _ in range(n):
            yield self.sample_index()
