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
# # Research record: HalfCheetah and Cripple HalfCheetah
#
# The study's two MuJoCo families, read as the pendulum's ({doc}`r2_study_results`). First
# the re-run, then the earlier study, then which verdicts changed between them.

# %% tags=["hide-input"]
from pathlib import Path

from IPython.display import Markdown, display

from ria_core import (
    MEASURED,
    MEASURED_NAMES,
    as_text,
    load_results,
    paired_comparisons,
    prediction_table,
    study_clustering_table,
)
from ria_core.experiment.record_earlier import METRIC_NAMES, load_earlier
from ria_core.experiment.record_mujoco import (
    central_line,
    changed_rows,
    changes_line,
    changes_text,
    context_facts,
    context_text,
    drift_line,
    earlier_ari_lines,
    family_reading,
    knn_view,
    mujoco_changes,
    pooled_reading,
    summary_text,
    test_transition_lines,
)
from ria_core.experiment.record_rerun import MUJOCO_PLAN, load_rerun, mujoco_seeds
from ria_core.experiment.record_text import (
    ablation_sentences,
    answer_sentences,
    corrected_view,
    robustness_sentence,
    say,
    verdict_sentences,
)

RESULTS = Path("..") / "results"
BALANCED, RERUN = RESULTS / "study", RESULTS / "study_t2"
study, _ = load_earlier(RESULTS)
balanced = load_rerun(BALANCED).estimates  # the pendulum's, for contrast

# %% [markdown]
# (record-mujoco-rerun)=
# ## The re-run
#
# The last lines of `results/study.sh` plan `ria`, `no_intervention` and CaDM at 5 seeds,
# and `ria_symmetric` and TMCL at 3 ({doc}`r2_study_results` says how many are stored). Per
# family, from the runs stored:
#
# - the measures' table, the test error {ref}`normalised <record-normalised-error>`;
# - the comparisons the paper ranks whose two methods are stored, Holm-corrected within the
#   family;
# - which verdicts change under the pendulum's other readings ({ref}`record-robustness`:
#   the final step alone, one curve point earlier, K-means refitted, and the repeat with
#   other float rounding). As for the pendulum, the repeat is `ria` and `no_intervention` at
#   seeds 0-2 made again on two threads (`results/study_t2`), their six runs put in place
#   of their originals.
#
# After each family's robustness sentence a line says how far those reruns moved, per
# measure, against the spread between seeds. That is the median |drift| over the std of the
# measure's five seeds, the two methods' stds averaged, as in the pendulum's table.

# %% tags=["remove-cell"]
_t2 = load_results(RERUN)
assert set(_t2["env"]) == {"pendulum", "halfcheetah", "cripple_halfcheetah"}, set(_t2["env"])
assert (_t2.groupby("env").size() == 6).all(), _t2.groupby("env").size()

# %% tags=["hide-input"]
mujoco_rerun = ["cripple_halfcheetah", "halfcheetah"]
readings = {env: family_reading(BALANCED, RERUN, env) for env in mujoco_rerun}
for env, reading in readings.items():
    display(Markdown(f"**{env}**, the re-run's measures (mean ± std over seeds):"))
    display(reading.table)
    display(corrected_view(reading.answer, MEASURED_NAMES))
    display(Markdown(answer_sentences(reading.answer, MEASURED_NAMES)))
    display(Markdown(robustness_sentence(reading.robust)))
    if reading.drift is not None:
        display(Markdown(drift_line(reading)))
    if not reading.ablations.empty:  # the one ablation the plan stores here: the symmetric head
        display(Markdown(f"**{env}**, the ablation stored (Holm within its own family):"))
        display(corrected_view(reading.ablations, MEASURED_NAMES))
        display(Markdown(ablation_sentences(reading.ablations, MEASURED_NAMES)))

# %% tags=["remove-cell"]
# Both families stored, with the float-rounding repeat of each (six reruns, five measures).
_all_envs = set(load_results(BALANCED)["env"]) - {"pendulum"}
assert sorted(_all_envs) == mujoco_rerun, _all_envs
for _r in readings.values():
    assert _r.drift is not None and _r.n_reruns == 6, _r.env
    assert len(_r.drift) == len(MEASURED)
    assert not _r.ablations.empty, _r.env  # ria_symmetric - ria is stored on both

