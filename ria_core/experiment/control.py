"""The known-parameters control of the returns, and each method's share of its lead over PETS.

A comparison of context methods on returns can only show a context effect where a context helps
the planner at all. ``known_params`` (:mod:`ria_core.method.methods`) is given the best context
there is, the setting's true parameters; where even it does not beat PETS, no ordering of the
learned contexts means anything at that budget. The rule that reads it was fixed in
``results/control_rule.md`` before its first run:

1. the control is the paired difference known_params - pets of the test return on the seeds
   both ran, read with a two-sided t-interval at the level 1 - 0.05 / 3 (:data:`CONTROL_LEVEL`:
   Bonferroni over the three controls the book reads); it holds where that interval lies above 0;
2. where it holds, each method's share of the gap, (R_m - R_pets) / (R_known - R_pets), gets a
   95% paired bootstrap interval over the seeds the three share (:func:`gap_shares`);
3. where it does not, the ranked pairs of that protocol are printed but not read.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ria_core.analysis.plots import method_colors
from ria_core.experiment.results import paired_difference, t_interval
from ria_core.method.methods import METHODS

KNOWN = "known_params"
"""The control method: z is the setting's true parameters."""
BASELINE = "pets"
"""What the control must beat: the same planner and model with no context at all."""
CONTROLS_READ = 3
"""The controls the book can read (pendulum online, pendulum shared data, HalfCheetah online):
the Bonferroni divisor, fixed before the first run so no later run moves an earlier verdict."""
CONTROL_LEVEL = 1 - 0.05 / CONTROLS_READ
"""The confidence level of the control's interval."""
SHARE_LEVEL = 0.95
"""The level of the share-of-gap intervals."""
SHARE_RESAMPLES = 10_000
"""Bootstrap resamples of the seeds for a share of the gap."""
SHARE_SEED = 0
"""The bootstrap generator's seed (fixed, so the report is reproducible)."""


@dataclass(frozen=True)
class ControlReading:
    """The control of one family and protocol (:func:`read_control`)."""

    env: str
    seeds: tuple[int, ...]
    """The seeds both known_params and pets ran."""
    differences: tuple[float, ...]
    """known_params - pets per shared seed."""
    mean_diff: float
    ci_low: float
    ci_high: float
    """The :data:`CONTROL_LEVEL` t-interval of the mean difference (NaN below 2 seeds)."""

    @property
    def stored(self) -> bool:
        """Whether both methods have a run on a shared seed."""
        return len(self.seeds) > 0

    @property
    def holds(self) -> bool:
        """Whether the interval lies wholly above 0 (never at fewer than 2 seeds)."""
        return len(self.seeds) >= 2 and bool(self.ci_low > 0)

    @property
    def status(self) -> str:
        """``holds``, ``not shown`` (the interval contains 0) or ``not run`` (``too few seeds``
        at one shared seed)."""
        if not self.stored:
            return "not run"
        if len(self.seeds) < 2:
            return "too few seeds"
        return "holds" if self.holds else "not shown"


def read_control(df: pd.DataFrame, env: str, column: str = "test_return") -> ControlReading:
    """The control of ``env`` in ``df`` (``load_results``: one row per run)."""
    diff = paired_difference(df, column, env, KNOWN, BASELINE)
    d = diff["difference"].to_numpy(dtype=float)
    low, high = t_interval(d, CONTROL_LEVEL)
    return ControlReading(
        env=env,
        seeds=tuple(int(s) for s in diff["seed"]),
        differences=tuple(float(x) for x in d),
        mean_diff=float(d.mean()) if d.size else float("nan"),
        ci_low=low,
        ci_high=high,
    )


def share_of_gap(method: np.ndarray, pets: np.ndarray, known: np.ndarray) -> float:
    """(mean R_m - mean R_pets) / (mean R_known - mean R_pets): 0 is PETS, 1 is the control."""
    gap = float(np.mean(known) - np.mean(pets))
    if gap == 0:
        return float("nan")
    return float((np.mean(method) - np.mean(pets)) / gap)


