"""`python -m ria_core.book_runs`: the book's models trained in parallel before the build."""

import pytest

from ria_core import book_runs
from ria_core.config import Config
from ria_core.runs import cached_run


def test_book_preset_pins_one_thread():
    # The models trained by the parallel prefetch must equal those a chapter would train.
    assert Config.for_scale("book").threads == 1


def test_prefetch_fills_the_cache_the_chapters_read(tmp_path, monkeypatch):
    monkeypatch.setenv("RIA_CACHE_DIR", str(tmp_path))
    runs = {"ria": True, "no_intervention": False}
    done = book_runs.prefetch("smoke", jobs=2, runs=runs)
    assert sorted(done) == sorted(runs)

    def no_training(*args, **kwargs):
        raise AssertionError("cached_run trained a run the prefetch had already trained")

    monkeypatch.setattr("ria_core.runs.train", no_training)
    result, metrics = cached_run(Config.for_scale("smoke", method="ria"), evaluate=True)
    assert result.config.method == "ria"
    assert metrics is not None and metrics["prediction_error"]["test"] > 0
    result, metrics = cached_run(
        Config.for_scale("smoke", method="no_intervention"), evaluate=False
    )
    assert result.config.method == "no_intervention" and metrics is None


@pytest.mark.parametrize("jobs", [0, -2, 1.5, True])
def test_prefetch_rejects_bad_jobs(jobs):
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
        book_runs.prefetch("smoke", jobs=jobs, runs={})


def test_main_rejects_bad_jobs(capsys):
    with pytest.raises(SystemExit):
        book_runs.main(["--jobs", "0"])
    assert "--jobs must be a positive integer, got 0" in capsys.readouterr().err
