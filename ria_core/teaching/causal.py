"""A one-transition structural causal model (SCM) for the causal-graph chapter.

The paper (Sec. 3.4, Fig. 3a) reasons about one transition of an MDP family:

* ``Z`` -- the environment-specific factor (fixed within an environment, never observed);
* ``S`` -- the current state ``S_t``, which ``Z`` influences through the earlier dynamics;
* ``A`` -- the action ``A_t``, chosen from the state and, through the history, from ``Z``;
* ``S_next`` -- the next state ``S_{t+1} = f(S_t, A_t, Z) + noise``;
* ``U`` -- an optional hidden confounder of ``S_t`` and ``S_{t+1}`` (the case the paper rules out).

:class:`TransitionSCM` samples this graph (observationally or under ``do()``), and three functions
compute the controlled direct effect (CDE, eqs. 3-4) of changing ``Z = z_j`` to ``Z = z_k``:

* :func:`cde_by_intervention` -- by actually intervening (eq. 3, the definition);
* :func:`cde_by_conditioning` -- from observational samples through conditional expectations
  (eq. 4, what a learned model ``f(s, a, z)`` gives);
* :func:`cde_closed_form` -- the exact value of either, available because the SCM is linear apart
  from one ``S_t * Z`` interaction.

Without ``U`` the two estimates agree; with ``U`` the conditioning estimate is biased because
conditioning on the mediator ``S_t`` (a collider on ``Z -> S_t <- U``) opens the path
``Z -> S_t <- U -> S_{t+1}``. :func:`draw_causal_graph` draws the graph with matplotlib.

All variables are scalars, so every array below has shape ``[n]``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch

if TYPE_CHECKING:
    from torch import Tensor

__all__ = [
    "TransitionSCM",
    "cde_by_conditioning",
    "cde_by_intervention",
    "cde_closed_form",
    "draw_causal_graph",
    "total_effect_closed_form",
]

_NODES = ("Z", "U", "S", "A", "S_next")
_INTERVENABLE = ("Z", "U", "S", "A")


@dataclass(frozen=True)
class TransitionSCM:
    """Structural equations of one transition (all noises independent standard-normal scaled)::

        U      ~ N(0, 1)                                       (hidden; used only if confounded)
        Z      ~ N(0, z_std^2)   or uniform over z_levels      (one value per environment)
        S      = state_z * Z + state_u * U + state_noise * e_S
        A      = policy_s * S + policy_z * Z + policy_noise * e_A
        S_next = next_s * S + next_a * A + next_z * Z + next_sz * S * Z
                 + next_u * U + next_noise * e_next

    The ``U`` terms are active only when ``confounded`` is true. ``next_sz`` makes the direct
    effect of ``Z`` depend on the state, which is why eq. 5 averages it over observed states.
    """

    z_std: float = 1.0
    """Standard deviation of ``Z`` when ``z_levels`` is ``None``."""
    z_levels: tuple[float, ...] | None = None
    """Finitely many environments (the paper's setting): ``Z`` uniform over these values."""
    state_z: float = 0.8
    """``Z -> S_t``: the environment shaped the trajectory that led to ``S_t``."""
    state_u: float = 1.0
    """``U -> S_t`` (confounded case only)."""
    state_noise: float = 0.6
    """Standard deviation of the state noise ``e_S``."""
    policy_s: float = -0.5
    """``S_t -> A_t``: a feedback policy."""
    policy_z: float = 0.4
    """``Z -> A_t``: the policy sees the history, which carries information about ``Z``."""
    policy_noise: float = 0.8
    """Exploration noise of the policy; also guarantees every ``(s, a)`` has positive density."""
    next_s: float = 0.9
    """``S_t -> S_{t+1}``."""
    next_a: float = 0.5
    """``A_t -> S_{t+1}``."""
    next_z: float = 0.7
    """``Z -> S_{t+1}``: the direct path (red in the paper's Fig. 3a), at ``s = 0``."""
    next_sz: float = 0.3
    """``S_t * Z`` interaction: the direct effect of ``Z`` is ``next_z + next_sz * s``."""
    next_u: float = 0.6
    """``U -> S_{t+1}`` (confounded case only)."""
    next_noise: float = 0.3
    """Standard deviation of the transition noise ``e_next``."""
    confounded: bool = False
    """Whether the hidden ``U -> S_t`` and ``U -> S_{t+1}`` arrows exist."""

    def sample(
        self,
        n: int,
        rng: np.random.Generator,
        do: dict[str, float | np.ndarray] | None = None,
    ) -> dict[str, np.ndarray]:
        """Draw ``n`` i.i.d. transitions, optionally under interventions.

        Args:
            n: number of samples.
            rng: the only source of randomness, so equal seeds give equal samples.
            do: e.g. ``{"S": 0.5, "A": -1.0, "Z": 1.0}``; each named variable is set to the given
                value (a scalar or an ``[n]`` array) and its structural equation -- hence every
                arrow into it -- is dropped. Keys from ``Z``, ``U``, ``S``, ``A``.

        Returns:
            ``{"Z", "U", "S", "A", "S_next"}`` -> ``[n]`` arrays. ``U`` is returned so that
            tests can look at it; an analyst would not see it.
        """
        do = dict(do or {})
        unknown = set(do) - set(_INTERVENABLE)
        if unknown:
            raise ValueError(f"cannot intervene on {sorted(unknown)}; allowed: {_INTERVENABLE}")
        # Draw every noise up front, in a fixed order, so that an intervention changes only the
        # equations it replaces and never shifts the random stream of the others.
        noise = {k: rng.standard_normal(n) for k in ("U", "Z", "S", "A", "S_next")}
        if self.z_levels is not None:
            level_idx = rng.integers(0, len(self.z_levels), size=n)
        u_on = 1.0 if self.confounded else 0.0

        def value(name: str, structural: np.ndarray) -> np.ndarray:
            if name in do:
                return np.broadcast_to(np.asarray(do[name], dtype=float), (n,)).copy()
            return structural

        u = value("U", noise["U"])
        if self.z_levels is None:
            z_obs = self.z_std * noise["Z"]
        else:
            z_obs = np.asarray(self.z_levels, dtype=float)[level_idx]
        z = value("Z", z_obs)
        s = value("S", self.state_z * z + u_on * self.state_u * u + self.state_noise * noise["S"])
        a = value("A", self.policy_s * s + self.policy_z * z + self.policy_noise * noise["A"])
        s_next = (
            self.next_s * s
            + self.next_a * a
            + self.next_z * z
            + self.next_sz * s * z
            + u_on * self.next_u * u
            + self.next_noise * noise["S_next"]
        )
        return {"Z": z, "U": u, "S": s, "A": a, "S_next": s_next}

    def mean_next_state(
        self, s: float | np.ndarray, a: float | np.ndarray, z: float | np.ndarray
    ) -> np.ndarray:
        """The mechanism's mean ``E[S_{t+1} | do(S=s, A=a, Z=z)]`` (``U`` and noise average to 0):
        the true dynamics model ``f(s, a, z)``. Broadcasts; returns the broadcast shape."""
        s, a, z = (np.asarray(v, dtype=float) for v in (s, a, z))
        return self.next_s * s + self.next_a * a + self.next_z * z + self.next_sz * s * z

    def as_mean_fn(self) -> Callable[[Tensor, Tensor, Tensor], Tensor]:
        """:meth:`mean_next_state` as the torch ``mean_fn(obs [N, 1], act [N, 1], z [N, 1]) ->
        [N, 1]`` that :func:`ria_core.method.intervention.acde` expects, so eq. 5 can be computed on
        the true mechanism."""
        import torch

        def mean_fn(obs: Tensor, act: Tensor, z: Tensor) -> Tensor:
            out = self.mean_next_state(
                obs[:, 0].detach().cpu().numpy(),
                act[:, 0].detach().cpu().numpy(),
                z[:, 0].detach().cpu().numpy(),
            )
            return torch.as_tensor(out, dtype=obs.dtype, device=obs.device).unsqueeze(1)

        return mean_fn

    def next_state_std_under_do(self) -> float:
        """Std of ``S_{t+1}`` under ``do(S, A, Z)``: only ``U`` (if confounded) and noise remain."""
        u_var = self.next_u**2 if self.confounded else 0.0
        return float(np.sqrt(u_var + self.next_noise**2))


def cde_by_intervention(
    scm: TransitionSCM,
    s: float,
    a: float,
    z_j: float,
    z_k: float,
    n: int,
    rng: np.random.Generator,
    return_se: bool = False,
) -> float | tuple[float, float]:
    """Eq. 3 by simulation: ``E[S'|do(S=s, A=a, Z=z_j)] - E[S'|do(S=s, A=a, Z=z_k)]``.

    Two independent batches of ``n`` samples are drawn in the two intervened worlds and their
    means subtracted -- the definition, with no modelling assumption.

    Returns:
        The estimate, or ``(estimate, standard_error)`` with ``return_se``; the standard error is
        the usual ``sqrt(var_j / n + var_k / n)`` from the sample variances.
    """
    out_j = scm.sample(n, rng, do={"S": s, "A": a, "Z": z_j})["S_next"]
    out_k = scm.sample(n, rng, do={"S": s, "A": a, "Z": z_k})["S_next"]
    est = float(out_j.mean() - out_k.mean())
    if not return_se:
        return est
    se = float(np.sqrt(out_j.var(ddof=1) / n + out_k.var(ddof=1) / n))
    return est, se


def _features(s: np.ndarray, a: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Regression design ``[n, 5]``: ``1, s, a, z, s*z`` -- exactly the terms of the SCM's
    conditional mean ``E[S'|s, a, z]``, with or without the confounder, so the fit has no
    misspecification bias and any gap to eq. 3 is confounding, not modelling error."""
    return np.stack([np.ones_like(s), s, a, z, s * z], axis=1)


def cde_by_conditioning(
    scm: TransitionSCM,
    s: float,
    a: float,
    z_j: float,
    z_k: float,
    n: int | None = None,
    rng: np.random.Generator | None = None,
    method: str = "regression",
    k_neighbors: int = 400,
    data: dict[str, np.ndarray] | None = None,
    return_se: bool = False,
) -> float | tuple[float, float]:
    """Eq. 4 from observational data: ``E[S'|S=s, A=a, Z=z_j] - E[S'|S=s, A=a, Z=z_k]``.

    ``n`` transitions are sampled *without* intervention (``Z``, ``S_t``, ``A_t`` take their
    natural, correlated values) and the conditional mean of ``S'`` is estimated at the two query
    points ``(s, a, z_j)`` and ``(s, a, z_k)``. This is what a dynamics model fitted to logged
    data, ``f(s, a, z)``, reports.

    Args:
        method: ``"regression"`` -- ordinary least squares of ``S'`` on ``(1, S, A, Z, S*Z)``.
            For this SCM that model class contains the true conditional mean, so the estimate is
            unbiased for eq. 4 (for a general non-linear SCM it would not be).
            ``"knn"`` -- a local linear fit of ``S'`` on ``(S, A, Z)`` over the ``k_neighbors``
            observational samples nearest to each query point (after standardising each
            variable), read off at the query: no global model, more noise, and a smoothing bias
            from curvature that shrinks as ``n`` grows and ``k_neighbors / n`` falls.
        k_neighbors: neighbourhood size for ``"knn"``.
        n, rng: how many observational transitions to sample, and from which generator.
        data: pre-sampled observational transitions (``[n]`` arrays from
            :meth:`TransitionSCM.sample`), e.g. to reuse one data set for many query points;
            if given, ``n`` and ``rng`` are ignored.

    Returns:
        The estimate, or ``(estimate, standard_error)`` with ``return_se`` (OLS standard error
        for ``"regression"``; the local fits' intercept standard errors for ``"knn"``, which
        ignore the smoothing bias).
    """
    if data is None:
        if n is None or rng is None:
            raise ValueError("need n and rng to sample observational data (or pass data=)")
        data = scm.sample(n, rng)
    S, A, Z, Y = data["S"], data["A"], data["Z"], data["S_next"]
    if method == "regression":
        X = _features(S, A, Z)
        beta, *_ = np.linalg.lstsq(X, Y, rcond=None)
        # The CDE is a linear contrast c^T beta of the coefficients.
        c = (
            _features(np.array([s]), np.array([a]), np.array([z_j]))
            - _features(np.array([s]), np.array([a]), np.array([z_k]))
        )[0]
        est = float(c @ beta)
        if not return_se:
            return est
        resid = Y - X @ beta
        sigma2 = resid @ resid / (len(Y) - X.shape[1])
        cov = sigma2 * np.linalg.inv(X.T @ X)
        return est, float(np.sqrt(c @ cov @ c))
    if method == "knn":
        cols = np.stack([S, A, Z], axis=1)
        std = cols.std(axis=0)
        stats = []
        for z in (z_j, z_k):
            query = np.array([s, a, z])
            dist2 = (((cols - query) / std) ** 2).sum(axis=1)
            nearest = np.argpartition(dist2, k_neighbors)[:k_neighbors]
            # A local *linear* fit rather than a plain neighbour mean: the neighbours are not
            # centred on the query where the data density slopes, and the linear terms absorb
            # that first-order bias. The intercept at the query is the estimate.
            local = np.column_stack([np.ones(k_neighbors), cols[nearest] - query])
            coef, *_ = np.linalg.lstsq(local, Y[nearest], rcond=None)
            resid = Y[nearest] - local @ coef
            sigma2 = resid @ resid / (k_neighbors - local.shape[1])
            var0 = sigma2 * np.linalg.pinv(local.T @ local)[0, 0]
            stats.append((coef[0], var0))
        est = float(stats[0][0] - stats[1][0])
        if not return_se:
            return est
        return est, float(np.sqrt(stats[0][1] + stats[1][1]))
    raise ValueError(f"unknown method {method!r}; use 'regression' or 'knn'")


def cde_closed_form(
    scm: TransitionSCM,
    s: float | np.ndarray,
    a: float | np.ndarray,
    z_j: float | np.ndarray,
    z_k: float | np.ndarray,
    kind: str = "interventional",
) -> float | np.ndarray:
    """Exact eq. 3 (``kind="interventional"``) or exact eq. 4 (``kind="observational"``).

    Interventional: ``(next_z + next_sz * s) * (z_j - z_k)``; ``a`` drops out because ``A_t``
    enters ``S'`` additively.

    Observational: conditioning adds ``next_u * E[U | s, a, z]``. Given ``Z = z``,
    ``S = state_z z + state_u U + noise`` and ``A`` carries no further information about ``U``,
    so ``E[U|s, a, z] = kappa (s - state_z z)`` with ``kappa = state_u / (state_u^2 +
    state_noise^2)``; the CDE picks up ``-next_u * kappa * state_z * (z_j - z_k)``. The bias
    vanishes if the SCM is unconfounded or if ``Z`` does not affect ``S_t`` (``state_z = 0``),
    i.e. exactly when the collider path ``Z -> S_t <- U -> S_{t+1}`` is absent.

    Broadcasts over array arguments (shape of the broadcast result); returns a float for scalars.
    """
    s_arr, dz = np.asarray(s, dtype=float), np.asarray(z_j, dtype=float) - np.asarray(z_k)
    np.broadcast(s_arr, np.asarray(a), dz)  # validates shapes; a itself has no effect
    effect = (scm.next_z + scm.next_sz * s_arr) * dz
    if kind == "observational":
        if scm.confounded:
            kappa = scm.state_u / (scm.state_u**2 + scm.state_noise**2)
            effect = effect - scm.next_u * kappa * scm.state_z * dz
    elif kind != "interventional":
        raise ValueError(f"unknown kind {kind!r}; use 'interventional' or 'observational'")
    effect = effect + 0.0 * np.asarray(a, dtype=float)  # broadcast to a's shape as documented
    return float(effect) if effect.ndim == 0 else effect


def total_effect_closed_form(scm: TransitionSCM, z_j: float, z_k: float) -> float:
    """Exact total effect ``E[S'|do(Z=z_j)] - E[S'|do(Z=z_k)]``: all paths, mediators free.

    Under ``do(Z=z)``: ``E[S] = state_z z``, ``E[A] = (policy_s state_z + policy_z) z`` and
    ``E[S Z] = state_z z^2`` (``U`` has mean 0 and is independent of ``Z``), so the total effect
    is ``(next_z + next_s state_z + next_a (policy_s state_z + policy_z)) (z_j - z_k) +
    next_sz state_z (z_j^2 - z_k^2)``. Compare it with the direct effect
    :func:`cde_closed_form`: the difference is what the mediators ``S_t`` and ``A_t`` add.
    """
    linear = (
        scm.next_z
        + scm.next_s * scm.state_z
        + scm.next_a * (scm.policy_s * scm.state_z + scm.policy_z)
    )
    return float(linear * (z_j - z_k) + scm.next_sz * scm.state_z * (z_j**2 - z_k**2))


# --------------------------------------------------------------------------------------------
# Drawing


_LAYOUT: dict[str, tuple[float, float]] = {
    "tau": (0.0, 1.6),
    "zhat": (0.0, 3.2),
    "Z": (2.6, 3.2),
    "S": (1.9, 1.6),
    "A": (3.5, 1.6),
    "S_next": (5.3, 1.6),
    "U": (3.6, 0.0),
}
_LABELS = {
    "tau": r"$\tau$",
    "zhat": r"$\hat z$",
    "Z": r"$Z$",
    "S": r"$S_t$",
    "A": r"$A_t$",
    "S_next": r"$S_{t+1}$",
    "U": r"$U$",
}

_CAPTIONS = {"tau": "history\n$\\tau_{t-k:t-1}$", "zhat": r"$\hat z = g(\tau)$"}


def draw_causal_graph(
    ax: Axes | None = None,
    confounded: bool = False,
    highlight_direct: bool = True,
    show_history: bool = True,
) -> Figure:
    """Draw the causal graph of one transition (the paper's Fig. 3a), with matplotlib only.

    Nodes: ``Z``, ``S_t``, ``A_t``, ``S_{t+1}`` and, with ``show_history``, the past segment
    ``tau_{t-k:t-1}`` and the estimate ``z_hat = g(tau)`` (dotted: it is computed from the
    history, not a cause of the transition). Shaded nodes are unobserved. The direct edge
    ``Z -> S_{t+1}`` is red when ``highlight_direct``; the indirect paths run through ``S_t`` and
    ``A_t``. With ``confounded`` the hidden ``U`` and its arrows into ``S_t`` and ``S_{t+1}`` are
    drawn dashed.

    Returns:
        The figure that holds ``ax`` (a new ``6.4 x 3.8`` inch figure if ``ax`` is ``None``).
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
    else:
        fig = ax.figure
    radius = 0.45
    nodes = ["Z", "S", "A", "S_next"] + (["tau", "zhat"] if show_history else [])
    if confounded:
        nodes.append("U")
    circles: dict[str, Circle] = {}
    for name in nodes:
        linestyle = {"U": "--", "zhat": ":"}.get(name, "-")
        circles[name] = Circle(
            _LAYOUT[name],
            radius,
            facecolor="#e4e4e4" if name in ("Z", "U") else "white",
            edgecolor="black",
            linewidth=1.4,
            linestyle=linestyle,
            zorder=2,
        )
        ax.add_patch(circles[name])
        x, y = _LAYOUT[name]
        ax.text(x, y, _LABELS[name], ha="center", va="center", fontsize=13, zorder=3)
        if name in _CAPTIONS:
            dy = -radius - 0.08 if name == "tau" else radius + 0.08
            va = "top" if name == "tau" else "bottom"
            ax.text(x, y + dy, _CAPTIONS[name], ha="center", va=va, fontsize=8, color="0.25")

    def arrow(
        src: str,
        dst: str,
        color: str = "black",
        rad: float = 0.0,
        linestyle: str = "-",
        linewidth: float = 1.4,
    ) -> None:
        # patchA/patchB clip the arrow at the circles, so it starts and ends on their edges.
        ax.add_patch(
            FancyArrowPatch(
                _LAYOUT[src],
                _LAYOUT[dst],
                patchA=circles[src],
                patchB=circles[dst],
                arrowstyle="-|>",
                mutation_scale=14,
                connectionstyle=f"arc3,rad={rad}",
                color=color,
                linestyle=linestyle,
                linewidth=linewidth,
                zorder=1,
            )
        )

    arrow("Z", "S")
    arrow("Z", "A")
    arrow("S", "A")
    arrow("S", "S_next", rad=0.45)
    arrow("A", "S_next")
    if highlight_direct:
        arrow("Z", "S_next", color="tab:red", rad=-0.3, linewidth=2.6)
    else:
        arrow("Z", "S_next", rad=-0.3)
    if show_history:
        arrow("Z", "tau")
        arrow("tau", "S")
        arrow("tau", "zhat", linestyle=":")
        # z_hat is an estimate of Z, not caused by it directly: an undirected dotted link.
        ax.plot([0.5, 2.1], [3.2, 3.2], color="0.5", linestyle=":", linewidth=1.0, zorder=0)
        ax.text(1.3, 3.28, "estimates", ha="center", va="bottom", fontsize=8, color="0.35")
    if confounded:
        arrow("U", "S", linestyle="--", rad=-0.2)
        arrow("U", "S_next", linestyle="--", rad=0.2)
    ax.set_xlim(-0.7 if show_history else 1.2, 6.0)
    ax.set_ylim(-0.6 if confounded else 0.5, 4.2 if show_history else 3.9)
    ax.set_aspect("equal")
    ax.axis("off")
    title = "direct path $Z \\to S_{t+1}$ (red); indirect paths via $S_t$, $A_t$"
    if confounded:
        title += "\nhidden confounder $U$ (dashed)"
    ax.set_title(title, fontsize=10)
    return fig
