# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Research record: why the book's first runs could not show it
#
# The first versions of this book trained every model for 770 gradient steps with one-step
# targets ($M = 1$) and the paper's concat head. Their outputs contradicted the paper: the
# true-label oracle clustered worst, the head's logits did not separate pair types, the ACDE
# ranked two trajectories of one setting as farther apart than trajectories of different
# settings, and the dist loss rose. The stored sweep of those runs has been retired with its
# preset, so what follows is history: four root causes, each told with what the library's
# tests and the study measure today.
#
# The re-run's means over seeds of the measures the causes refer to, on the pendulum, at
# each run's final step (the ARIs best of 50 K-means restarts on the nine training settings
# and, pooled, with every test setting):

# %% tags=["hide-input"]
from pathlib import Path

from IPython.display import display

from ria_core import METHODS
from ria_core.experiment.record_ablations import rerun_ablations
from ria_core.experiment.record_rerun import load_rerun
from ria_core.experiment.record_text import mean_of, verdicts_of

RESULTS = Path("..") / "results"
b_runs = load_rerun(RESULTS / "study").runs
b_ablations, _, _ = rerun_ablations(RESULTS / "study", RESULTS / "study_m1")
PROBE_COLUMNS = {
    "cluster_ari": "ARI, pooled",
    "cluster_train_ari": "ARI, train settings",
    "w_auroc": "AUROC of w",
    "head_auroc": "AUROC of the head",
}
causes = b_runs.groupby("method")[list(PROBE_COLUMNS)].mean().rename(columns=PROBE_COLUMNS)
causes = causes.loc[[m for m in METHODS if m in causes.index]]
display(causes.round(3))

# %% [markdown]
# ## 1. The relational head cannot express similarity
#
# The paper's head is one linear layer on $[\hat z_i; \hat z_j]$, so its logit is
# $u(\hat z_i) + v(\hat z_j) + c$: additive. For any two contexts $a, b$,
# $\text{logit}(a,a) + \text{logit}(b,b) = \text{logit}(a,b) + \text{logit}(b,a)$, so it can
# never score both "same" pairs above both "different" pairs. On balanced, perfectly
# clustered contexts its best fit is the base rate: $u = v = 0$. The relation loss then gives
# $\hat z$ no gradient at all (`tests/test_head_gradient.py`). The gradient to $\hat z$ is
# below $10^{-14}$ for the concat head (chapter 4 prints it), and about $0.1$ for the
# symmetric head, whose logit falls with $\|P\hat z_i - P\hat z_j\|^2$. That is why the
# head's logits did not separate pair types (chapter 4). It is also why, even after 3,000
# steps, the concat head's AUROC stays below 0.7 (the last column; 0.5 is chance), while
# the symmetric head's is far above it.

# %% tags=["remove-cell"]
_head = causes["AUROC of the head"].dropna()
assert (_head[[m for m in _head.index if not m.endswith("_symmetric")]] < 0.7).all(), _head
for m in ("ria", "no_intervention", "true_label"):
    assert mean_of(b_runs, m, "head_auroc") < 0.7, (m, mean_of(b_runs, m, "head_auroc"))
    sym = f"{m}_symmetric"
    assert mean_of(b_runs, sym, "head_auroc") > mean_of(b_runs, m, "head_auroc") + 0.1, m

# %% [markdown]
# ## 2. Why the oracle had no advantage
#
# `true_label` is told which samples share an environment. But it learns from that label
# only through the same concat head (cause 1), which cannot use it, and through its dist
# loss. In the re-run, after 3,000 steps, `true_label` clusters the training settings about
# as well as `ria`, not better: its mean ARI is within 0.1 of `ria`'s (the table above), and
# none of its five comparisons with `ria` is decided ({doc}`r7_ablations`). With the
# symmetric head, which can use the label, it is not measurably better either.

# %% tags=["remove-cell"]
_oracle_gap = mean_of(b_runs, "true_label", "cluster_train_ari") - mean_of(
    b_runs, "ria", "cluster_train_ari"
)
assert -0.1 < _oracle_gap <= 0, _oracle_gap
assert (verdicts_of(b_ablations, "true_label", "ria") == "undecided").all()
assert len(verdicts_of(b_ablations, "true_label", "ria")) == 5
assert (verdicts_of(b_ablations, "true_label_symmetric", "true_label") == "undecided").all()

# %% [markdown]
# ## 3. Why the ACDE can rank a batch the wrong way round
#
# One batch is one draw (chapter 3 counts how often this build's model inverts the order
# over many batches). The AUROC of $w$ says how often a same-environment pair is more similar
# than a different-environment pair, over *all* pairs. In the re-run it is well above chance
# but below 0.9 for every method, so a single batch can still rank a pair the wrong way
# round. It is about as high for the methods without any intervention (`no_intervention` and
# `no_intervention_symmetric`, within 0.03 of `ria`). So the separation of environments by
# the ACDE comes from the model learning to use $\hat z$, not from the intervention term.

# %% tags=["remove-cell"]
_w = causes["AUROC of w"].dropna()
assert _w.between(0.7, 0.9).all(), _w
for m in ("no_intervention", "no_intervention_symmetric"):
    assert abs(_w[m] - _w["ria"]) < 0.03, (m, _w[m], _w["ria"])

# %% [markdown]
# ## 4. Why the dist loss rose
#
# Every ACDE starts near 0, because an untrained $\hat f$ ignores $\hat z$, and grows as
# $\hat f$ learns to use it; the dist loss is one of them. Relative to the mean ACDE of all
# pairs it falls (chapter 5 measures both, live and in the stored study runs). It was never
# a bug, but the book's text said the raw value falls.
#
# ## What was missing
#
# None of the four was a coding error. Cause 1 is a property of the paper's head, which the
# `ria` method keeps because it is the paper's (`ria_symmetric` is the alternative). What
# was missing was Algorithm 1's future segment ($M = 1$ instead of the authors' $M = 5$).
# It is now the `future_length` knob with its tests (`tests/test_future.py`: a hand-built
# batch shows the alignment, and $M = 1$ reproduces the earlier losses bit for bit). Its
# effect is the $M = 1$ ablation of {doc}`r7_ablations`.