# %% [markdown]
# What the two families show beyond the verdicts, over every method stored. First, how often
# each method's contexts name their setting, beside chance. Then, for HalfCheetah, where its
# test error comes from: per method, the mean and the median one-step error, normalised; the
# smallest mean error (over seeds) of a light test setting (mass and damping 0.2 to 0.5,
# below the training range) over the largest of a heavy one (1.5 to 1.8, above it); and the
# smallest spread over seeds (std) of a light setting's error beside the largest of a heavy
# one's.

# %% tags=["hide-input"]
facts = context_facts(BALANCED)
display(knn_view(facts).map("{:.3g}".format))
display(facts["hc_sources"].map("{:.3g}".format))
_pend_knn = balanced.groupby("method")["knn_train"].mean()
display(Markdown(context_text(facts, float(_pend_knn.min()))))

# %% tags=["remove-cell"]
_cr, _hc = facts["knn"].loc["cripple_halfcheetah"], facts["knn"].loc["halfcheetah"]
_cr_chance = facts["chance"].loc["cripple_halfcheetah", "chance_test"]
_hcc = facts["chance"].loc["halfcheetah"]
cr_misses = facts["cr_misses"]
assert len(cr_misses) <= 1 and (cr_misses["ari_train"] < 0.5).all(), cr_misses  # "merges"
assert (_cr["knn_test"] <= _cr_chance).all(), _cr  # "at or below chance"
assert (_hc["knn_train"] > _hcc["chance_train"]).all(), _hc
assert (_hc["knn_test"] > _hcc["chance_test"]).all(), _hc
assert _hc["knn_train"].max() < _pend_knn.min() - 0.2, (_hc, _pend_knn)  # "far less often"
assert facts["hc_masses"] == {0.2, 0.3, 0.4, 0.5, 1.5, 1.6, 1.7, 1.8}, facts["hc_masses"]
_src = facts["hc_sources"]
_ratio_hc, _median, _mean_hc = (
    _src["light min / heavy max"],
    _src["test error, median"],
    _src["test error, mean"],
)
assert (_ratio_hc > 10).all(), _ratio_hc
assert (_ratio_hc.drop(_ratio_hc.idxmin()) > 100).all(), _ratio_hc  # "the others over 100"
# "the lowest by far, though its median is not the lowest; the gap decides nothing"
assert _mean_hc.min() < 0.1 * _mean_hc.drop(_mean_hc.idxmin()).min(), _mean_hc
assert _median.idxmin() != _mean_hc.idxmin(), _median
_vs_low = readings["halfcheetah"].answer.query(
    "baseline == @_mean_hc.idxmin() and metric == 'pred_error_norm_test'"
)
assert _mean_hc.idxmin() != "ria" and len(_vs_low) == 1, _vs_low
assert _vs_low["verdict"].iloc[0] == "undecided" and _vs_low["n_seeds"].iloc[0] == 3, _vs_low
assert (_src["light min std"] > _src["heavy max std"]).all(), _src

# %% [markdown]
# (record-mujoco-earlier)=
# ## The earlier study
#
# The same tables for the two MuJoCo families of the earlier study, with fewer methods and
# seeds (the counts are printed in {ref}`record-provenance`; a pair with fewer than two
# shared seeds is "undecided" by construction). `ria report results/earlier/study` prints
# them in full, with all three clustering splits.

# %% tags=["hide-input"]
other_families = [env for env in sorted(study["env"].unique()) if env != "pendulum"]
family_comparisons = {}
for env in other_families:
    for split in ("train", "test"):
        display(Markdown(f"**{env}, clustering of z_hat, {split} settings**"))
        display(as_text(study_clustering_table(study, env, split)).drop(columns="homogeneity"))
    display(Markdown(f"**{env}, one-step prediction error**"))
    display(as_text(prediction_table(study, env), fmt=".3g"))
    family_comparisons[env] = paired_comparisons(study, env, correction="none")
    display(Markdown(f"**{env}**\n\n" + verdict_sentences(family_comparisons[env], METRIC_NAMES)))

