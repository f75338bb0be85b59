"""The exercise checks: a wrong answer fails with a helpful message, an empty one says so and
lets the chapter run on, a right one passes; ``RIA_SOLUTIONS`` turns the solution cells on."""

import dataclasses

import numpy as np
import pytest
import torch

from ria_core import Config
from ria_core.teaching.exercises import ExerciseError, check, is_empty, solutions_enabled


@pytest.fixture(autouse=True)
def _learner(monkeypatch):
    """By default a learner's Run All: no solutions."""
    monkeypatch.delenv("RIA_SOLUTIONS", raising=False)


# ---------------------------------------------------------------------- solutions_enabled
@pytest.mark.parametrize("value", ["1", "true", "TRUE", "yes", "on", " 1 "])
def test_solutions_enabled_when_the_variable_is_set(monkeypatch, value):
    monkeypatch.setenv("RIA_SOLUTIONS", value)
    assert solutions_enabled() is True


@pytest.mark.parametrize("value", [None, "", "0", "false", "no", "off"])
def test_solutions_disabled_when_the_variable_is_unset_or_off(monkeypatch, value):
    if value is not None:
        monkeypatch.setenv("RIA_SOLUTIONS", value)
    assert solutions_enabled() is False


def test_a_strange_value_of_the_variable_is_an_error(monkeypatch):
    monkeypatch.setenv("RIA_SOLUTIONS", "maybe")
    with pytest.raises(ValueError, match="RIA_SOLUTIONS='maybe'.*allowed: 1/true"):
        solutions_enabled()


# ---------------------------------------------------------------------- empty answers
@pytest.mark.parametrize("placeholder", [None, "?", ...])
def test_an_empty_answer_says_so_and_does_not_raise(capsys, placeholder):
    assert check("answer_1", placeholder, 0.5) is False
    out = capsys.readouterr().out
    assert out.startswith(f"answer_1 is empty: replace {placeholder!r} with your code")
    assert "correct" not in out


def test_an_empty_answer_never_reaches_the_predicate(capsys):
    def predicate(answer):
        raise AssertionError("called")

    assert check("answer_2", None, predicate=predicate) is False
    assert "answer_2 is empty" in capsys.readouterr().out


def test_an_empty_answer_is_an_error_when_solutions_run(monkeypatch):
    monkeypatch.setenv("RIA_SOLUTIONS", "1")
    with pytest.raises(ExerciseError, match="answer_1 is empty although RIA_SOLUTIONS is set"):
        check("answer_1", None, 0.5)


def test_none_can_be_an_answer():
    assert is_empty(None) and not is_empty(None, allow_none=True)
    assert check("clear_win", None, None, allow_none=True)
    assert check("clear_win", "?", None, allow_none=True) is False
    with pytest.raises(ExerciseError, match="clear_win should be True or False, got None"):
        check("clear_win", None, True, allow_none=True)


# ---------------------------------------------------------------------- right answers
@pytest.mark.parametrize(
    ("answer", "expected", "tol"),
    [
        (0.35, 0.35, 1e-9),
        (8, 8, 1e-9),
        (np.int64(8), 8, 1e-9),
        (np.float32(0.3), 0.3, 1e-6),
        (torch.tensor(2.5), 2.5, 1e-9),
        (1.93, 1.9, 0.05),
        (True, True, 1e-9),
        (np.bool_(False), False, 1e-9),
        (np.ones((3, 3)), torch.ones(3, 3), 1e-9),
        (torch.eye(2), torch.eye(2) + 1e-6, 1e-4),
        ("ria", "ria", 1e-9),
        (float("nan"), np.nan, 1e-9),  # a reference that is nan at this scale
    ],
)
def test_a_right_answer_passes(capsys, answer, expected, tol):
    assert check("answer_1", answer, expected, tol=tol) is True
    assert capsys.readouterr().out == "answer_1: correct\n"


def test_a_right_config_passes(capsys):
    expected = Config.for_scale("smoke", epochs_per_iteration=50, max_steps_per_epoch=None)
    answer = Config.for_scale("smoke").replace(epochs_per_iteration=50, max_steps_per_epoch=None)
    assert check("answer_3", answer, expected)
    assert capsys.readouterr().out == "answer_3: correct\n"


