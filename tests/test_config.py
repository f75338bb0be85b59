"""The scale knob and the Config dataclass."""

import pytest

from ria_core.method.config import SCALES, Config, current_scale


def test_current_scale_reads_env(monkeypatch):
    monkeypatch.setenv("RIA_SCALE", "paper")
    assert current_scale() == "paper"
    monkeypatch.delenv("RIA_SCALE")
    assert current_scale() == "book"


def test_bad_scale_names_allowed(monkeypatch):
    monkeypatch.setenv("RIA_SCALE", "huge")
    with pytest.raises(ValueError, match="smoke, book, study, returns, shared, paper"):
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


def test_gradient_steps_by_hand_for_smoke_book_and_paper():
    # Pendulum episodes last 200 steps.
    # smoke: 4 episodes x 200 = 800 transitions per iteration, batch 32: 25 then 50 steps a
    # pass, both capped at 10; 2 iterations x 2 epochs x 10 = 40.
    assert Config.for_scale("smoke").gradient_steps(200) == 40
    # book: 2000 transitions per iteration, batch 128: passes of 15, 31, 46, 62 steps (cap 100
    # not reached), 10 epochs each: 10 x 154 = 1540.
    assert Config.for_scale("book").gradient_steps(200) == 1540
    # paper: floor(2000 i / 128) = floor(15.625 i) for i = 1..20 sums to 3272; 50 epochs each.
    assert Config.for_scale("paper").gradient_steps(200) == 50 * 3272


def test_gradient_steps_fixed_per_epoch_and_bad_length():
    cfg = Config.for_scale("smoke", steps_per_epoch=7)
    assert cfg.gradient_steps(200) == 2 * 2 * 7  # iterations x epochs x steps, whatever the data
    # Fewer transitions than a batch still give one step per epoch.
    assert Config.for_scale("smoke", max_steps_per_epoch=None).gradient_steps(1) == 2 * 2
    with pytest.raises(ValueError, match="episode_length"):
        cfg.gradient_steps(0)
