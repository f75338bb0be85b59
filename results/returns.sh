#!/usr/bin/env bash
# The returns table of chapter 8 (zero-shot test returns on pendulum, the paper's Table 1):
# every run through `ria sweep --scale returns`, resumable (rerun this script after a stop and
# it redoes only what is missing; a run stopped after its training is only evaluated), all at
# one commit: run it from a clean checkout, since every run records its commit and whether the
# tree was clean. The protocol, and how its table is read, are fixed in chapter 6.
#
# Cost on 2 cores (2 runs at once, one thread each): about 21 minutes of one core a run
# (bench/results/returns_cost.json, projected); measured, 22-23 minutes a run with nothing else
# running (tmcl seed 2 and tmcl_no_adapt seed 0, metrics.json's wall_time), 31-46 beside other
# work. 40 runs (tmcl and tmcl_no_adapt are run apart: their MPC collections differ), about 7.5
# hours. The order puts the
# widest gap of the paper first (RIA against PETS), then seeds 0-2 of every method, then seed 3
# and seed 4 of every method (each pass adds a shared seed to every pair, since a pair is read
# on the seeds both its methods ran), then ria's seeds 5-9 (10 for ria, as the paper).
# Stored: all 40 runs, at 77c862b from a clean tree (2026-12-18 to 2026-12-24); their
# metrics.json wall times run from 10.6 to 46.1 minutes (median 20.7), by what ran beside them.
set -euo pipefail
cd "$(dirname "$0")/.."
RIA=${RIA:-.venv/bin/ria}
OUT=${OUT:-results/returns}
returns() { $RIA sweep --scale returns --envs pendulum --jobs 2 --out "$OUT" "$@"; }
returns --methods ria,pets --seeds 0,1,2
returns --methods no_intervention,cadm --seeds 0,1,2
returns --methods tmcl,tmcl_no_adapt,true_label --seeds 0,1,2
ALL=ria,no_intervention,cadm,pets,tmcl,tmcl_no_adapt,true_label
returns --methods $ALL --seeds 3
returns --methods $ALL --seeds 4
returns --methods ria --seeds 5,6,7,8,9
# HalfCheetah (the returns issue: ria, cadm and pets, if a run fits in about an hour): one run
# of the preset is projected at 54 minutes of one core (bench/results/returns_cost-halfcheetah.json),
# so the 9 runs below take about 8 hours of one core, 4 on both. Stored so far (77c862b, clean,
# 2026-12-24): ria and cadm at seeds 0-2, pets at seeds 0 and 1, 60.0-80.3 minutes each
# (metrics.json's wall_time; two at once, beside other work: the slowest ran beside notebook
# executions and the test suite). Owed: pets seed 2.
returns_hc() { $RIA sweep --scale returns --envs halfcheetah --jobs 2 --out "$OUT" "$@"; }
returns_hc --methods ria,cadm,pets --seeds 0,1
returns_hc --methods ria,cadm,pets --seeds 2
# The known-parameters control (issue 39; how it is read: results/control_rule.md, committed
# before its first run): known_params at seeds 0-4 beside the stored runs. Run from a clean
# checkout whose ria_core is the one imported (a worktree: PYTHONPATH=<worktree> with this
# venv), since a run records the commit and cleanliness of the code it imported.
returns --methods known_params --seeds 0,1,2,3,4
