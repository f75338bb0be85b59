"""`ria run`, `ria evaluate`, `ria sweep` and `ria analyse` at smoke scale."""

import json

import pytest

from ria_core.experiment.cli import main
from ria_core.experiment.run_folder import ANALYSIS_FILES
from ria_core.experiment.sweep import run_dir_for
from ria_core.method.config import Config
from ria_core.method.methods import METHODS

# make unit (pytest -n, --dist loadgroup): the module's tests share one worker, so the smoke run
# of the module fixture below is trained once.
pytestmark = pytest.mark.xdist_group("test_runs")


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "ria"
    assert main(["run", "--scale", "smoke", "--seed", "1", "--out", str(out), "--quiet"]) == 0
    return out


def test_run_writes_a_complete_reloadable_folder(smoke_run):
    for name in ("config.json", "losses.csv", "model.pt", "data.npz", "train.json", "metrics.json"):
        assert (smoke_run / name).exists(), name
    metrics = json.loads((smoke_run / "metrics.json").read_text())
    assert metrics["config"] == Config.for_scale("smoke", seed=1).to_dict()
    assert metrics["test_return"]["episodes"] == 2
    assert metrics["prediction_error"]["test"] > 0
    assert len(metrics["open_loop_error"]["test"]) == 5
    assert metrics["code_version"]


def test_evaluate_gives_the_same_metrics(smoke_run):
    before = json.loads((smoke_run / "metrics.json").read_text())
    assert main(["evaluate", str(smoke_run), "--quiet"]) == 0
    after = json.loads((smoke_run / "metrics.json").read_text())
    assert after["test_return"] == before["test_return"]
    assert after["prediction_error"] == before["prediction_error"]
    assert after["open_loop_error"] == before["open_loop_error"]


def test_run_refuses_to_overwrite(smoke_run):
    with pytest.raises(SystemExit, match="already holds a run"):
        main(["run", "--scale", "smoke", "--seed", "1", "--out", str(smoke_run)])
    with pytest.raises(SystemExit, match="different config"):
        main(["run", "--scale", "smoke", "--seed", "2", "--out", str(smoke_run)])


def test_analyse_writes_every_file(smoke_run):
    assert main(["analyse", str(smoke_run)]) == 0
    for name in ANALYSIS_FILES:
        assert (smoke_run / name).stat().st_size > 0, name
    report = json.loads((smoke_run / "analysis.json").read_text())
    assert set(report["clustering"]["both"]) == {
        "homogeneity",
        "completeness",
        "v_measure",
        "ari",
        "ami",
    }


def test_evaluate_of_a_missing_run_is_clear(tmp_path):
    with pytest.raises(SystemExit, match="not a complete run folder"):
        main(["evaluate", str(tmp_path)])


def test_second_sweep_does_nothing_new(tmp_path, capsys):
    argv = [
        "sweep",
        "--methods",
        "pets",
        "--seeds",
        "0",
        "--scale",
        "smoke",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    run_dir = run_dir_for(tmp_path, "pendulum", "pets", 0)
    stamp = (run_dir / "metrics.json").stat().st_mtime_ns
    capsys.readouterr()
    assert main(argv) == 0
    assert "skipped" in capsys.readouterr().out
    assert (run_dir / "metrics.json").stat().st_mtime_ns == stamp


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_runs_and_evaluates(tmp_path, method):
    """`ria run` end to end for each method: training, returns and both prediction errors
    (TMCL predicts with its test-time head choice, which the evaluation must pass on)."""
    import math

    from ria_core.experiment.runs import run

    cfg = Config.for_scale("smoke", method=method, iterations=1, eval_transitions=400)
    metrics = run(cfg, tmp_path / method, progress=False)
    assert math.isfinite(metrics["test_return"]["mean"])
    for split in ("test", "train"):
        assert math.isfinite(metrics["prediction_error"][split])
        assert all(math.isfinite(e) for e in metrics["open_loop_error"][split])
    assert (tmp_path / method / "metrics.json").exists()


def test_a_stored_config_missing_a_new_default_knob_still_matches(tmp_path):
    """Runs stored before a knob existed stay complete when the knob's default is in use."""
    from ria_core.experiment.runs import stored_config_matches

    cfg = Config.for_scale("smoke")
    stored = cfg.to_dict()
    del stored["planner"]["precision"]
    path = tmp_path / "config.json"
    path.write_text(json.dumps(stored))
    assert stored_config_matches(path, cfg)
    assert not stored_config_matches(path, cfg.replace(planner={"precision": "bfloat16"}))
    stored["no_such_knob"] = 1
    path.write_text(json.dumps(stored))
    assert not stored_config_matches(path, cfg)


def test_a_parallel_sweep_resumes(tmp_path, capsys):
    """`--jobs 2` stores threads=1 in each run's config; a second call still skips them."""
    args = ["sweep", "--scale", "smoke", "--methods", "pets", "--seeds", "0,1", "--jobs", "2"]
    args += ["--out", str(tmp_path), "--no-analyse"]
    assert main(args) == 0
    stored = json.loads((run_dir_for(tmp_path, "pendulum", "pets", 0) / "config.json").read_text())
    assert stored["threads"] == 1
    stamp = (run_dir_for(tmp_path, "pendulum", "pets", 1) / "metrics.json").stat().st_mtime_ns
    capsys.readouterr()
    assert main(args) == 0
    statuses = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert statuses == ["skipped", "skipped"]
    assert (
        run_dir_for(tmp_path, "pendulum", "pets", 1) / "metrics.json"
    ).stat().st_mtime_ns == stamp


def test_the_code_digest_leaves_out_only_what_cannot_change_a_run():
    """The modules left out of the cache key are imported by nothing on the training and
    evaluation path, so editing them cannot make a cached run stale."""
    import ast
    from pathlib import Path

    import ria_core
    from ria_core.experiment.runs import _NOT_IN_DIGEST

    root = Path(ria_core.__file__).parent
    left_out = {
        "ria_core." + name[: -len(".py")].replace("/", ".")
        for name in _NOT_IN_DIGEST
        if name != "__init__.py"
    }
    for path in root.rglob("*.py"):
        rel = path.relative_to(root).as_posix()
        if rel in _NOT_IN_DIGEST or rel.startswith("analysis/"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            assert not set(names) & left_out, (rel, names)
