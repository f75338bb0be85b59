#!/usr/bin/env bash
# The study of results/study (chapter 8): every run through `ria sweep`, resumable (rerun this
# script after a stop and it redoes only what is missing). About 2.5 hours on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
RIA=${RIA:-.venv/bin/ria}
PENDULUM=ria,ria_symmetric,no_intervention,no_intervention_symmetric,true_label,true_label_symmetric,cadm,tmcl,pets
# Pendulum, 5 seeds (3 first, so a stop leaves whole seeds of every method).
$RIA sweep --envs pendulum --methods $PENDULUM --seeds 0,1,2 --scale study --out results/study --jobs 2
$RIA sweep --envs pendulum --methods $PENDULUM --seeds 3,4 --scale study --out results/study --jobs 2
# HalfCheetah and Cripple HalfCheetah, 3 seeds.
$RIA sweep --envs halfcheetah,cripple_halfcheetah --methods ria,ria_symmetric,no_intervention,cadm,tmcl \
    --seeds 0,1,2 --scale study --out results/study --jobs 2
# Ablations on pendulum: without the dist loss; with a one-step future segment (M = 1).
$RIA sweep --envs pendulum --methods ria_no_dist --seeds 0,1,2,3,4 --scale study --out results/study --jobs 2
$RIA sweep --envs pendulum --methods ria,ria_symmetric,no_intervention --seeds 0,1,2 --scale study \
    --out results/study_m1 --set future_length=1 --jobs 2
