"""Bad input on the ``ria`` command line: one line on stderr naming the value, no traceback,
and no work started (no run folder written)."""

import argparse
import dataclasses
import sys
import typing

import pytest
import torch

from ria_core.experiment.cli import _option_overrides, build_parser, main
from ria_core.method.config import MAX_SEED

SMOKE = ["--scale", "smoke", "--quiet"]


def _refused(argv, capsys) -> tuple[int, str]:
    """Run ``ria ARGV``; it must end in SystemExit (any other exception fails the test) with
    one line on stderr, no traceback. Returns the exit status and that line."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    assert str(exit_.value) == lines[0]  # the SystemExit carries the same line
    return exit_.value.code, lines[0]


def _a_file(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("not a folder\n")
    return path


# Each case: the arguments after `ria`, then the text the message must contain.
RUN_CASES = [
    (["--seed", "-1"], "'-1' is not a seed; allowed: a whole number from 0 to 4294967295"),
    (["--seed", "a"], "'a' is not a seed"),
    (["--seed", "1.5"], "'1.5' is not a seed"),
    (["--seed", str(MAX_SEED + 1)], f"'{MAX_SEED + 1}' is not a seed"),
    (["--env", "mars"], "unknown env 'mars'; allowed: ant, cripple_halfcheetah"),
    (["--method", "nope"], "unknown method 'nope'; allowed: ria, "),
    (["--scale", "huge"], "'huge'"),
    (["--device", "tpu"], "'tpu'"),
]


@pytest.mark.parametrize("command", ["train", "run"])
@pytest.mark.parametrize(("args", "message"), RUN_CASES)
def test_train_and_run_refuse_bad_arguments(tmp_path, capsys, command, args, message):
    out = tmp_path / "run"
    status, line = _refused([command, *SMOKE, "--out", str(out), *args], capsys)
    assert status == 2 and line.startswith(f"ria {command}: error: argument ")
    assert message in line
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_train_refuses_an_out_that_is_a_file_or_empty(tmp_path, capsys):
    path = _a_file(tmp_path)
    _, line = _refused(["train", *SMOKE, "--out", str(path)], capsys)
    assert f"'{path}' is a file, not a folder" in line
    _, line = _refused(["train", *SMOKE, "--out", str(path / "run")], capsys)
    assert f"'{path / 'run'}' lies inside '{path}', a file" in line
    _, line = _refused(["train", *SMOKE, "--out", ""], capsys)
    assert "'' is not a folder" in line


def test_a_bad_scale_from_the_environment_is_named(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("RIA_SCALE", "huge")
    status, line = _refused(["train", "--out", str(tmp_path / "run")], capsys)
    assert status == 1 and line.startswith("error: RIA_SCALE='huge' is not a known scale")
    assert not (tmp_path / "run").exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="a GPU is there")
def test_cuda_without_a_gpu_is_refused_before_work_starts(tmp_path, capsys):
    out = tmp_path / "run"
    _, line = _refused(["train", *SMOKE, "--device", "cuda", "--out", str(out)], capsys)
    assert "device='cuda'" in line and "no CUDA GPU" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["evaluate", "analyse"])
def test_a_missing_run_folder_is_named(tmp_path, capsys, command):
    missing = tmp_path / "nope"
    status, line = _refused([command, str(missing)], capsys)
    assert status == 2 and f"no run folder '{missing}'" in line
    path = _a_file(tmp_path)
    _, line = _refused([command, str(path)], capsys)
    assert f"'{path}' is a file, not a run folder" in line
    _, line = _refused([command, str(tmp_path)], capsys)  # a folder without a run
    assert line.startswith(f"error: {tmp_path} is not a complete run folder")


@pytest.mark.parametrize("command", ["evaluate", "analyse"])
def test_a_bad_reload_device_is_named(tmp_path, capsys, command):
    status, line = _refused([command, str(tmp_path), "--device", "tpu"], capsys)
    assert status == 2 and "argument --device: unknown device 'tpu'" in line
    assert "allowed: cpu, cuda, auto" in line


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_evaluate_on_cuda_without_a_gpu_is_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", *SMOKE, "--iterations", "1", "--out", str(out)]) == 0
    _, line = _refused(["evaluate", str(out), "--device", "cuda", "--quiet"], capsys)
    assert line.startswith("error: ") and "no CUDA GPU" in line


@pytest.mark.parametrize("seed", ["-1", "x"])
def test_analyse_refuses_a_bad_seed(tmp_path, capsys, seed):
    _, line = _refused(["analyse", str(tmp_path), "--seed", seed], capsys)
    assert f"argument --seed: '{seed}' is not a seed" in line


SWEEP_CASES = [
    (["--envs", "pendulum,mars"], "argument --envs: unknown env 'mars'; allowed: ant"),
    (["--envs", ","], "argument --envs: ',' names no env"),
    (["--envs", "pendulum,pendulum"], "env 'pendulum' appears twice in 'pendulum,pendulum'"),
    (["--methods", "ria,nope"], "argument --methods: unknown method 'nope'; allowed: ria"),
    (["--seeds", "a,b"], "argument --seeds: 'a' is not a seed"),
    (["--seeds", "0,-1"], "argument --seeds: '-1' is not a seed"),
    (["--seeds", ""], "argument --seeds: '' names no seed"),
    (["--seeds", "1,1"], "seed 1 appears twice in '1,1'"),
    (["--jobs", "0"], "argument --jobs: '0' is not a number of jobs; allowed: a whole number >= 1"),
    (["--jobs", "two"], "argument --jobs: 'two' is not a number of jobs"),
    (["--scale", "huge"], "argument --scale: invalid choice: 'huge'"),
]


@pytest.mark.parametrize(("args", "message"), SWEEP_CASES)
def test_sweep_refuses_bad_arguments(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    status, line = _refused(["sweep", "--scale", "smoke", "--out", str(out), *args], capsys)
    assert status == 2 and line.startswith("ria sweep: error: ")
    assert message in line
    assert not out.exists()


SWEEP_OPTION_CASES = [
    (["--nope", "1"], "unrecognized arguments: --nope 1"),
    (["--model.nope", "1"], "unrecognized arguments: --model.nope 1"),
    (["--batch-size", "abc"], "batch_size must be a whole number, got 'abc'"),
    (["--future-length", "0"], "future_length must be >= 1, got 0"),
    (["--beta", "NaN"], "beta must be a finite number, got nan"),
    (["--planner.precision", "fp8"], "planner.precision must be one of 'float32', 'bfloat16'"),
    (["--model.encoder-hidden", "64,x"], "model.encoder_hidden must be a list of whole numbers"),
    (["--device", "tpu"], "'tpu'"),
    (["--collect", "greedy"], "collect must be one of 'mpc', 'random', 'shared', got 'greedy'"),
    (["--model.z-dim", "0"], "model.z_dim must be >= 1, got 0"),
    (["--model.encoder-hidden", "[]"], "model.encoder_hidden must be one or more widths"),
    (["--batch-size", "100"], "batch_size=100 must be a multiple of segments_per_trajectory=8"),
]


@pytest.mark.parametrize(("args", "message"), SWEEP_OPTION_CASES)
def test_sweep_refuses_a_bad_config_option_before_any_run(tmp_path, capsys, args, message):
    # The options of every run of a sweep are those of `ria train`, checked alike: one line,
    # and no run folder made.
    out = tmp_path / "out"
    argv = ["sweep", "--scale", "smoke", "--methods", "pets", "--seeds", "0"]
    status, line = _refused([*argv, "--out", str(out), *args], capsys)
    assert status in (1, 2) and "error: " in line
    assert message in line
    assert not out.exists()


def test_sweep_has_no_option_for_what_it_sets_per_run():
    # env, method, seed and scale come from --envs, --methods, --seeds and --scale.
    text = build_parser()._subparsers._group_actions[0].choices["sweep"].format_help()
    for name in ("--env ", "--method ", "--seed "):
        assert name not in text


def test_sweep_refuses_an_out_that_is_a_file(tmp_path, capsys):
    path = _a_file(tmp_path)
    _, line = _refused(["sweep", "--scale", "smoke", "--out", str(path)], capsys)
    assert f"argument --out: '{path}' is a file, not a folder" in line


def test_report_names_a_bad_folder(tmp_path, capsys):
    path = _a_file(tmp_path)
    _, line = _refused(["report", str(path)], capsys)
    assert f"'{path}' is a file, not a results folder" in line
    missing = tmp_path / "missing"
    _, line = _refused(["report", str(missing)], capsys)
    assert line.startswith(f"error: no runs in {missing}")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "the following arguments are required: command"),
        (["fly"], "argument command: invalid choice: 'fly'"),
        (["envs", "--all"], "unrecognized arguments: --all"),
        (["train"], "the following arguments are required: --out"),
    ],
)
def test_a_bad_command_line_is_one_line(capsys, argv, message):
    status, line = _refused(argv, capsys)
    assert status == 2 and message in line


# ---------------------------------------------------------------------- what stays allowed
def test_good_arguments_still_parse():
    parser = build_parser()
    args = parser.parse_args(["sweep", "--out", "results/x"])
    assert (args.envs, args.seeds, args.jobs) == (["pendulum"], [0, 1, 2], 1)
    assert args.methods == ["ria", "no_intervention", "true_label"]
    args = parser.parse_args(
        [
            *("sweep", "--scale", "study", "--jobs", "2", "--envs", "halfcheetah, hopper"),
            *("--methods", "ria,ria_no_dist", "--seeds", "3,4", "--out", "results/x"),
            *("--future-length", "1", "--model.z-dim", "5", "--model.head", "symmetric"),
        ]
    )
    assert args.envs == ["halfcheetah", "hopper"] and args.seeds == [3, 4]
    assert _option_overrides(args) == {
        "future_length": 1,
        "model": {"z_dim": 5, "head": "symmetric"},
    }
    args = parser.parse_args(["train", "--seed", str(MAX_SEED), "--out", "runs/x"])
    assert args.seed == MAX_SEED and args.env == "pendulum" and args.method == "ria"


def test_help_still_exits_with_status_0(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", "--help"])
    assert exit_.value.code == 0
    captured = capsys.readouterr()
    assert "--jobs" in captured.out and captured.err == ""


# ---------------------------------------------------------------------- ria sweep --cluster
@pytest.mark.parametrize("value", ["loc", "local:0", "local:x", "tcp://host", "tcp://:8786", "h:1"])
def test_sweep_refuses_a_bad_cluster(tmp_path, capsys, value):
    out = tmp_path / "out"
    status, line = _refused(["sweep", *SMOKE[:2], "--out", str(out), "--cluster", value], capsys)
    assert status == 2
    assert f"argument --cluster: {value!r} is not a cluster; allowed: local, local:N" in line
    assert not out.exists()


def test_sweep_refuses_jobs_with_a_cluster(tmp_path, capsys):
    argv = ["sweep", *SMOKE[:2], "--out", str(tmp_path / "out"), "--jobs", "2"]
    _, line = _refused([*argv, "--cluster", "local:2"], capsys)
    assert "argument --cluster: not allowed with argument --jobs" in line


def test_a_cluster_without_the_extra_names_the_extra(tmp_path, capsys, monkeypatch):
    # As if dask.distributed were not installed: importing it raises ImportError.
    monkeypatch.setitem(sys.modules, "distributed", None)
    out = tmp_path / "out"
    argv = ["sweep", *SMOKE[:2], "--methods", "pets", "--seeds", "0", "--out", str(out)]
    status, line = _refused([*argv, "--cluster", "local:2"], capsys)
    assert status == 1 and line.startswith("error: --cluster needs dask.distributed")
    assert line.endswith('install the cluster extra: pip install -e ".[cluster]"')
    assert not out.exists()


# ---------------------------------------------------------------------- options from Config
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--model.z-dim", "abc"], "argument --model.z-dim: model.z_dim must be a whole number"),
        (["--beta", "NaN"], "argument --beta: beta must be a finite number, got nan"),
        (["--model.encoder-hidden", "64,x"], "model.encoder_hidden must be a list of whole"),
        (["--planner.propagation", "x"], "planner.propagation must be one of 'ts_inf', 'mean'"),
        (["--planner.cem.iterations", "1.5"], "planner.cem.iterations must be a whole number"),
        (["--model.head", "bilinear"], "model.head must be one of 'concat', 'symmetric'"),
        (
            ["--model.history-features", "raw"],
            "model.history_features must be one of 'obs_act_delta', 'delta_act', got 'raw'",
        ),
        (["--collect", "greedy"], "collect must be one of 'mpc', 'random', 'shared', got 'greedy'"),
    ],
)
def test_a_config_option_of_the_wrong_kind_is_named(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    status, line = _refused(["train", *SMOKE, "--out", str(out), *args], capsys)
    assert status == 2 and line.startswith("ria train: error: argument --")
    assert message in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--beta", "-1"], "beta must be > 0, got -1"),
        (["--model.z-dim", "0"], "model.z_dim must be >= 1, got 0"),
        (["--planner.cem.elites", "500"], "CEMConfig.elites must be in [1, population=16]"),
        (["--batch-size", "30"], "batch_size=30 must be a multiple of segments_per_trajectory=8"),
    ],
)
def test_a_config_option_the_config_refuses_is_one_line(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    status, line = _refused(["run", *SMOKE, "--out", str(out), *args], capsys)
    assert status == 1 and line.startswith("error: ") and message in line
    assert not out.exists()


def test_a_sweep_option_the_config_refuses_is_named_without_set(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["sweep", *SMOKE[:2], "--methods", "pets", "--seeds", "0", "--out", str(out)]
    status, line = _refused([*argv, "--model.z-dim", "0"], capsys)
    assert status == 1 and line.startswith("error: model.z_dim must be >= 1, got 0")
    assert not out.exists()


def _config_paths(cls: type, prefix: str = "") -> set[str]:
    """The dotted paths of every leaf field of the dataclass ``cls`` (``model.z_dim``, ...)."""
    out = set()
    for f in dataclasses.fields(cls):
        hint = typing.get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(hint):
            out |= _config_paths(hint, prefix + f.name + ".")
        else:
            out.add(prefix + f.name)
    return out


def _config_options() -> list[str]:
    """Every option of `ria train` made from a Config field that takes a value."""
    from ria_core.method.config import Config

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    paths = _config_paths(Config)
    return [
        a.option_strings[0]
        for a in sub.choices["train"]._actions
        if a.option_strings and a.nargs != 0 and a.dest in paths and a.dest != "scale"
    ]


@pytest.mark.parametrize("value", ["garbage", "-5", "0", "1e999", "[]"])
def test_every_config_option_refuses_a_bad_value_in_one_line(tmp_path, capsys, monkeypatch, value):
    """Each option of `ria train` built from a Config field, fed a value: either one line on
    stderr and no traceback (the value is refused), or training is reached with a config that
    passed validation (the value is allowed). Never an exception from deeper down."""
    import ria_core.experiment.training

    class Reached(Exception):
        pass

    def reached(*args, **kwargs):
        raise Reached

    monkeypatch.setattr(ria_core.experiment.training, "train", reached)
    options = _config_options()
    assert "--model.z-dim" in options and "--planner.cem.population" in options, options
    refused = 0
    for option in options:
        argv = ["train", *SMOKE, "--out", str(tmp_path / "run"), option, value]
        try:
            status, line = _refused(argv, capsys)
        except Reached:
            continue  # allowed: the config validated and training would start
        assert status in (1, 2) and "error" in line, (option, value, line)
        refused += 1
    if value == "garbage":
        assert refused == len(options)  # no field takes an arbitrary word