def test_a_predicate_decides(capsys):
    assert check("answer_2", 1.0, predicate=lambda s: abs(s - 1.0) < 1e-9)
    assert capsys.readouterr().out == "answer_2: correct\n"


# ---------------------------------------------------------------------- wrong answers
def test_a_wrong_number_fails_with_the_hint():
    with pytest.raises(ExerciseError) as err:
        check("answer_1", 0.7, 0.35, hint="which terms contain Z?")
    message = str(err.value)
    assert message.startswith("answer_1 = 0.7 is too large")
    assert "allows a difference of 1e-09" in message
    assert message.endswith("Hint: which terms contain Z?")
    assert "0.35" not in message  # says what is wrong, not the answer


def test_a_wrong_answer_is_an_assertion_error_so_a_cell_fails_loudly():
    with pytest.raises(AssertionError, match="too small"):
        check("answer_1", 0.1, 0.35, tol=0.05)


@pytest.mark.parametrize(
    ("answer", "expected", "match"),
    [
        ("0.35", 0.35, r"answer_1 should be a single number, got '0.35'"),
        (torch.ones(1), 1.0, r"single number, got a tensor of shape \(1,\); take it out"),
        (np.zeros((2, 2)), 1.0, r"single number, got an array of shape \(2, 2\)$"),
        (True, 1, r"should be a single number, got True"),
        (float("nan"), 1.0, r"answer_1 is nan"),
        (1.0, float("nan"), r"answer_1 = 1, but the reference value is nan here"),
        (torch.zeros(4), torch.zeros(3, 3), r"has shape \(4,\), expected shape \(3, 3\)"),
        (0.5, np.zeros((3, 3)), r"should be an array or tensor of shape \(3, 3\), got 0.5"),
        (1, True, r"should be True or False, got 1"),
        (False, True, r"answer_1 = False is not right"),
        ("pets", "ria", r"answer_1 = 'pets' is not right"),
        (3, "ria", r"answer_1 should be a str, got 3"),
    ],
)
def test_a_wrong_kind_of_answer_says_what_kind_was_expected(answer, expected, match):
    with pytest.raises(ExerciseError, match=match):
        check("answer_1", answer, expected)


def test_wrong_array_values_say_how_many_and_where():
    expected = torch.eye(3)
    answer = expected.clone()
    answer[1, 2] = 0.5
    with pytest.raises(ExerciseError, match=r"in 1 of 9 entries \(largest difference 0.5 at "):
        check("answer_3", answer, expected, tol=1e-4)


def test_a_wrong_config_names_the_fields_that_differ():
    expected = Config.for_scale("smoke", epochs_per_iteration=50, max_steps_per_epoch=None)
    answer = Config.for_scale("smoke", epochs_per_iteration=50)
    with pytest.raises(ExerciseError, match=r"differs in 1 field\(s\): max_steps_per_epoch is 10"):
        check("answer_3", answer, expected)
    with pytest.raises(ExerciseError, match="should be a Config, got 50"):
        check("answer_3", 50, expected)
    nested = dataclasses.replace(answer, max_steps_per_epoch=None, model=answer.model)
    nested.model = dataclasses.replace(answer.model, hidden_dim=7)
    with pytest.raises(ExerciseError, match="model.hidden_dim is 7"):
        check("answer_3", nested, expected)


def test_a_failing_predicate_fails_and_one_that_breaks_says_why():
    with pytest.raises(ExerciseError, match=r"answer_2 = 2 does not pass the check. Hint: CDE"):
        check("answer_2", 2, predicate=lambda s: s == 1, hint="CDE(s) = 0")
    with pytest.raises(ExerciseError, match=r"answer_2 could not be checked \(TypeError"):
        check("answer_2", "one", predicate=lambda s: abs(s - 1) < 1e-9)


def test_check_needs_something_to_compare_with():
    with pytest.raises(TypeError, match="needs expected, predicate or both"):
        check("answer_1", 1)
