"""The smallest sweep that still trains, saves and evaluates two methods (pets and ria).

Shared by the sweep tests (tests/test_trust.py, tests/test_sweep_dask.py): a run of it takes a
few seconds, so killing, resuming and comparing sweeps stays cheap.
"""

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


def _option(key: str, value: object) -> list[str]:
    """``ria`` options for the Config knob ``key`` (``--eval-returns`` / ``--no-eval-returns``
    for a bool)."""
    flag = key.replace("_", "-")
    if isinstance(value, bool):
        return [f"--{flag}" if value else f"--no-{flag}"]
    return [f"--{flag}", str(value)]


SWEEP += [arg for key, value in TINY.items() for arg in _option(key, value)]
"""``ria`` arguments of the tiny sweep, without ``--out``."""
