"""The paper's numbers in ria_core.paper equal the transcription in the shared tables file."""

import json
from pathlib import Path

import pytest

from ria_core import paper

TABLES = Path(__file__).resolve().parents[2] / "shared" / "paper" / "tables.json"


@pytest.mark.skipif(not TABLES.exists(), reason="the paper's tables file is not beside the repo")
def test_paper_module_matches_tables():
    r = json.loads(TABLES.read_text())["results_paper"]
    cols = r["test_returns"]["_columns"]
    for env, values in r["test_returns"].items():
        if not env.startswith("_"):
            assert paper.TEST_RETURNS[env] == dict(zip(cols, values, strict=True))
    cols = r["clustering"]["_columns"]
    for env, methods in r["clustering"].items():
        if not env.startswith("_"):
            for m, values in methods.items():
                assert paper.CLUSTERING[env][m] == dict(zip(cols, values, strict=True))
    cols = r["test_prediction_error"]["_columns"]
    for env, values in r["test_prediction_error"].items():
        if not env.startswith("_"):
            assert paper.PREDICTION_ERROR[env] == dict(zip(cols, values, strict=True))