# %% [markdown]
# On both MuJoCo families the one-step test error is several times the train error for
# every method, and on HalfCheetah tens to thousands of times. The held-out test transitions
# there are two episodes of 1,000 steps (`eval_transitions` = 2,000), in the first two test
# settings. Those lie outside the training settings (HalfCheetah: a mass and damping far
# below the training range; Cripple HalfCheetah: joints never crippled in training). The
# lines below print them and the smallest ratio.

# %% tags=["hide-input"]
for line in test_transition_lines(study, other_families):
    say(line)

# %% tags=["remove-cell"]
for env in other_families:
    sub = study[study["env"] == env]
    assert (sub["pred_error_test"] > 2 * sub["pred_error_train"]).all(), env
    if env == "halfcheetah":
        assert (sub["pred_error_test"] > 10 * sub["pred_error_train"]).all()
        assert (sub["pred_error_test"] > 1000 * sub["pred_error_train"]).any()

# %% [markdown]
# What else the two families show, over every stored run of each (the ranges are printed
# below):
#
# - On **Cripple HalfCheetah** every method clusters the four training settings (which leg
#   joint is crippled) almost perfectly, and the two test settings (joints never crippled in
#   training) hardly better than chance. The context names the dynamics it was trained on,
#   but does not tell two new ones apart.
# - On **HalfCheetah** the contexts cluster poorly for every method, even on the training
#   settings, far below `ria` on the pendulum (its lowest training-settings ARI there is
#   printed beside).

# %% tags=["hide-input"]
for line in earlier_ari_lines(study, other_families):
    say(line)
say(central_line(family_comparisons))

# %% tags=["remove-cell"]
_pendulum_ria = study[(study["env"] == "pendulum") & (study["method"] == "ria")]
_c = study[study["env"] == "cripple_halfcheetah"]
assert _c["cluster_train_ari"].min() > 0.95 and _c["cluster_test_ari"].max() < 0.15, _c
_h = study[study["env"] == "halfcheetah"]
assert _h["cluster_train_ari"].max() < 0.45, _h["cluster_train_ari"]
assert _h["cluster_train_ari"].max() < _pendulum_ria["cluster_train_ari"].min() - 0.2

# %% [markdown]
# (record-mujoco-changes)=
# ## What changed
#
# The earlier study's verdicts as this book read them (raw 95% intervals; ARIs of one
# K-means fit at the final step, the raw test error of two episodes in the most extreme
# test settings) beside the re-run's Holm-corrected ones. Shown on the measures both have
# and the pairs both stored ("—": the earlier study has no such pair):

# %% tags=["hide-input"]
answers = {env: r.answer for env, r in readings.items()}
mujoco_changes_table = mujoco_changes(family_comparisons, answers)
display(mujoco_changes_table)
say(changes_line(mujoco_changes_table, answers))
pooled_old = family_comparisons["halfcheetah"].set_index(["baseline", "metric"])
pooled_old_row = pooled_old.loc[("no_intervention", "ari_both")]
pooled_new_row = pooled_reading(BALANCED).iloc[0]
display(Markdown(changes_text(mujoco_changes_table, pooled_old_row, pooled_new_row)))

# %% tags=["remove-cell"]
# "its one decided verdict there" (the summary): the earlier study's only decided MuJoCo
# verdict on a pair the paper ranks, on a measure the re-run's verdicts leave out.
_old_decided = [
    (env, r["baseline"], r["metric"], r["verdict"])
    for env, t in family_comparisons.items()
    for _, r in t[(t["method"] == "ria") & (t["verdict"] != "undecided")].iterrows()
]
assert _old_decided == [("halfcheetah", "no_intervention", "ari_both", "contradicts")], _old_decided
assert "ari_both" not in MEASURED  # "a measure the re-run's verdicts leave out"
assert pooled_new_row["baseline"] == "no_intervention" and pooled_new_row["metric"] == "ari_both"
_both, _, _ = changed_rows(mujoco_changes_table)
assert set(_both["earlier study (raw)"]) <= {"agrees", "contradicts", "undecided"}

# %% [markdown]
# ## In one line
#
# The MuJoCo families of the re-run, with the changes from the earlier study:

# %% tags=["hide-input"]
display(
    Markdown(
        summary_text(
            readings,
            mujoco_seeds(BALANCED),
            sum(MUJOCO_PLAN.values()),
            mujoco_changes_table,
            pooled_new_row["verdict"],
        )
    )
)
