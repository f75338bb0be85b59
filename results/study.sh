#!/usr/bin/env bash
# The study with the balanced measurement (results/study, and results/study_m1
# for the M = 1 ablation): every run through `ria sweep --scale study`, resumable (rerun this
# script after a stop and it redoes only what is missing), all at one commit: run it from a
# clean checkout, since every run records its commit and whether the tree was clean.
#
# Cost on 2 cores (2 runs at once, one thread each; pendulum ria about 4 minutes a run, CaDM 8,
# TMCL 17; HalfCheetah TMCL about 45): about 4.6 hours for pendulum and 4 for the two MuJoCo
# families. The order puts the verdicts' runs first: the pendulum central pair, CaDM and TMCL
# with 10 seeds, the M = 1 pair, the other pendulum methods with 5, then the MuJoCo families.
set -euo pipefail
cd "$(dirname "$0")/.."
RIA=${RIA:-.venv/bin/ria}
OUT=${OUT:-results/study}
study() { $RIA sweep --scale study --jobs 2 "$@"; }
SEEDS10=0,1,2,3,4,5,6,7,8,9
SEEDS5=0,1,2,3,4
# Stored so far (2026-12-18, all at commit 3ca2abe): the first four lines whole (pendulum ria,
# no_intervention and cadm, 10 seeds each; the M = 1 pair, 10 seeds each; the float-rounding
# rerun). That commit spelt the per-run knobs `--set future_length=1`; they are options now.
# TMCL's 10 seeds and the next line's six methods at 5 seeds (stored 2026-12-24, at 3ca2abe)
# are in $OUT, read by chapter 8: the pendulum is complete. The MuJoCo lines' runs go into
# $OUT as they finish (chapter 8 reads them per family, whatever is stored), run seed by seed
# (`--seeds 0`, then 1, ...) so that every pass adds a shared seed to every pair; after each
# landing, `ria report $OUT --robustness --rerun ${OUT}_t2` remakes the robustness files.
study --envs pendulum --methods ria,no_intervention --seeds $SEEDS10 --out $OUT
study --envs pendulum --methods cadm --seeds $SEEDS10 --out $OUT
study --envs pendulum --methods ria,no_intervention --seeds $SEEDS10 --out ${OUT}_m1 \
    --future-length 1
# The rerun with other float rounding (chapter 8; `ria report $OUT --robustness --rerun
# ${OUT}_t2`): the central pair's seeds 0-2 again, each run on two threads, one at a time.
$RIA sweep --scale study --jobs 1 --envs pendulum --methods ria,no_intervention --seeds 0,1,2 \
    --out ${OUT}_t2 --threads 2
study --envs pendulum --methods tmcl --seeds $SEEDS10 --out $OUT
study --envs pendulum --seeds $SEEDS5 --out $OUT \
    --methods ria_symmetric,no_intervention_symmetric,true_label,true_label_symmetric,pets,ria_no_dist
for seed in 0 1 2 3 4; do
    study --envs halfcheetah,cripple_halfcheetah --methods ria,no_intervention,cadm \
        --seeds $seed --out $OUT
done
for seed in 0 1 2; do
    study --envs halfcheetah,cripple_halfcheetah --methods ria_symmetric,tmcl --seeds $seed \
        --out $OUT
done
# The float-rounding rerun of the MuJoCo families, as the pendulum's above.
$RIA sweep --scale study --jobs 1 --envs halfcheetah,cripple_halfcheetah \
    --methods ria,no_intervention --seeds 0,1,2 --out ${OUT}_t2 --threads 2
exit 0

# ---- The earlier study (legacy measurement: K-means with 10 restarts on 2 episodes of 5
# training settings and one test setting per group; prediction errors on the first settings of
# a split), stored in results/earlier/study and results/earlier/study_m1 and read by chapter 8 until the study
# above replaces it. Its runs span many commits; `ria report` names them.
# cd "$(dirname "$0")/.."
# RIA=${RIA:-.venv/bin/ria}
# PENDULUM=ria,ria_symmetric,no_intervention,no_intervention_symmetric,true_label,true_label_symmetric,cadm,tmcl,pets
# CHEETAH=ria,ria_symmetric,no_intervention,cadm,tmcl
# FAMILIES=halfcheetah,cripple_halfcheetah
# study() { $RIA sweep --scale study --jobs 2 "$@"; }
# study --envs pendulum --methods $PENDULUM --seeds 0,1,2 --out results/earlier/study
# # Ablations on pendulum: without the dist loss; with a one-step future segment (M = 1).
# study --envs pendulum --methods ria_no_dist --seeds 0,1,2 --out results/earlier/study
# study --envs pendulum --methods ria,no_intervention --seeds 0,1,2 \
#     --out results/earlier/study_m1 --future-length 1
# # Seeds 3 and 4 of the central pair, then the MuJoCo families.
# study --envs pendulum --methods ria,no_intervention --seeds 3,4 --out results/earlier/study
# study --envs $FAMILIES --methods $CHEETAH --seeds 0 --out results/earlier/study
# study --envs halfcheetah --methods ria,no_intervention --seeds 1 --out results/earlier/study
# # Seeds 3-4 of every other pendulum method.
# study --envs pendulum --methods $PENDULUM,ria_no_dist --seeds 3,4 --out results/earlier/study
# study --envs pendulum --methods ria,no_intervention --seeds 3,4 \
#     --out results/earlier/study_m1 --future-length 1
# # More seeds of the central pair, where one seed's noise decides most verdicts.
# study --envs cripple_halfcheetah,halfcheetah --methods ria,no_intervention --seeds 1,2 \
#     --out results/earlier/study
# study --envs halfcheetah --methods ria_symmetric,cadm --seeds 1,2 --out results/earlier/study
# study --envs pendulum --methods ria,no_intervention --seeds 5,6,7,8,9 --out results/earlier/study
# study --envs pendulum --methods ria,no_intervention --seeds 5,6,7,8,9 \
#     --out results/earlier/study_m1 --future-length 1
# study --envs halfcheetah,cripple_halfcheetah --methods ria,no_intervention --seeds 3,4 \
#     --out results/earlier/study
# study --envs pendulum --methods cadm,tmcl --seeds 5,6,7,8,9 --out results/earlier/study
# # ---- stored up to here (2026-12-16), except cripple_halfcheetah tmcl seed 0; the lines
# # below did not fit the sessions' budgets (TMCL on the MuJoCo families takes 20-45 minutes
# # per run on 2 cores) ----
# study --envs cripple_halfcheetah --methods tmcl --seeds 0 --out results/earlier/study
# study --envs cripple_halfcheetah --methods ria_symmetric,cadm --seeds 1,2 --out results/earlier/study
# study --envs $FAMILIES --methods tmcl --seeds 1,2 --out results/earlier/study
