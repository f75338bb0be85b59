"""The experiment: running the method, storing what it found, and reading it back.

For readers who run and report: Algorithm 1's loop (``training``), the evaluation (``evaluation``:
returns, prediction errors) and learning curves (``curve``), the run-folder format (``run_folder``:
every file name, and the readers), running and caching runs (``runs``), sweeps and stored-run
verification (``sweep``, ``verify``), the tables and statistics of a folder of runs
(``results``), ``ria report`` (``report``, ``robustness``) and the command line (``cli``).
"""
