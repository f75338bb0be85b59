"""The `ria` command line: help, envs, and refusing to overwrite runs."""

import json
import subprocess
import sys

import pytest

from ria_core.cli import main


def test_help_runs():
    out = subprocess.run(
        [sys.executable, "-m", "ria_core.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "train" in out.stdout and "envs" in out.stdout


def test_envs_lists_families(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    for name in (
        "pendulum",
        "halfcheetah",
        "cripple_halfcheetah",
        "ant",
        "slim_humanoid",
        "hopper",
    ):
        assert name in out


def test_bad_method_is_a_clear_error(tmp_path):
    with pytest.raises(SystemExit, match="unknown method 'nope'; allowed: ria"):
        main(["train", "--method", "nope", "--scale", "smoke", "--out", str(tmp_path / "r")])


def test_train_refuses_to_overwrite(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.json").write_text(json.dumps({"env": "other"}))
    with pytest.raises(SystemExit, match="different config"):
        main(["train", "--scale", "smoke", "--out", str(out)])
