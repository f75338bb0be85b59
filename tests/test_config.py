"""The scale knob and the Config dataclass."""

import pytest

from ria_core.config import SCALES, Config, current_scale


def test_current_scale_reads_env(monkeypatch):
    monkeypatch.setenv("RIA_SCALE", "paper")
    assert current_scale() == "paper"
    monkeypatch.delenv("RIA_SCALE")
    assert current_scale() == "book"


def test_bad_scale_names_allowed(monkeypatch):
    monkeypatch.setenv("RIA_SCALE", "huge")
    with pytest.raises(ValueError, match="smoke, book, study, paper"):
        current_scale()
    with pytest.raises(ValueError, match="unknown scale 'huge'"):
        Config.for_scale("huge")


@pytest.mark.parametrize("scale", SCALES)
def test_presets_validate_and_roundtrip(scale):
    cfg = Config.for_scale(scale)
    assert cfg.scale == scale
    again = Config.from_dict(cfg.to_dict())
    assert again == cfg
    assert again.digest() == cfg.digest()


def test_paper_preset_has_paper_hyperparameters():
    cfg = Config.for_scale("paper")
    assert (cfg.iterations, cfg.episodes_per_iteration, cfg.batch_size) == (20, 10, 128)
    assert (cfg.lr, cfg.beta, cfg.model.history_len, cfg.model.z_dim) == (1e-3, 0.6, 10, 10)
    assert (cfg.model.hidden_dim, cfg.model.n_hidden, cfg.model.ensemble_size) == (200, 4, 5)
    assert (cfg.planner.horizon, cfg.planner.cem.population) == (30, 200)


def test_overrides_nested_and_errors():
    cfg = Config.for_scale("smoke", seed=3, model={"z_dim": 4}, planner={"cem": {"elites": 2}})
    assert cfg.seed == 3 and cfg.model.z_dim == 4 and cfg.planner.cem.elites == 2
    with pytest.raises(ValueError, match="unknown Config field"):
        Config.for_scale("smoke", learning_rate=1.0)
    with pytest.raises(ValueError, match="unknown ModelConfig field"):
        Config.for_scale("smoke", model={"width": 3})
    with pytest.raises(ValueError, match="unknown method 'foo'; allowed: ria"):
        Config.for_scale("smoke", method="foo")
    with pytest.raises(ValueError, match="unknown env 'mars'"):
        Config.for_scale("smoke", env="mars")
    with pytest.raises(ValueError, match="multiple of segments_per_trajectory"):
        Config.for_scale("smoke", batch_size=30, segments_per_trajectory=8)
