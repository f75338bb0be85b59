#!/usr/bin/env bash
# The shared-data returns protocol (issue 39): every method of a seed trains once on one fixed
# dataset (--scale shared: 20 random-action and 20 noisy true-physics MPC episodes on the
# training settings), then plans zero-shot on all 16 pendulum test settings. How it is read,
# the pilot included, was fixed in results/control_rule.md before any of these runs.
# Resumable: a rerun redoes only what is missing. Run from a clean checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
RIA=${RIA:-.venv/bin/ria}
shared() { $RIA sweep --scale shared --envs pendulum --jobs 2 "$@"; }
# The pilot (rule 6): known_params and pets on seeds 100-102 at 25, 50 and 100 epochs, in that
# order; the table's budget is the smallest at which the control holds on the pilot's seeds.
for epochs in 25 50 100; do
    shared --methods known_params,pets --seeds 100,101,102 --epochs-per-iteration "$epochs" \
        --out "results/shared_pilot/e$epochs"
done
# The table (rule 7), at the budget the pilot chose (EPOCHS; set it from the pilot):
EPOCHS=${EPOCHS:?set EPOCHS to the budget the pilot chose}
shared --methods known_params,pets,ria --seeds 0,1,2,3,4,5,6,7,8,9 \
    --epochs-per-iteration "$EPOCHS" --out results/shared
shared --methods no_intervention,true_label,cadm,tmcl,tmcl_no_adapt --seeds 0,1,2,3,4 \
    --epochs-per-iteration "$EPOCHS" --out results/shared
