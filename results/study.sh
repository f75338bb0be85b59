#!/usr/bin/env bash
# The study of results/study and results/study_m1 (chapter 8): every run through `ria sweep`,
# resumable (rerun this script after a stop and it redoes only what is missing). About 3 hours
# on 2 cores; the order puts whole seeds of every method first, so a stop leaves usable tables.
set -euo pipefail
cd "$(dirname "$0")/.."
RIA=${RIA:-.venv/bin/ria}
PENDULUM=ria,ria_symmetric,no_intervention,no_intervention_symmetric,true_label,true_label_symmetric,cadm,tmcl,pets
CHEETAH=ria,ria_symmetric,no_intervention,cadm,tmcl
study() { $RIA sweep --scale study --jobs 2 "$@"; }
study --envs pendulum --methods $PENDULUM --seeds 0,1,2 --out results/study
# Ablations on pendulum: without the dist loss; with a one-step future segment (M = 1).
study --envs pendulum --methods ria_no_dist --seeds 0,1,2 --out results/study
study --envs pendulum --methods ria,ria_symmetric,no_intervention --seeds 0,1,2 \
    --out results/study_m1 --set future_length=1
study --envs pendulum --methods $PENDULUM,ria_no_dist --seeds 3,4 --out results/study
study --envs halfcheetah,cripple_halfcheetah --methods $CHEETAH --seeds 0,1 --out results/study
study --envs halfcheetah,cripple_halfcheetah --methods $CHEETAH --seeds 2 --out results/study
study --envs pendulum --methods ria,ria_symmetric,no_intervention --seeds 3,4 \
    --out results/study_m1 --set future_length=1
