"""The smallest sweep that still trains, saves and evaluates two methods (pets and ria).

Shared by the sweep tests (tests/test_trust.py, tests/test_sweep_dask.py): a run of it takes a
few seconds, so killing, resuming and comparing sweeps stays cheap.
"""

import json

TINY = {
    "iterations": 2,
    "epochs_per_iteration": 1,
    "max_steps_per_epoch": 2,
    "collect": "random",
    "eval_returns": False,
    "eval_transitions": 50,
}
"""Config overrides of every run, on top of the smoke preset."""
METHODS = ("pets", "ria")
SWEEP = ["sweep", "--scale", "smoke", "--methods", ",".join(METHODS), "--seeds", "0"]
SWEEP += [arg for key, value in TINY.items() for arg in ("--set", f"{key}={json.dumps(value)}")]
"""``ria`` arguments of the tiny sweep, without ``--out``."""
