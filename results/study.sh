#!/usr/bin/env bash
# The study of results/study and results/study_m1 (chapter 8): every run through `ria sweep`,
# resumable (rerun this script after a stop and it redoes only what is missing). About 5 hours
# on 2 cores in all. The order puts what the book needs first (the pendulum with 3 seeds, the
# ablations, 5 seeds of the central pair, the MuJoCo families), so a stop leaves usable tables.
# The stored results hold everything up to the line marked "stored up to here".
set -euo pipefail
cd "$(dirname "$0")/.."
RIA=${RIA:-.venv/bin/ria}
PENDULUM=ria,ria_symmetric,no_intervention,no_intervention_symmetric,true_label,true_label_symmetric,cadm,tmcl,pets
CHEETAH=ria,ria_symmetric,no_intervention,cadm,tmcl
FAMILIES=halfcheetah,cripple_halfcheetah
study() { $RIA sweep --scale study --jobs 2 "$@"; }
study --envs pendulum --methods $PENDULUM --seeds 0,1,2 --out results/study
# Ablations on pendulum: without the dist loss; with a one-step future segment (M = 1).
study --envs pendulum --methods ria_no_dist --seeds 0,1,2 --out results/study
study --envs pendulum --methods ria,no_intervention --seeds 0,1,2 \
    --out results/study_m1 --set future_length=1
# Seeds 3 and 4 of the central pair, then the MuJoCo families.
study --envs pendulum --methods ria,no_intervention --seeds 3,4 --out results/study
study --envs $FAMILIES --methods $CHEETAH --seeds 0 --out results/study
study --envs halfcheetah --methods ria,no_intervention --seeds 1 --out results/study
# Seeds 3-4 of every other pendulum method.
study --envs pendulum --methods $PENDULUM,ria_no_dist --seeds 3,4 --out results/study
study --envs pendulum --methods ria,no_intervention --seeds 3,4 \
    --out results/study_m1 --set future_length=1
# More seeds of the central pair, where one seed's noise decides most verdicts.
study --envs cripple_halfcheetah,halfcheetah --methods ria,no_intervention --seeds 1,2 \
    --out results/study
study --envs halfcheetah --methods ria_symmetric,cadm --seeds 1,2 --out results/study
study --envs pendulum --methods ria,no_intervention --seeds 5,6,7,8,9 --out results/study
study --envs pendulum --methods ria,no_intervention --seeds 5,6,7,8,9 \
    --out results/study_m1 --set future_length=1
study --envs halfcheetah,cripple_halfcheetah --methods ria,no_intervention --seeds 3,4 \
    --out results/study
study --envs pendulum --methods cadm,tmcl --seeds 5,6,7,8,9 --out results/study
# ---- stored up to here (2026-12-16), except cripple_halfcheetah tmcl seed 0; the lines
# below did not fit the sessions' budgets (TMCL on the MuJoCo families takes 20-45 minutes
# per run on 2 cores) ----
study --envs cripple_halfcheetah --methods tmcl --seeds 0 --out results/study
study --envs cripple_halfcheetah --methods ria_symmetric,cadm --seeds 1,2 --out results/study
study --envs $FAMILIES --methods tmcl --seeds 1,2 --out results/study
