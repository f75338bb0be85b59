"""Collect the learned contexts z_hat of a trained model, with their true environments.

The paper clusters z_hat by environment but does not say which environments or how many
contexts per episode. We make that explicit: :func:`analysis_settings` picks a few training
settings spread over the training list plus one test setting per test group, and
:func:`collect_contexts` rolls out episodes there and encodes the history window at evenly
spaced steps of each episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ria_core.envs import get_family
from ria_core.method.data import TransitionDataset
from ria_core.method.rollout import HELDOUT_SEEDS, RandomPolicy, collect


@dataclass
class Contexts:
    """Contexts with their ground truth; unpacks as ``Z, labels, params = contexts``.

    Attributes:
        Z: ``[N, dz]`` context vectors z_hat.
        labels: ``[N]`` integer environment label (train settings keep their env id; test
            settings are offset by the number of train settings, so the two never collide).
        params: ``[N, p]`` true parameters, columns in ``param_names`` order.
        traj_ids: ``[N]`` which episode each context came from.
        is_test: ``[N]`` bool, True for contexts from test settings.
        param_names: names of the ``params`` columns.
        names: label -> readable setting name, e.g. ``"train mass=0.75 length=1.0"``.
    """

    Z: np.ndarray
    labels: np.ndarray
    params: np.ndarray
    traj_ids: np.ndarray
    is_test: np.ndarray
    param_names: tuple[str, ...]
    names: dict[int, str]

    def __iter__(self):
        return iter((self.Z, self.labels, self.params))

    def __len__(self) -> int:
        return len(self.Z)

    def subset(self, keep: np.ndarray) -> Contexts:
        """The contexts of the rows where ``keep`` (``[N]`` bool) is True, with ``names``
        restricted to the settings that remain, e.g. to score a chosen set of settings."""
        keep = np.asarray(keep)
        if keep.dtype != bool or keep.shape != (len(self),):
            raise ValueError(
                f"keep must be a bool mask of shape ({len(self)},), got {keep.dtype} {keep.shape}"
            )
        labels = self.labels[keep]
        return Contexts(
            Z=self.Z[keep],
            labels=labels,
            params=self.params[keep],
            traj_ids=self.traj_ids[keep],
            is_test=self.is_test[keep],
            param_names=self.param_names,
            names={k: v for k, v in self.names.items() if k in set(labels.tolist())},
        )

    def setting_values(self, name: str) -> np.ndarray:
        """``[N]`` the value of parameter ``name`` (one of ``param_names``) of each row."""
        if name not in self.param_names:
            raise ValueError(f"unknown parameter {name!r}; allowed: {', '.join(self.param_names)}")
        return self.params[:, self.param_names.index(name)]


def analysis_settings(env: str, n_train: int = 5) -> dict[str, list[int]]:
    """Settings used for cluster analysis: ``n_train`` training settings evenly spread over the
    training list, and the first setting of every test group."""
    spec = get_family(env)
    n = len(spec.settings("train"))
    train_ids = sorted({int(round(x)) for x in np.linspace(0, n - 1, min(n_train, n))})
    test_ids = sorted({group[0] for group in spec.test_groups})
    return {"train": train_ids, "test": test_ids}


def grid_settings(env: str, values: int) -> list[int]:
    """Training settings on a grid: ``values`` values per parameter, evenly spaced over the
    parameter's training values from lowest to highest, in every combination (indices into
    the training list, sorted). Every training setting for a family with one parameter (a
    handful of settings: Cripple HalfCheetah's 4 joints) or at most ``values`` settings."""
    spec = get_family(env)
    train = spec.settings("train")
    if len(train) <= values or len(spec.param_names) == 1:
        return list(range(len(train)))
    chosen = {}
    for name in spec.param_names:
        levels = sorted({s[name] for s in train})
        picks = np.linspace(0, len(levels) - 1, min(values, len(levels))).round().astype(int)
        chosen[name] = {levels[i] for i in picks}
    return [i for i, s in enumerate(train) if all(s[n] in chosen[n] for n in spec.param_names)]


def measurement_settings(config) -> dict[str, list[int]]:
    """The settings whose contexts a run's analysis encodes: under the ``balanced``
    measurement the training grid of :func:`grid_settings` (``config.analysis_grid`` values
    per parameter) and *every* test setting; else :func:`analysis_settings`."""
    if config.measurement != "balanced":
        return analysis_settings(config.env)
    n_test = len(get_family(config.env).settings("test"))
    return {"train": grid_settings(config.env, config.analysis_grid), "test": list(range(n_test))}


def measurement_episodes(config) -> dict[str, list]:
    """The episodes a run's contexts are measured on (the learning curve and ``ria analyse``
    use the same): :func:`analysis_episodes` in :func:`measurement_settings`, with
    ``config.analysis_episodes`` per setting, from the held-out seed
    (``ria_core.method.rollout.HELDOUT_SEEDS``) under the ``balanced`` measurement, from seed 0
    (which training seed 0 also collects with) under the ``legacy`` one."""
    seed = HELDOUT_SEEDS["analysis"] if config.measurement == "balanced" else 0
    return analysis_episodes(
        config,
        "both",
        config.analysis_episodes,
        seed=seed,
        settings=measurement_settings(config),
    )


def _setting_name(params: dict[str, float]) -> str:
    return " ".join(f"{k}={v:g}" for k, v in params.items())


def analysis_episodes(
    config,
    split: str = "both",
    episodes_per_setting: int = 2,
    seed: int = 0,
    settings: dict[str, list[int]] | None = None,
    policy=None,
) -> dict[str, list]:
    """The episodes that contexts are encoded from: ``{split: [Trajectory, ...]}``.

    Args:
        config: the run's :class:`ria_core.method.config.Config` (its env and history length
            are used).
        split: ``"train"``, ``"test"`` or ``"both"``.
        episodes_per_setting: episodes per setting.
        seed: seed of the episodes (and of the random policy).
        settings: ``{"train": [ids], "test": [ids]}`` (default :func:`analysis_settings`).
        policy: any ``reset``/``act`` policy (default: uniform random actions, so every method
            is probed on the same kind of data; pass ``make_agent(...)`` for the trained agent).
    """
    if split not in ("train", "test", "both"):
        raise ValueError(f"split must be 'train', 'test' or 'both', got {split!r}")
    settings = settings or analysis_settings(config.env)
    splits = ["train", "test"] if split == "both" else [split]
    out: dict[str, list] = {}
    for s in splits:
        env_ids = [i for i in settings[s] for _ in range(episodes_per_setting)]
        if not env_ids:
            continue
        if policy is None:
            low, high = get_family(config.env).action_bounds()
            pol = RandomPolicy(low, high, seed=seed + (s == "test"))
        else:
            pol = policy
        out[s] = collect(
            config.env,
            s,
            len(env_ids),
            pol,
            seed=seed + 7 * (s == "test"),
            history_len=config.model.history_len,
            env_ids=env_ids,
        )
    return out


@torch.no_grad()
def encode_contexts(model, env: str, episodes: dict[str, list], steps_per_episode: int = 20):
    """Encode the history windows of ``episodes`` (from :func:`analysis_episodes`) at
    ``steps_per_episode`` evenly spaced steps t >= k of each episode -> :class:`Contexts`."""
    spec = get_family(env)
    if not model.method.uses_context:
        raise ValueError(f"method {model.method.name!r} learns no context z; nothing to collect")
    k = model.history_len
    offset = {"train": 0, "test": len(spec.settings("train"))}
    Z, labels, params, traj_ids, is_test, names = [], [], [], [], [], {}
    n_traj = 0
    for s, trajs in episodes.items():
        data = TransitionDataset(history_len=k)
        data.add(trajs)
        f = data.flat
        for i, traj in enumerate(trajs):
            T = len(traj)
            steps = np.unique(np.linspace(k, T - 1, steps_per_episode).round().astype(int))
            b = data.batch(f["offset"][i] + steps, device=model.in_norm.mean.device)
            Z.append(model.encode(b.history, b.params).cpu().numpy())
            label = offset[s] + traj.env_id
            labels.append(np.full(len(steps), label))
            params.append(np.tile([traj.params[p] for p in spec.param_names], (len(steps), 1)))
            traj_ids.append(np.full(len(steps), n_traj))
            is_test.append(np.full(len(steps), s == "test"))
            names[int(label)] = f"{s} {_setting_name(traj.params)}"
            n_traj += 1
    return Contexts(
        Z=np.concatenate(Z),
        labels=np.concatenate(labels),
        params=np.concatenate(params).astype(float),
        traj_ids=np.concatenate(traj_ids),
        is_test=np.concatenate(is_test),
        param_names=tuple(spec.param_names),
        names=names,
    )


def collect_contexts(
    result,
    split: str = "both",
    episodes_per_setting: int = 2,
    seed: int = 0,
    settings: dict[str, list[int]] | None = None,
    steps_per_episode: int = 20,
    policy=None,
) -> Contexts:
    """Roll out episodes in chosen settings and return their contexts and true environments.

    :func:`analysis_episodes` then :func:`encode_contexts`; the arguments are theirs.

    Args:
        result: a :class:`ria_core.experiment.run_folder.TrainResult` (its model and config
            are used).
    """
    if not result.model.method.uses_context:
        raise ValueError(
            f"method {result.model.method.name!r} learns no context z; nothing to collect"
        )
    episodes = analysis_episodes(
        result.config, split, episodes_per_setting, seed, settings=settings, policy=policy
    )
    return encode_contexts(result.model, result.config.env, episodes, steps_per_episode)


def save_contexts(contexts: Contexts, file) -> None:
    """Write ``contexts`` to ``file`` (a path or a binary file object) as an ``.npz`` of plain
    arrays: no pickled objects, so :func:`load_contexts` can refuse pickles."""
    import json

    np.savez_compressed(
        file,
        Z=contexts.Z,
        labels=contexts.labels,
        params=contexts.params,
        traj_ids=contexts.traj_ids,
        is_test=contexts.is_test,
        param_names=np.array(contexts.param_names, dtype=str),
        names=np.array(json.dumps({str(k): v for k, v in contexts.names.items()})),
    )


def load_contexts(path) -> Contexts:
    """Read a ``contexts.npz`` written by ``ria analyse`` (:func:`save_contexts`)."""
    import json

    with np.load(path, allow_pickle=False) as z:
        return Contexts(
            Z=z["Z"],
            labels=z["labels"],
            params=z["params"],
            traj_ids=z["traj_ids"],
            is_test=z["is_test"],
            param_names=tuple(str(p) for p in z["param_names"]),
            names={int(k): v for k, v in json.loads(str(z["names"])).items()},
        )
