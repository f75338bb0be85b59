"""The `ria` command line: help, envs, and refusing to overwrite runs."""

import dataclasses
import json
import subprocess
import sys

import pytest

from ria_core.experiment.cli import main


def test_help_runs():
    out = subprocess.run(
        [sys.executable, "-m", "ria_core.experiment.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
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


# ---------------------------------------------------------------------- options from Config
def test_config_options_override_the_scale_preset_and_keep_the_rest():
    from ria_core.experiment.cli import _config_from_args, build_parser
    from ria_core.method.config import Config

    argv = ["train", "--scale", "book", "--beta", "0.3", "--model.z-dim", "5", "--out", "r"]
    config = _config_from_args(build_parser().parse_args(argv))
    assert config == Config.for_scale("book", beta=0.3, model={"z_dim": 5})
    # The book preset's own values where no option was given (they differ from smoke's).
    assert (config.batch_size, config.model.hidden_dim, config.planner.horizon) == (128, 200, 12)
    argv = ["train", "--scale", "smoke", "--planner.cem.population", "8", "--no-eval-returns"]
    argv += ["--model.encoder-hidden", "16,8", "--acde-states", "none", "--out", "r"]
    config = _config_from_args(build_parser().parse_args(argv))
    assert config == Config.for_scale(
        "smoke",
        planner={"cem": {"population": 8}},
        eval_returns=False,
        model={"encoder_hidden": (16, 8)},
        acde_states=None,
    )


def test_train_writes_the_options_into_config_json(tmp_path):
    out = tmp_path / "run"
    tiny = ["--iterations", "1", "--epochs-per-iteration", "1", "--max-steps-per-epoch", "1"]
    tiny += ["--collect", "random", "--episodes-per-iteration", "2"]
    argv = ["train", "--scale", "smoke", "--beta", "0.3", "--model.z-dim", "5", *tiny]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    stored = json.loads((out / "config.json").read_text())
    assert (stored["beta"], stored["model"]["z_dim"], stored["iterations"]) == (0.3, 5, 1)
    assert (stored["batch_size"], stored["model"]["hidden_dim"]) == (32, 32)  # smoke's


def test_train_help_shows_every_knob_with_its_docstring(capsys):
    from ria_core.experiment.cli import _field_docs
    from ria_core.method.config import Config, ModelConfig
    from ria_core.planning.cem import CEMConfig

    with pytest.raises(SystemExit) as exit_:
        main(["train", "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "--model.z-dim N Dimension of the context vector z_hat (paper: 10). [default 10]" in text
    assert "--planner.cem.population N Candidates drawn per problem and iteration." in text
    assert (
        "[presets: smoke 2, book 4, study 1, returns 5, shared 1, paper 20]" in text
    )  # --iterations
    for cls, prefix in ((Config, ""), (ModelConfig, "model."), (CEMConfig, "planner.cem.")):
        docs = _field_docs(cls)
        assert docs, cls
        for name, doc in docs.items():
            if dataclasses.is_dataclass(getattr(cls(), name)) or name == "scale":
                continue
            assert f"--{prefix}{name.replace('_', '-')}" in text
            assert doc.split()[0].strip("`") in text


def test_sweep_takes_config_options():
    from ria_core.experiment.cli import _option_overrides, build_parser

    argv = ["sweep", "--out", "x", "--beta", "0.3", "--model.z-dim", "4"]
    args = build_parser().parse_args([*argv, "--model.head", "symmetric"])
    overrides = _option_overrides(args)
    assert overrides["beta"] == 0.3
    assert overrides["model"] == {"z_dim": 4, "head": "symmetric"}
    assert not {"env", "method", "seed", "scale"} & set(overrides)  # the sweep's own
