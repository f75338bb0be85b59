"""The findings table of the book's results chapter: one row per claim of the paper it tests.

:func:`findings_table` reads two results folders (the balanced study, ``results/study``, and
the returns runs, ``results/returns``) and builds one row per claim with the statistics that
``ria report`` prints: the paired per-seed differences of
:func:`ria_core.experiment.report.measured_comparisons` and
:func:`ria_core.experiment.report.return_comparisons`, Holm-corrected within their family,
and the robustness readings of :func:`ria_core.experiment.robustness.load_robustness`.
Nothing is re-estimated here; this module only chooses which comparisons a claim reads and
says what they show.

Each row comes from a *row builder*, a function of an :class:`FindingsEvidence` (the loaded results)
that returns a :class:`Finding`. :data:`ROWS` lists the builders of the book's table; a new
claim is one more builder passed in ``rows=`` (or appended to :data:`ROWS`).

A row's verdict, in plain words (:func:`combined_verdict`):

* ``"supported"``: at least one comparison the claim reads excludes 0 on the side the paper
  predicts (its Holm interval), and none on the other side;
* ``"contradicted"``: at least one excludes 0 on the other side, and none on the paper's;
* ``"mixed"``: some of each;
* ``"not shown"``: every Holm interval contains 0 (or has too few seeds for one). This is
  "not shown at this many seeds", never "equal";
* ``"cannot compare"``: the runs do not reach the regime the paper's number describes, so no
  interval can test it (:func:`returns_row`: every method's mean return is below the lowest of
  the paper's returns of the methods run).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from functools import cached_property
from html import escape
from pathlib import Path

import pandas as pd

from ria_core import paper
from ria_core.experiment.control import CONTROL_LEVEL, KNOWN, read_control
from ria_core.experiment.report import (
    PAIRS,
    measured_comparisons,
    return_comparisons,
)
from ria_core.experiment.results import load_estimates, load_results
from ria_core.experiment.robustness import load_robustness
from ria_core.experiment.run_folder import read_config, run_dir_for
from ria_core.method.config import Config

STUDY_ENV = "pendulum"
"""The family the study's claims are read on: the only one with 10 seeds of every method the
paper ranks (the MuJoCo families of the study are the research record's)."""

CLUSTERING_MEASURES: tuple[str, ...] = ("knn_train", "knn_test", "ari_train", "ari_test")
"""The clustering measures of the study (keys of
:data:`ria_core.experiment.report.MEASURED`) a clustering claim reads."""

SHOWN_MEASURE = "knn_test"
"""The measure a clustering row prints: the primary measure (kNN accuracy of the setting from
z_hat) on the unseen test settings, where the paper's claim (generalisation) lives."""

ERROR_MEASURE = "pred_error_norm_test"
"""The test prediction error of the study, in the model's normalised space."""

VERDICT_WORDS: dict[str, str] = {
    "agrees": "supported",
    "contradicts": "contradicted",
    "undecided": "not shown",
}
"""A comparison's verdict (:func:`ria_core.experiment.report.verdict`) in plain words."""

CANNOT_COMPARE = "cannot compare"
MIXED = "mixed"
VERDICTS = ("supported", "contradicted", MIXED, "not shown", CANNOT_COMPARE)
"""Every verdict a row can have (module docstring)."""

READINGS: dict[str, str] = {
    "final": "at the final step alone",
    "neighbour": "one curve point earlier",
    "refit": "with K-means refitted",
    "rerun": "in the two-thread rerun",
}
"""The robustness readings (columns of ``load_robustness``), as a why line names them."""

NAMES: dict[str, str] = {
    "ria": "RIA",
    "no_intervention": "no-intervention",
    "cadm": "CaDM",
    "tmcl": "TMCL",
    "tmcl_no_adapt": "TMCL (no adaptation)",
    "pets": "PETS",
    "true_label": "the true-label oracle",
    "known_params": "the known parameters",
}
"""How the table names our methods."""


def name(method: str) -> str:
    """The table's name of ``method`` (its key where :data:`NAMES` has none)."""
    return NAMES.get(method, method)


@dataclass
class Finding:
    """One row of the findings table: the five columns a reader sees, then what a test or a
    sentence of the chapter reads."""

    key: str
    """Short name of the row, the table's index (``"clustering_cadm"``)."""
    claim: str
    paper: str
    """The paper's number(s), from :mod:`ria_core.paper`."""
    ours: str
    """Our difference with its Holm-corrected interval."""
    verdict: str
    """One of :data:`VERDICTS`."""
    why: str
    """One line of why."""
    family: str = ""
    """The results the row reads: ``"study"`` or ``"returns"``, and the env."""
    n_comparisons: int = 0
    """Comparisons the verdict reads."""
    n_decided: int = 0
    """Of them, those whose Holm interval excludes 0."""
    n_seeds: int = 0
    """Fewest shared seeds of the comparisons read."""
    mean_diff: float = float("nan")
    """The printed comparison's mean difference (RIA minus the other method)."""
    holm_low: float = float("nan")
    holm_high: float = float("nan")
    extra: dict = field(default_factory=dict)
    """Anything else a sentence of the chapter quotes (numbers, names)."""


@dataclass
class FindingsEvidence:
    """The stored results a row builder reads, loaded once: the study's comparisons and
    robustness readings on :data:`STUDY_ENV`, and the returns runs of every family."""

    study_dir: Path
    returns_dir: Path

    @cached_property
    def study_runs(self) -> pd.DataFrame:
        runs = load_results(self.study_dir)
        return runs[runs["env"] == STUDY_ENV]

    @cached_property
    def study_estimates(self) -> pd.DataFrame:
        estimates = load_estimates(self.study_dir)
        return estimates[estimates["env"] == STUDY_ENV]

    @cached_property
    def study(self) -> pd.DataFrame:
        """The 15 comparisons of the pairs the paper ranks (:data:`PAIRS`) on the measures of
        :data:`ria_core.experiment.report.MEASURED`, Holm-corrected over the 15, as the research
        record and ``ria report`` read them."""
        ranked = tuple(p for p in PAIRS if p.paper_ranks)
        return measured_comparisons(self.study_estimates, self.study_runs, STUDY_ENV, pairs=ranked)

    @cached_property
    def robustness(self) -> pd.DataFrame:
        """The study's verdicts under every reading (``ria report --robustness``)."""
        return load_robustness(self.study_dir, STUDY_ENV)

    @cached_property
    def returns_runs(self) -> pd.DataFrame:
        return load_results(self.returns_dir)

    def returns(self, env: str) -> pd.DataFrame:
        """The returns runs of ``env``."""
        runs = self.returns_runs
        return runs[runs["env"] == env] if not runs.empty else runs

    def return_comparisons(self, env: str) -> pd.DataFrame:
        """:func:`ria_core.experiment.report.return_comparisons` of ``env``'s returns runs."""
        runs = self.returns(env)
        return return_comparisons(runs, env) if not runs.empty else pd.DataFrame()

    def comparison(self, baseline: str, metric: str) -> pd.Series:
        """The study's row of RIA against ``baseline`` on ``metric``."""
        t = self.study
        rows = t[(t["baseline"] == baseline) & (t["metric"] == metric)]
        if len(rows) != 1:
            raise KeyError(f"no single study comparison ria - {baseline} on {metric}")
        return rows.iloc[0]


RowBuilder = Callable[[FindingsEvidence], Finding]
"""A function that builds one row of the findings table from the loaded results."""


def combined_verdict(verdicts: Iterable[str]) -> str:
    """The row verdict (module docstring) of the comparison verdicts it reads (``agrees``,
    ``contradicts``, ``undecided``)."""
    verdicts = list(verdicts)
    agrees, contradicts = "agrees" in verdicts, "contradicts" in verdicts
    if agrees and contradicts:
        return MIXED
    if agrees:
        return "supported"
    if contradicts:
        return "contradicted"
    return "not shown"


MINUS = "\u2212"
"""The minus sign the table prints (not a hyphen)."""

SHORT_NAMES: dict[str, str] = {
    "knn_train": "kNN train",
    "knn_test": "kNN test",
    "ari_train": "ARI train",
    "ari_test": "ARI test",
    "pred_error_norm_test": "test error",
}
"""The study's measures as a why line names them (the chapter defines these words)."""


def signed(value: float, digits: int = 0) -> str:
    """``value`` with its sign and thousands separators, a true minus: ``"+1,234"``,
    ``"\u2212809"``."""
    return f"{value:+,.{digits}f}".replace("-", MINUS)


def number(value: float) -> str:
    """``value`` to the unit with thousands separators and a true minus: ``"10,859"``."""
    return f"{value:,.0f}".replace("-", MINUS)


def _fmt(value: float, metric: str) -> str:
    """A difference as the table prints it: kNN accuracy in points (one decimal), returns to
    the unit, the others to two decimals; always signed."""
    if metric.startswith("knn"):
        return signed(100 * value, 1)
    if metric == "test_return":
        return signed(value)
    return signed(value, 2)


def interval_text(low: float, high: float, metric: str) -> str:
    """``"[+1.6, +7.4]"`` (``_fmt``'s units); ``"n/a"`` where there is no interval."""
    if pd.isna(low) or pd.isna(high):
        return "n/a"
    return f"[{_fmt(low, metric)}, {_fmt(high, metric)}]"


def robustness_note(baseline: str, metric: str, robustness: pd.DataFrame) -> str:
    """``"on every reading"``, or ``"fragile: undecided at the final step alone"``: how the
    study verdict of RIA against ``baseline`` on ``metric`` reads under the robustness
    readings. The K-means refit counts only for the ARIs (the other measures involve no
    K-means, so it is their final step)."""
    rows = robustness[(robustness["baseline"] == baseline) & (robustness["metric"] == metric)]
    if len(rows) != 1:
        return "robustness not read"
    row = rows.iloc[0]
    shown = [
        c for c in READINGS if c in row and pd.notna(row[c]) and (c != "refit" or "ari" in metric)
    ]
    changed = [c for c in shown if row[c] != row["estimate"]]
    if not changed:
        return "on every reading"
    parts = []
    for v in dict.fromkeys(row[c] for c in changed):
        parts.append(f"{v} " + " and ".join(READINGS[c] for c in changed if row[c] == v))
    return "fragile: " + "; ".join(parts)


def clustering_row(baseline: str) -> RowBuilder:
    """The builder of the claim "RIA's contexts cluster by setting better than ``baseline``'s"
    (the paper's clustering table, pendulum): the verdict reads the study's four clustering
    measures (:data:`CLUSTERING_MEASURES`), the row prints :data:`SHOWN_MEASURE`."""

    def build(ev: FindingsEvidence) -> Finding:
        ours = {m: ev.comparison(baseline, m) for m in CLUSTERING_MEASURES}
        shown = ours[SHOWN_MEASURE]
        table = paper.CLUSTERING[STUDY_ENV]
        ari_ria = table["RIA"]["ari"]
        ari_base = table[paper.METHOD_NAMES[baseline]]["ari"]
        decided = [m for m, r in ours.items() if r["verdict"] != "undecided"]
        rest = [m for m in CLUSTERING_MEASURES if m not in decided]
        n = int(min(r["n_seeds"] for r in ours.values()))
        if decided:
            ahead = [m for m in decided if ours[m]["verdict"] == "agrees"]
            behind = [m for m in decided if m not in ahead]
            parts = [
                f"RIA {word} on {len(ms)} of {len(ours)} measures: "
                + "; ".join(
                    f"{SHORT_NAMES[m]} ({robustness_note(baseline, m, ev.robustness)})" for m in ms
                )
                for word, ms in (("ahead", ahead), ("behind", behind))
                if ms
            ]
            why = ". ".join(parts) + "."
            why += f" Not shown on {_and(SHORT_NAMES[m] for m in rest)}." if rest else ""
        else:
            why = f"None of the {len(ours)} clustering measures is decided at {n} seeds."
        return Finding(
            key=f"clustering_{baseline}",
            claim=f"RIA's contexts cluster by setting better than {name(baseline)}'s",
            paper=f"ARI {ari_ria:.3f} against {ari_base:.3f}",
            ours=(
                f"kNN test: {_fmt(shown['mean_diff'], SHOWN_MEASURE)} points, Holm "
                + interval_text(
                    shown["ci_low_corrected"], shown["ci_high_corrected"], SHOWN_MEASURE
                )
                + f", {n} seeds"
            ),
            verdict=combined_verdict(r["verdict"] for r in ours.values()),
            why=why,
            family=f"study, {STUDY_ENV}",
            n_comparisons=len(ours),
            n_decided=len(decided),
            n_seeds=n,
            mean_diff=float(shown["mean_diff"]),
            holm_low=float(shown["ci_low_corrected"]),
            holm_high=float(shown["ci_high_corrected"]),
            extra={"decided": decided, "paper_ari_gap": ari_ria - ari_base},
        )

    build.__name__ = f"clustering_row_{baseline}"
    return build


def prediction_row(ev: FindingsEvidence) -> Finding:
    """The claim "RIA predicts the unseen test settings better than CaDM and TMCL" (the
    paper's prediction-error table, pendulum): the study's normalised test error, RIA minus
    each baseline the paper's table gives."""
    baselines = [
        b for b in ("cadm", "tmcl") if paper.METHOD_NAMES[b] in paper.PREDICTION_ERROR[STUDY_ENV]
    ]
    ours = {b: ev.comparison(b, ERROR_MEASURE) for b in baselines}
    errors = paper.PREDICTION_ERROR[STUDY_ENV]
    parts = []
    for b, r in ours.items():
        note = robustness_note(b, ERROR_MEASURE, ev.robustness)
        if r["verdict"] == "agrees":
            parts.append(f"RIA's error is lower than {name(b)}'s ({note})")
        elif r["verdict"] == "contradicts":
            parts.append(f"{name(b)}'s error is lower than RIA's ({note})")
        else:
            parts.append(f"against {name(b)} not shown")
    decided = [b for b, r in ours.items() if r["verdict"] != "undecided"]
    return Finding(
        key="prediction_error",
        claim="RIA predicts the unseen test settings better than CaDM and TMCL",
        paper=", ".join(f"{m} {errors[m]:g}" for m in ("RIA", "CaDM", "TMCL"))
        + " (metric not defined)",
        ours="; ".join(
            f"RIA − {name(b)} {_fmt(r['mean_diff'], ERROR_MEASURE)}, Holm "
            + interval_text(r["ci_low_corrected"], r["ci_high_corrected"], ERROR_MEASURE)
            for b, r in ours.items()
        )
        + f" (normalised error, {int(min(r['n_seeds'] for r in ours.values()))} seeds)",
        verdict=combined_verdict(r["verdict"] for r in ours.values()),
        why=_capital("; ".join(parts)) + ".",
        family=f"study, {STUDY_ENV}",
        n_comparisons=len(ours),
        n_decided=len(decided),
        n_seeds=int(min(r["n_seeds"] for r in ours.values())),
        mean_diff=float(ours[baselines[0]]["mean_diff"]),
        holm_low=float(ours[baselines[0]]["ci_low_corrected"]),
        holm_high=float(ours[baselines[0]]["ci_high_corrected"]),
        extra={"decided": decided, "shown_baseline": baselines[0]},
    )


def paper_gap(env: str, baseline: str) -> float | None:
    """RIA's return minus ``baseline``'s in the paper's Table 1 (None where it gives none)."""
    returns = paper.TEST_RETURNS[env]
    other = paper.METHOD_NAMES.get(baseline)
    return returns["RIA"] - returns[other] if other in returns else None


def run_iterations(runs: pd.DataFrame, folder: str | Path, env: str) -> int:
    """Outer iterations of Algorithm 1 of ``env``'s returns runs (their preset's), read from
    one run's ``config.json``."""
    row = runs.iloc[0]
    return int(read_config(run_dir_for(folder, env, row["method"], int(row["seed"]))).iterations)


def returns_row(env: str) -> RowBuilder:
    """The builder of the claim "RIA earns more on the unseen test settings of ``env`` than
    the baselines" (the paper's Table 1): the returns runs' comparisons of the pairs the paper
    ranks (Holm-corrected over them), the row printing RIA against the paper's best baseline
    among those run. ``"cannot compare"`` where every method's mean return lies below the
    lowest of the paper's returns of the methods run."""

    def build(ev: FindingsEvidence) -> Finding:
        control = read_control(ev.returns(env), env)
        runs = ev.returns(env)
        runs = runs[runs["method"] != KNOWN] if not runs.empty else runs
        cmp = ev.return_comparisons(env)
        ranked = cmp[cmp["paper_ranks"]] if not cmp.empty else cmp
        means = runs.groupby("method")["test_return"].mean()
        seeds = runs.groupby("method")["seed"].nunique()
        returns = paper.TEST_RETURNS[env]
        run_paper = {
            m: returns[paper.METHOD_NAMES[m]]
            for m in means.index
            if paper.METHOD_NAMES.get(m) in returns
        }
        with_paper = [b for b in ranked["baseline"] if b in run_paper]
        best = max(with_paper, key=run_paper.get)
        shown = ranked.set_index("baseline").loc[best]
        iterations = run_iterations(runs, ev.returns_dir, env)
        paper_iterations = Config.for_scale("paper").iterations
        cannot = bool(means.max() < min(run_paper.values()))
        decided = ranked[ranked["verdict"] != "undecided"]
        if cannot:
            verdict = CANNOT_COMPARE
            lo, hi = means.idxmin(), means.idxmax()
            why = (
                f"No method learns to run: the means, {signed(means[lo])} ({name(lo)}) to "
                f"{signed(means[hi])} ({name(hi)}), lie below the paper's "
                f"{number(min(run_paper.values()))} to {number(max(run_paper.values()))}, "
                f"after {iterations} of its {paper_iterations} iterations"
                + (
                    "; a decided pair says which method fails least, not which runs best."
                    if len(decided)
                    else "."
                )
            )
        elif control.stored and not control.holds:
            # results/control_rule.md: where the control fails, no order is read.
            verdict = CANNOT_COMPARE
            why = (
                "The known-parameters control does not hold: its interval contains 0, so these "
                f"runs ({iterations} iterations, {len(control.seeds)} control seeds) do not "
                "show that even the true parameters beat PETS, and the pairs are not read."
            )
        else:
            verdict = combined_verdict(ranked["verdict"])
            gaps = {b: paper_gap(env, b) for b in ranked["baseline"]}
            above = [
                b
                for b, r in ranked.set_index("baseline").iterrows()
                if gaps[b] is not None and r["ci_high_corrected"] < gaps[b]
            ]
            n = int(ranked["n_seeds"].min())
            count = "None" if decided.empty else str(len(decided))
            why = (
                f"{count} of the {len(ranked)} ranked pairs "
                + ("is" if len(decided) <= 1 else "are")
                + f" decided at {n} seeds, after {iterations} of the paper's {paper_iterations} "
                "iterations"
            )
            if above:
                why += "; the Holm intervals exclude the paper's leads over " + _and(
                    f"{name(b)} ({signed(gaps[b])})" for b in above
                )
            why += "."
        ria_mean = means.get("ria", float("nan"))
        return Finding(
            key=f"returns_{env}",
            claim=f"RIA earns the highest return on {_env_name(env)}'s unseen settings",
            paper=f"RIA {number(returns['RIA'])}, {name(best)} {number(run_paper[best])}",
            ours=(
                f"RIA {signed(ria_mean)}, {name(best)} {signed(means[best])}; RIA − "
                f"{name(best)} {_fmt(shown['mean_diff'], 'test_return')}, Holm "
                + interval_text(
                    shown["ci_low_corrected"], shown["ci_high_corrected"], "test_return"
                )
                + f", {int(shown['n_seeds'])} seeds"
            ),
            verdict=verdict,
            why=why,
            family=f"returns, {env}",
            n_comparisons=len(ranked),
            n_decided=len(decided),
            n_seeds=int(ranked["n_seeds"].min()),
            mean_diff=float(shown["mean_diff"]),
            holm_low=float(shown["ci_low_corrected"]),
            holm_high=float(shown["ci_high_corrected"]),
            extra={
                "shown_baseline": best,
                "means": {m: float(v) for m, v in means.items()},
                "seeds": {m: int(v) for m, v in seeds.items()},
                "paper_returns": run_paper,
                "iterations": iterations,
                "paper_iterations": paper_iterations,
                "decided": list(decided["baseline"]),
            },
        )

    build.__name__ = f"returns_row_{env}"
    return build


def control_row(env: str) -> RowBuilder:
    """The builder of the known-parameters control of ``env``'s returns
    (:mod:`ria_core.experiment.control`), read before any returns row: does the best context
    there is, the true parameters, earn more than no context (PETS) at this budget? The paper
    has no such control; the verdict is ``"supported"`` where it holds, ``"not shown"`` where
    its interval contains 0, and ``"cannot compare"`` where it was not run."""

    def build(ev: FindingsEvidence) -> Finding:
        c = read_control(ev.returns(env), env)
        level = f"{100 * CONTROL_LEVEL:.1f}%"
        if not c.stored:
            return Finding(
                key=f"control_{env}",
                claim=f"A known context helps the planner on {_env_name(env)} (the control)",
                paper="— (no such control)",
                ours="not run",
                verdict=CANNOT_COMPARE,
                why=f"No known-parameters run on {_env_name(env)}: its returns rows are read "
                "without a control.",
                family=f"returns, {env}",
            )
        verdict = "supported" if c.holds else "not shown"
        why = (
            "The true parameters beat no context: a context can show in these returns."
            if c.holds
            else "Its interval contains 0: these runs do not show that even the true "
            "parameters beat no context, so no order of the context methods is read."
        )
        return Finding(
            key=f"control_{env}",
            claim=f"A known context helps the planner on {_env_name(env)} (the control)",
            paper="— (no such control)",
            ours=(
                f"known parameters − PETS {signed(c.mean_diff)}, {level} interval "
                + interval_text(c.ci_low, c.ci_high, "test_return")
                + f", {len(c.seeds)} seeds"
            ),
            verdict=verdict,
            why=why,
            family=f"returns, {env}",
            n_comparisons=1,
            n_decided=int(c.ci_low > 0 or c.ci_high < 0),
            n_seeds=len(c.seeds),
            mean_diff=c.mean_diff,
            holm_low=c.ci_low,
            holm_high=c.ci_high,
            extra={"holds": c.holds, "status": c.status, "differences": list(c.differences)},
        )

    build.__name__ = f"control_row_{env}"
    return build


def control_sentences(row: pd.Series) -> str:
    """What the results chapter says of a control row of :func:`findings_table`
    (:func:`control_row`), generated from it so that text and table cannot disagree."""
    env = row["family"].split(", ")[-1]
    extra = row["extra"] if isinstance(row["extra"], dict) else {}
    status = extra.get("status", "not run")
    head = (
        "The paper compares learned contexts without asking whether any context could help "
        "the planner at this budget. A control answers that first: the same model and planner "
        "given the true parameters of each setting instead of a learned context "
        "(`known_params`), against PETS, which has no context."
    )
    if status == "not run":
        return head + (
            f" It has not been run on {_env_name(env)}, so {_env_name(env)}'s returns row "
            "is read without it."
        )
    if status == "too few seeds":
        return head + f" On {_env_name(env)} it has one seed so far ({row['ours']}): no interval."
    if status == "holds":
        return head + (
            f" On {_env_name(env)} it holds: {row['ours']}. A context can show in these "
            "returns, so the returns row is read."
        )
    return head + (
        f" On {_env_name(env)} it does not hold: {row['ours']}. The interval contains 0, so "
        "these runs do not show that even the true parameters beat no context; they cannot "
        "show a context effect, and no order of the context methods is read from them. "
        "Whether that is the budget or too few seeds, more seeds of the control say."
    )


ROWS: list[RowBuilder] = [
    clustering_row("no_intervention"),
    clustering_row("cadm"),
    clustering_row("tmcl"),
    prediction_row,
    control_row("pendulum"),
    returns_row("pendulum"),
    returns_row("halfcheetah"),
]
"""The book's rows, in order. Append a builder (a function of an :class:`FindingsEvidence` that
returns a :class:`Finding`) for a new claim, or pass ``rows=`` to :func:`findings_table`."""

COLUMNS: dict[str, str] = {
    "claim": "Claim of the paper",
    "paper": "The paper",
    "ours": "Ours, with its Holm interval",
    "verdict": "Verdict",
    "why": "Why",
}
"""The columns a reader sees -> their titles."""


def findings_table(
    study_dir: str | Path, returns_dir: str | Path, rows: Sequence[RowBuilder] | None = None
) -> pd.DataFrame:
    """The findings table: one row per builder of ``rows`` (default :data:`ROWS`), indexed by
    its ``key``, with the columns of :class:`Finding` (:data:`COLUMNS` first)."""
    ev = FindingsEvidence(Path(study_dir), Path(returns_dir))
    findings = [build(ev) for build in (ROWS if rows is None else rows)]
    table = pd.DataFrame([asdict(f) for f in findings]).set_index("key")
    bad = set(table["verdict"]) - set(VERDICTS)
    if bad:
        raise ValueError(f"unknown verdicts {sorted(bad)}; allowed: {', '.join(VERDICTS)}")
    return table


def findings_markdown(table: pd.DataFrame) -> str:
    """The reader's columns of :func:`findings_table` as a Markdown table, verdicts in bold."""
    head = "| " + " | ".join(COLUMNS.values()) + " |"
    rule = "| " + " | ".join("---" for _ in COLUMNS) + " |"
    lines = [head, rule]
    for _, row in table.iterrows():
        cells = [str(row[c]).replace("|", "\\|") for c in COLUMNS]
        cells[list(COLUMNS).index("verdict")] = f"**{row['verdict']}**"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def findings_html(table: pd.DataFrame, caption: str = "") -> str:
    """The reader's columns of :func:`findings_table` as an HTML table (what a notebook
    displays: the book renders a displayed Markdown table as plain text), verdicts in bold,
    every cell escaped, with an optional ``caption``."""
    head = "".join(f"<th>{escape(title)}</th>" for title in COLUMNS.values())
    body = []
    for _, row in table.iterrows():
        cells = [escape(str(row[c])) for c in COLUMNS]
        cells[list(COLUMNS).index("verdict")] = f"<strong>{cells[3]}</strong>"
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    top = f"<caption>{escape(caption)}</caption>" if caption else ""
    return (
        f'<table class="findings-table">{top}<thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table>"
    )


def findings_verdict_counts(table: pd.DataFrame) -> dict[str, int]:
    """How many rows of ``table`` have each verdict of :data:`VERDICTS` (zeros included)."""
    return {v: int((table["verdict"] == v).sum()) for v in VERDICTS}


def sweep_minutes(n_runs: int, jobs: int, bench_file: str | Path) -> float:
    """Minutes a ``ria sweep`` of ``n_runs`` study runs takes with ``--jobs jobs`` on a machine
    like the benchmark's, projected from one measured run (``bench/results/study_run-*.json``,
    its ``seconds.total`` on one thread): the runs go ``jobs`` at a time, each as long as the
    measured one (one thread each, one per core)."""
    if n_runs < 1 or jobs < 1:
        raise ValueError("n_runs and jobs must be at least 1")
    seconds = float(json.loads(Path(bench_file).read_text())["seconds"]["total"])
    rounds = -(-n_runs // jobs)  # ceil
    return rounds * seconds / 60


def _and(items: Iterable[str]) -> str:
    """ "a", "a and b", "a, b and c"."""
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def _env_name(env: str) -> str:
    return {"pendulum": "the pendulum", "halfcheetah": "HalfCheetah"}.get(env, env)
