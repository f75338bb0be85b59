"""The exercise checks: a wrong answer fails with a helpful message, an empty one says so and
lets the chapter run on, a right one passes; ``RIA_SOLUTIONS`` turns the solution cells on;
``check_form`` checks the form only; in grading mode both record their verdict and never raise."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from ria_core import Config
from ria_core.teaching.exercises import (
    ExerciseError,
    check,
    check_form,
    grading_record,
    is_empty,
    solutions_enabled,
)


@pytest.fixture(autouse=True)
def _learner(monkeypatch):
    """By default a learner's Run All: no solutions, no grading."""
    monkeypatch.delenv("RIA_SOLUTIONS", raising=False)
    monkeypatch.delenv("RIA_GRADING", raising=False)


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


# ---------------------------------------------------------------------- check_form
FORM_OK = "answer_1: has the right form (it is graded later)\n"


@pytest.mark.parametrize(
    ("answer", "options"),
    [
        (0.35, {"kind": float}),
        (8, {"kind": float}),  # an int is a number
        (np.float32(0.3), {"kind": float, "low": 0, "high": 1}),
        (torch.tensor(2.5), {"kind": float}),
        (8, {"kind": int, "low": 0}),
        (np.int64(3), {"kind": int}),
        (3.0, {"kind": int}),  # a whole number stored as a float
        (True, {"kind": bool}),
        (np.bool_(False), {"kind": bool}),
        (np.ones((3, 3)), {"kind": np.ndarray, "shape": (3, 3)}),
        (torch.eye(2), {"kind": torch.Tensor, "shape": (2, None)}),
        ([0.1, 0.2], {"kind": "array", "shape": (2,), "low": 0.0}),
        ("ria", {"kind": str}),
        ("ria", {"kind": (float, str)}),
        ({"a": 1}, {}),  # no kind: any non-empty answer has the right form
        (float("nan"), {"kind": float, "finite": False}),
    ],
)
def test_check_form_accepts_an_answer_of_the_right_form(capsys, answer, options):
    assert check_form("answer_1", answer, **options) is True
    assert capsys.readouterr().out == FORM_OK


@pytest.mark.parametrize(
    ("answer", "options", "match"),
    [
        ("0.35", {"kind": float}, r"answer_1 should be a number, got '0.35'$"),
        (True, {"kind": float}, r"should be a number, got True"),
        (torch.ones(1), {"kind": float}, r"got a tensor of shape \(1,\); take it out with"),
        (2.5, {"kind": int}, r"should be a whole number, got 2.5"),
        (1, {"kind": bool}, r"should be True or False, got 1"),
        (np.ones(3), {"kind": torch.Tensor}, r"should be a torch tensor, got an array"),
        ([1, 2], {"kind": np.ndarray}, r"should be a numpy array, got \[1, 2\]"),
        (["a"], {"kind": "array"}, r"should be an array, a tensor or a list of numbers"),
        (3, {"kind": (str, bool)}, r"should be a str or True or False, got 3"),
        (np.ones(4), {"shape": (3, 3)}, r"has shape \(4,\), expected shape \(3, 3\)"),
        (torch.ones(2, 5), {"shape": (None, 4)}, r"shape \(2, 5\), expected shape \('any', 4\)"),
        (0.5, {"shape": (3,)}, r"has shape \(\), expected shape \(3,\)"),
        ("x", {"shape": (3,)}, r"should have shape \(3,\), got 'x'"),
        (float("nan"), {"kind": float}, r"holds 1 value\(s\) that are nan or infinite"),
        (np.array([1.0, np.inf]), {}, r"holds 1 value\(s\) that are nan or infinite"),
        (-0.1, {"low": 0.0}, r"holds a value below 0 \(smallest -0.1\)"),
        (np.array([0.5, 1.5]), {"high": 1.0}, r"above 1 \(largest 1.5\)"),
    ],
)
def test_check_form_names_what_is_wrong(answer, options, match):
    with pytest.raises(ExerciseError, match=match):
        check_form("answer_1", answer, **options)


def test_check_form_adds_the_hint_and_never_the_expected_value():
    with pytest.raises(ExerciseError, match=r"should be a number, got 'x'. Hint: a float$"):
        check_form("answer_1", "x", kind=float, hint="a float")


@pytest.mark.parametrize("placeholder", [None, "?", ...])
def test_check_form_of_an_empty_answer_says_so(capsys, placeholder):
    assert check_form("answer_2", placeholder, kind=float) is False
    assert capsys.readouterr().out.startswith(f"answer_2 is empty: replace {placeholder!r}")


def test_check_form_of_an_empty_answer_is_an_error_when_solutions_run(monkeypatch):
    monkeypatch.setenv("RIA_SOLUTIONS", "1")
    with pytest.raises(ExerciseError, match="answer_2 is empty although RIA_SOLUTIONS is set"):
        check_form("answer_2", None, kind=float)


def test_check_form_rejects_an_unknown_kind():
    with pytest.raises(TypeError, match="does not know the kind 'number'"):
        check_form("answer_1", 1.0, kind="number")


# ---------------------------------------------------------------------- grading mode
def _verdicts(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_grading_mode_is_read_from_one_variable(monkeypatch, tmp_path):
    assert grading_record() is None
    monkeypatch.setenv("RIA_GRADING", str(tmp_path / "v.jsonl"))
    assert grading_record() == tmp_path / "v.jsonl"


def test_grading_mode_records_every_verdict_and_never_raises(monkeypatch, tmp_path, capsys):
    record = tmp_path / "verdicts.jsonl"
    monkeypatch.setenv("RIA_GRADING", str(record))
    assert check("answer_1", 0.35, 0.35) is True
    assert check("answer_2", 0.7, 0.35, hint="Z?") is False  # wrong: recorded, not raised
    assert check("answer_3", None, 0.35) is False
    assert check_form("answer_4", "x", kind=float) is False
    assert check_form("answer_5", 1.0, kind=float) is True
    verdicts = [(v["name"], v["stage"], v["verdict"]) for v in _verdicts(record)]
    assert verdicts == [
        ("answer_1", "check", "passed"),
        ("answer_2", "check", "wrong"),
        ("answer_3", "check", "empty"),
        ("answer_4", "form", "wrong"),
        ("answer_5", "form", "passed"),
    ]
    wrong = _verdicts(record)[1]["message"]
    assert wrong.startswith("answer_2 = 0.7 is too large") and wrong.endswith("Hint: Z?")
    assert "answer_2 = 0.7 is too large" in capsys.readouterr().out


def test_outside_grading_mode_nothing_is_recorded(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert check("answer_1", 1.0, 1.0)
    assert list(tmp_path.iterdir()) == []