def gap_shares(df: pd.DataFrame, env: str, column: str = "test_return") -> pd.DataFrame:
    """Per method other than the control and PETS: the seeds it shares with both, its share of
    the gap (:func:`share_of_gap`) and the :data:`SHARE_LEVEL` paired bootstrap interval (seeds
    resampled together, :data:`SHARE_RESAMPLES` times from :data:`SHARE_SEED`; percentile).

    Columns: ``method``, ``n_seeds``, ``share``, ``ci_low``, ``ci_high``; empty where the
    control or PETS is missing.
    """
    columns = ["method", "n_seeds", "share", "ci_low", "ci_high"]
    sub = df[df["env"] == env] if not df.empty else df
    if sub.empty or column not in sub:
        return pd.DataFrame(columns=columns)
    wide = sub.pivot_table(index="seed", columns="method", values=column)
    if KNOWN not in wide or BASELINE not in wide:
        return pd.DataFrame(columns=columns)
    rows = []
    # The methods table's order (RIA first), so every table and figure lists them alike.
    order = [m for m in METHODS if m in wide.columns] + sorted(set(wide.columns) - set(METHODS))
    for method in [m for m in order if m not in (KNOWN, BASELINE)]:
        runs = wide[[method, BASELINE, KNOWN]].dropna()
        if runs.empty:
            continue
        r = runs.to_numpy(dtype=float)  # [seeds, 3]: method, pets, known
        share = share_of_gap(r[:, 0], r[:, 1], r[:, 2])
        low = high = float("nan")
        if len(r) >= 2:
            rng = np.random.default_rng(SHARE_SEED)
            picks = rng.integers(0, len(r), size=(SHARE_RESAMPLES, len(r)))
            means = r[picks].mean(axis=1)  # [resamples, 3]
            gaps = means[:, 2] - means[:, 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                shares = np.where(gaps != 0, (means[:, 0] - means[:, 1]) / gaps, np.nan)
            tail = (1 - SHARE_LEVEL) / 2
            low, high = (float(q) for q in np.nanquantile(shares, [tail, 1 - tail]))
        rows.append(
            {"method": method, "n_seeds": len(r), "share": share, "ci_low": low, "ci_high": high}
        )
    return pd.DataFrame(rows, columns=columns)


def control_text(df: pd.DataFrame, env: str) -> str:
    """The control's part of ``ria report``: the control's differences, interval and status,
    then the share of the gap per method where the control holds."""
    c = read_control(df, env)
    level = f"{100 * CONTROL_LEVEL:.2f}%"
    head = textwrap.fill(
        f"Known-parameters control (results/control_rule.md): {KNOWN} - {BASELINE} of the test "
        f"return per shared seed, the {level} t-interval (Bonferroni over {CONTROLS_READ} "
        "controls); it holds where the interval lies above 0.",
        width=100,
    )
    if not c.stored:
        return f"{head}\ncontrol: not run ({KNOWN} or {BASELINE} has no run on a shared seed)"
    diffs = ", ".join(f"{x:+.1f}" for x in c.differences)
    lines = [
        head,
        f"seeds {list(c.seeds)}: differences {diffs}; mean {c.mean_diff:+.1f}, "
        f"{level} interval [{c.ci_low:+.1f}, {c.ci_high:+.1f}]",
        f"control: {c.status.upper()}",
    ]
    if not c.holds:
        lines.append(
            textwrap.fill(
                "The runs cannot show a context effect (at this budget and these seeds): the "
                "ordering of the context methods below is printed, not read, and no share of "
                "the gap is given.",
                width=100,
            )
        )
        return "\n".join(lines)
    shares = gap_shares(df, env)
    lines.append(
        "Share of the known-parameters lead over PETS each method closes, "
        "(R_m - R_pets) / (R_known - R_pets), with its 95% paired bootstrap interval:"
    )
    lines.append(shares.to_string(index=False, float_format=lambda x: f"{x:+.2f}"))
    return "\n".join(lines)


def pairing_check(df: pd.DataFrame, env: str) -> pd.DataFrame:
    """Per seed of ``env``'s shared-data runs (``collect == "shared"``): the methods run and the
    distinct data digests among them (1 where every method trained on the seed's one dataset).
    Columns: ``seed``, ``methods``, ``digests``, ``paired``; empty without shared-data runs."""
    columns = ["seed", "methods", "digests", "paired"]
    if df.empty or "collect" not in df or "data_digest" not in df:
        return pd.DataFrame(columns=columns)
    sub = df[(df["env"] == env) & (df["collect"] == "shared")]
    rows = [
        {
            "seed": int(seed),
            "methods": len(runs),
            "digests": runs["data_digest"].nunique(dropna=False),
            "paired": runs["data_digest"].nunique(dropna=False) == 1,
        }
        for seed, runs in sub.groupby("seed", sort=True)
    ]
    return pd.DataFrame(rows, columns=columns)


def pairing_text(df: pd.DataFrame, env: str) -> str:
    """The pairing check's line of ``ria report`` ("" without shared-data runs)."""
    table = pairing_check(df, env)
    if table.empty:
        return ""
    bad = table[~table["paired"]]
    if bad.empty:
        return (
            f"Pairing check (shared data): PASSED - on each of {len(table)} seeds every method "
            f"trained on one dataset ({int(table['methods'].sum())} runs)."
        )
    seeds = ", ".join(str(s) for s in bad["seed"])
    return (
        f"Pairing check (shared data): FAILED on seeds {seeds}: their methods trained on "
        "different data, so their differences are not paired."
    )


def plot_gap_shares(shares: pd.DataFrame, title: str = "") -> Figure:
    """A figure of :func:`gap_shares`: one row per method, its share of the known-parameters
    lead over PETS with the bootstrap interval, between the lines at 0 (PETS) and 1 (the
    known parameters)."""
    fig, ax = plt.subplots(figsize=(6.4, 0.5 + 0.45 * max(1, len(shares))))
    colors = method_colors(list(shares["method"]))
    for y, (_, r) in enumerate(shares.iloc[::-1].iterrows()):
        ax.plot([r["ci_low"], r["ci_high"]], [y, y], color=colors[r["method"]], lw=2)
        ax.plot([r["share"]], [y], "o", color=colors[r["method"]])
    ax.set_yticks(range(len(shares)), list(shares["method"].iloc[::-1]))
    for x, label in ((0, "PETS"), (1, "known parameters")):
        ax.axvline(x, color="grey", ls="--", lw=1)
        ax.annotate(label, (x, 1), xycoords=("data", "axes fraction"), ha="center", va="bottom")
    ax.set_xlabel("share of the known-parameters lead over PETS")
    if title:
        ax.set_title(title, pad=18)
    fig.tight_layout()
    return fig
