"""`python -m ria_core.teaching.book_runs`: the book's models trained in parallel before the
build."""

import pytest

from ria_core.experiment.runs import cached_run
from ria_core.method.config import Config
from ria_core.teaching import book_runs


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

    monkeypatch.setattr("ria_core.experiment.runs.train", no_training)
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


def _notebook(path, *sources):
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    nb.cells = [nbformat.v4.new_code_cell(s) for s in sources]
    nbformat.write(nb, path)
    return path


def test_execute_notebooks_caches_what_the_build_will_match(tmp_path):
    # Jupyter Book (execute_notebooks: cache) takes a notebook's outputs from the cache when its
    # code matches: the executed outputs must be there, and a failed notebook must not be.
    import nbformat
    from jupyter_cache import get_cache

    good = _notebook(tmp_path / "good.ipynb", "x = 6 * 7", "print(x)")
    bad = _notebook(tmp_path / "bad.ipynb", "raise RuntimeError('no')")
    cache = tmp_path / "cache"
    seconds = book_runs.execute_notebooks([good, bad], cache, jobs=2, timeout=120)
    assert seconds[str(bad)] is None and seconds[str(good)] > 0
    store = get_cache(str(cache))
    with pytest.raises(KeyError):
        store.match_cache_notebook(nbformat.read(bad, as_version=4))
    _, merged = store.merge_match_into_notebook(nbformat.read(good, as_version=4))
    assert merged.cells[1].outputs[0]["text"] == "42\n"


@pytest.mark.parametrize(
    ("cores", "jobs", "threads"), [(2, 2, 1), (16, 2, 8), (2, 1, 2), (1, 4, 1)]
)
def test_kernels_share_the_cores_out(monkeypatch, cores, jobs, threads):
    monkeypatch.setattr(book_runs.os, "cpu_count", lambda: cores)
    assert book_runs.kernel_threads(jobs) == threads


def test_a_kernel_runs_on_its_share_of_the_threads(tmp_path, monkeypatch):
    # One thread: torch takes fewer threads than cores from OMP_NUM_THREADS, never more.
    if (book_runs.os.cpu_count() or 1) < 2:
        pytest.skip("one core: a kernel has one thread whatever the environment says")
    monkeypatch.setattr(book_runs, "kernel_threads", lambda jobs: 1)
    nb = _notebook(tmp_path / "t.ipynb", "import torch", "print(torch.get_num_threads())")
    book_runs.execute_notebooks([nb], tmp_path / "cache", jobs=1, timeout=120)
    import nbformat
    from jupyter_cache import get_cache

    _, merged = get_cache(str(tmp_path / "cache")).merge_match_into_notebook(
        nbformat.read(nb, as_version=4)
    )
    assert merged.cells[1].outputs[0]["text"] == "1\n"  # torch's default here: every core


def test_execute_notebooks_names_a_missing_notebook(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.ipynb"):
        book_runs.execute_notebooks([tmp_path / "nope.ipynb"], tmp_path / "cache")


def test_main_wants_notebooks_and_cache_together(capsys, tmp_path):
    with pytest.raises(SystemExit):
        book_runs.main(["--notebooks", str(tmp_path)])
    assert "--notebooks and --cache go together" in capsys.readouterr().err
