"""Checks for the book's exercises: they test the learner's answer, never reveal the solution.

A code exercise ``N`` of a chapter is five cells, in this order::

    # %% [markdown]
    # **Exercise N.** <the task; what to store in answer_N, its kind and shape>

    # %%
    answer_N = None  # your code here

    # %% tags=["solution", "hide-input"]
    if solutions_enabled():
        answer_N = ...

    # %%
    check_form("answer_N", answer_N, kind=float)

    # %% tags=["grader", "remove-cell"]
    expected_N = ...
    check("answer_N", answer_N, expected_N, tol=..., hint="...")

The *solution* cell runs only when :func:`solutions_enabled`, that is when ``RIA_SOLUTIONS`` is
set (``make notebooks``, ``make book-smoke`` and ``make book`` set it, so CI checks every
solution and the built book shows it, collapsed by its ``hide-input`` tag). The visible cell calls
:func:`check_form`: it checks the answer's form only (kind, shape, finiteness, range) and never
computes or prints the expected value. The *grader* cell holds the exact :func:`check`; its
``remove-cell`` tag keeps it off the built page, and the student edition
(:mod:`ria_core.teaching.student_edition`) drops it and the solution cell, so a student's
notebook holds no solution. Grading (:mod:`ria_core.teaching.grading`) puts the grader cells
back after each ``check_form`` cell and runs the notebook.

Outside grading, an answer still at its placeholder (``None``, ``"?"`` or ``...``) prints
"answer_N is empty: ..." and the chapter runs on; a wrong answer raises :class:`ExerciseError`
with what was expected in kind and the hint; a right one prints "answer_N: correct" (or, for
:func:`check_form`, "answer_N: has the right form (it is graded later)"). With ``RIA_SOLUTIONS``
set, an empty answer is an error too: the solution cell should have filled it.

In *grading mode* (``RIA_GRADING`` names a file, read only by :func:`grading_record`) both
checks append their verdict (passed, wrong or empty) to that file as one JSON line each and
return False instead of raising, so that one wrong answer does not stop the notebook.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

SOLUTIONS_VARIABLE = "RIA_SOLUTIONS"
"""The environment variable that turns the solution cells on (``1``, ``true``, ``yes``, ``on``)."""

GRADING_VARIABLE = "RIA_GRADING"
"""The environment variable of grading mode, naming the file the checks append verdicts to."""

PASSED, WRONG, EMPTY = "passed", "wrong", "empty"
"""The verdicts a check records in grading mode (the grader adds ``error``)."""

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("", "0", "false", "no", "off")
_PLACEHOLDERS = ("?",)
_NOTHING = object()


class ExerciseError(AssertionError):
    """A wrong answer to an exercise: the message says what was expected in kind, and a hint."""


def solutions_enabled() -> bool:
    """Whether the solution cells run: the one place that reads ``RIA_SOLUTIONS``.

    Unset, empty, ``0``, ``false``, ``no`` or ``off``: False (a learner's Run All). ``1``,
    ``true``, ``yes`` or ``on`` (any case): True (CI and the book build). Any other value raises
    ValueError naming it.
    """
    text = os.environ.get(SOLUTIONS_VARIABLE, "").strip().lower()
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise ValueError(
        f"{SOLUTIONS_VARIABLE}={text!r} is not understood; allowed: 1/true/yes/on (show the "
        "solutions) or 0/false/no/off/unset (leave the exercises to you)"
    )


def grading_record() -> Path | None:
    """The file verdicts go to in grading mode, or None outside it: the one place that reads
    ``RIA_GRADING`` (set by :mod:`ria_core.teaching.grading` for the notebook it runs)."""
    text = os.environ.get(GRADING_VARIABLE, "").strip()
    return Path(text) if text else None


def _record(name: str, stage: str, verdict: str, message: str) -> None:
    """Append one verdict to the grading file (one JSON object a line, so that a notebook
    killed midway leaves every verdict recorded so far readable)."""
    path = grading_record()
    if path is None:
        return
    line = {"name": name, "stage": stage, "verdict": verdict, "message": message}
    with path.open("a", encoding="utf-8") as f:
        f.write(json.dumps(line) + "\n")


def is_empty(answer: Any, *, allow_none: bool = False) -> bool:
    """Whether ``answer`` is still a placeholder: ``None`` (unless ``allow_none``), ``"?"`` or
    ``...``."""
    if answer is None:
        return not allow_none
    if answer is Ellipsis:
        return True
    return isinstance(answer, str) and answer.strip() in _PLACEHOLDERS


def check(
    name: str,
    answer: Any,
    expected: Any = _NOTHING,
    *,
    predicate: Callable[[Any], bool] | None = None,
    tol: float = 1e-9,
    hint: str | None = None,
    allow_none: bool = False,
) -> bool:
    """Check the learner's ``answer`` to an exercise; return True when it is right.

    Args:
        name: The variable the learner fills, e.g. ``"answer_1"``; every message names it.
        answer: Its value.
        expected: The reference value. Numbers are compared within ``tol``; arrays and tensors
            by shape, then value by value within ``tol``; dataclasses (a ``Config``) field by
            field; anything else with ``==``.
        predicate: A test of the answer, for exercises with no single reference value (called
            only on a non-empty answer, after the comparison with ``expected`` if both are
            given).
        tol: Largest absolute difference accepted between numbers.
        hint: Added to the message of a wrong answer.
        allow_none: ``None`` is a possible answer; only ``"?"`` or ``...`` mean empty.

    Returns:
        bool: True for a right answer, after printing ``NAME: correct``; False for an empty one,
        after printing ``NAME is empty: ...``, so that the rest of the chapter still runs. In
        grading mode (:func:`grading_record`) the verdict is recorded, and a wrong answer
        prints its message and returns False.

    Raises:
        ExerciseError: The answer is wrong (outside grading mode), or empty although
            ``RIA_SOLUTIONS`` is set.
    """
    __tracebackhide__ = True  # pytest and IPython show the message, not this frame
    if expected is _NOTHING and predicate is None:
        raise TypeError("check() needs expected, predicate or both")
    if is_empty(answer, allow_none=allow_none):
        return _empty(name, answer, "check")
    problem = None
    if expected is not _NOTHING:
        problem = _compare(name, answer, expected, tol)
    if problem is None and predicate is not None:
        try:
            passed = bool(predicate(answer))
        except Exception as err:  # a wrong kind of answer breaks the test: say so
            problem = f"{name} could not be checked ({type(err).__name__}: {err})"
        else:
            if not passed:
                problem = f"{name} = {_describe(answer)} does not pass the check"
    if problem is not None:
        return _wrong(name, "check", problem + (f". Hint: {hint}" if hint else ""))
    _record(name, "check", PASSED, "correct")
    print(f"{name}: correct")
    return True


def check_form(
    name: str,
    answer: Any,
    *,
    kind: Any = None,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
    low: float | None = None,
    high: float | None = None,
    hint: str = "",
) -> bool:
    """Check the *form* of the learner's ``answer``, never its value: the visible check.

    Args:
        name: The variable the learner fills, e.g. ``"answer_1"``; every message names it.
        answer: Its value.
        kind: What it must be: ``float`` (any real number, 0-d arrays and tensors included),
            ``int`` (an integral number), ``bool``, ``np.ndarray``, ``torch.Tensor``,
            ``"array"`` (an array, a tensor or a list of numbers), any other type (checked with
            ``isinstance``), or a tuple of these (any one will do). None: any kind.
        shape: The shape of an array answer; ``None`` in an entry accepts any length there.
        finite: Every number in the answer must be finite (no nan, no inf).
        low: Smallest value allowed (inclusive), for every number in the answer.
        high: Largest value allowed (inclusive).
        hint: Added to the message of a wrong form.

    Returns:
        bool: True for an answer of the right form, after printing ``NAME: has the right form
        (it is graded later)``; False for an empty one, after printing ``NAME is empty: ...``. In
        grading mode a wrong form is recorded, printed and returns False.

    Raises:
        ExerciseError: The form is wrong (outside grading mode), or the answer is empty
            although ``RIA_SOLUTIONS`` is set.
    """
    __tracebackhide__ = True
    if is_empty(answer, allow_none=kind is type(None)):
        return _empty(name, answer, "form")
    problem = _form_problem(name, answer, kind, shape, finite, low, high)
    if problem is not None:
        return _wrong(name, "form", problem + (f". Hint: {hint}" if hint else ""))
    _record(name, "form", PASSED, "right form")
    print(f"{name}: has the right form (it is graded later)")
    return True


def _empty(name: str, answer: Any, stage: str) -> bool:
    __tracebackhide__ = True
    if solutions_enabled():
        raise ExerciseError(
            f"{name} is empty although {SOLUTIONS_VARIABLE} is set: the solution cell "
            "above did not fill it"
        )
    message = (
        f"{name} is empty: replace {answer!r} with your code in the cell above, then run "
        "this check again"
    )
    _record(name, stage, EMPTY, message)
    print(message)
    return False


def _wrong(name: str, stage: str, message: str) -> bool:
    __tracebackhide__ = True
    if grading_record() is None:
        raise ExerciseError(message)
    _record(name, stage, WRONG, message)
    print(message)
    return False


# ---------------------------------------------------------------------- forms
def _form_problem(
    name: str,
    answer: Any,
    kind: Any,
    shape: tuple[int | None, ...] | None,
    finite: bool,
    low: float | None,
    high: float | None,
) -> str | None:
    """None when ``answer`` has the form asked for, else what is wrong with it."""
    if kind is not None:
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not any(_is_kind(answer, k) for k in kinds):
            wanted = " or ".join(_kind_name(k) for k in kinds)
            size = _size(answer)
            extra = (
                "; take it out with float(...) or .item()"
                if size == 1 and any(k in (float, int) for k in kinds)
                else ""
            )
            return f"{name} should be {wanted}, got {_describe(answer)}{extra}"
    if shape is not None:
        got = _shape(answer)
        if got is None:
            return f"{name} should have shape {tuple(shape)}, got {_describe(answer)}"
        same = len(got) == len(shape) and all(
            w is None or w == g for w, g in zip(shape, got, strict=True)
        )
        if not same:
            wanted = tuple("any" if w is None else w for w in shape)
            return f"{name} has shape {got}, expected shape {wanted}"
    if not (finite or low is not None or high is not None):
        return None
    values = _numbers(answer)
    if values is None:  # not numbers: finiteness and range do not apply
        return None
    if finite and not np.isfinite(values).all():
        bad = int((~np.isfinite(values)).sum())
        return f"{name} holds {bad} value(s) that are nan or infinite"
    if low is not None and values.size and values.min() < low:
        return f"{name} holds a value below {low:g} (smallest {values.min():.6g})"
    if high is not None and values.size and values.max() > high:
        return f"{name} holds a value above {high:g} (largest {values.max():.6g})"
    return None


def _is_kind(x: Any, kind: Any) -> bool:
    if kind is float:
        return _is_scalar(x) and not _is_bool(x) and not isinstance(_item(x), complex)
    if kind is int:
        if not _is_scalar(x) or _is_bool(x):
            return False
        value = _item(x)
        return isinstance(value, numbers.Integral) or (
            isinstance(value, float) and value.is_integer()
        )
    if kind is bool:
        return _is_bool(x) or (_is_array(x) and tuple(x.shape) == () and _is_bool(_item(x)))
    if kind == "array":
        return _is_array(x) or (isinstance(x, list | tuple) and _numbers(x) is not None)
    torch = _torch()
    if torch is not None and kind is torch.Tensor:
        return _is_tensor(x)
    if isinstance(kind, type):
        return isinstance(x, kind) and not (_is_bool(x) and kind is not bool and kind is not object)
    raise TypeError(f"check_form() does not know the kind {kind!r}")


def _kind_name(kind: Any) -> str:
    names = {float: "a number", int: "a whole number", bool: "True or False"}
    if kind in names:
        return names[kind]
    if kind == "array":
        return "an array, a tensor or a list of numbers"
    if kind is np.ndarray:
        return "a numpy array"
    torch = _torch()
    if torch is not None and kind is torch.Tensor:
        return "a torch tensor"
    return f"a {getattr(kind, '__name__', kind)}"


def _shape(x: Any) -> tuple[int, ...] | None:
    if _is_array(x):
        return tuple(int(n) for n in x.shape)
    if isinstance(x, list | tuple):
        try:
            return tuple(np.shape(np.asarray(x, dtype=float)))
        except (TypeError, ValueError):
            return (len(x),)
    if _is_scalar(x):
        return ()
    return None


def _numbers(x: Any) -> np.ndarray | None:
    """The numbers an answer holds, as a float array, or None when it does not hold numbers."""
    if _is_bool(x):
        return None
    try:
        values = _to_numpy(x) if _is_array(x) else np.asarray(x)
    except Exception:
        return None
    if values.dtype == object or values.dtype.kind not in "iuf":
        return None
    return values.astype(float)


# ---------------------------------------------------------------------- comparisons
def _compare(name: str, answer: Any, expected: Any, tol: float) -> str | None:
    """None when ``answer`` matches ``expected``, else what is wrong with it."""
    if _is_bool(expected):
        if not _is_bool(answer):
            return f"{name} should be True or False, got {_describe(answer)}"
        return None if bool(answer) == bool(expected) else f"{name} = {bool(answer)} is not right"
    if expected is None:
        return None if answer is None else f"{name} should be None, got {_describe(answer)}"
    if _is_scalar(expected):
        return _compare_numbers(name, answer, _item(expected), tol)
    if _is_array(expected):
        return _compare_arrays(name, answer, _to_numpy(expected), tol)
    if dataclasses.is_dataclass(expected) and not isinstance(expected, type):
        return _compare_dataclasses(name, answer, expected)
    try:
        same = bool(answer == expected)
    except Exception:  # e.g. an array compared with a list: ambiguous truth value
        same = False
    if same:
        return None
    if not isinstance(answer, type(expected)):
        return f"{name} should be a {type(expected).__name__}, got {_describe(answer)}"
    return f"{name} = {_describe(answer)} is not right"


def _compare_numbers(name: str, answer: Any, expected: float, tol: float) -> str | None:
    if _is_bool(answer) or not _is_scalar(answer):
        size = _size(answer)
        extra = "; take it out with float(...) or .item()" if size == 1 else ""
        return f"{name} should be a single number, got {_describe(answer)}{extra}"
    value = _item(answer)
    if isinstance(value, complex):
        return f"{name} should be a real number, got {value!r}"
    if math.isnan(value) or math.isnan(expected):
        if math.isnan(value) and math.isnan(expected):
            return None
        if math.isnan(expected):
            return f"{name} = {value:.6g}, but the reference value is nan here"
        return f"{name} is nan (a 0/0 or a log of a negative number?)"
    if abs(value - expected) <= tol:
        return None
    side = "too large" if value > expected else "too small"
    return f"{name} = {value:.6g} is {side} (the check allows a difference of {tol:g})"


def _compare_arrays(name: str, answer: Any, expected: np.ndarray, tol: float) -> str | None:
    if not (_is_array(answer) or isinstance(answer, list | tuple)):
        return (
            f"{name} should be an array or tensor of shape {tuple(expected.shape)}, got "
            f"{_describe(answer)}"
        )
    try:
        value = _to_numpy(answer) if _is_array(answer) else np.asarray(answer)
    except Exception as err:
        return f"{name} could not be read as an array ({type(err).__name__}: {err})"
    if value.shape != expected.shape:
        return f"{name} has shape {tuple(value.shape)}, expected shape {tuple(expected.shape)}"
    try:
        value = value.astype(float)
        wanted = expected.astype(float)
    except (TypeError, ValueError):
        return None if np.array_equal(value, expected) else f"{name} has the wrong entries"
    diff = np.abs(value - wanted)
    diff[np.isnan(value) & np.isnan(wanted)] = 0.0
    diff[np.isnan(diff)] = np.inf
    wrong = diff > tol
    if not wrong.any():
        return None
    where = np.unravel_index(int(np.argmax(diff)), diff.shape)
    index = tuple(int(i) for i in where)
    return (
        f"{name} differs from the expected values in {int(wrong.sum())} of {wrong.size} "
        f"entries (largest difference {diff.max():.3g} at index {index}; the check allows "
        f"{tol:g})"
    )


def _compare_dataclasses(name: str, answer: Any, expected: Any) -> str | None:
    if type(answer) is not type(expected):
        return f"{name} should be a {type(expected).__name__}, got {_describe(answer)}"
    mine, wanted = _flatten(dataclasses.asdict(answer)), _flatten(dataclasses.asdict(expected))
    differ = [key for key in sorted(set(mine) | set(wanted)) if mine.get(key) != wanted.get(key)]
    if not differ:
        return None
    shown = "; ".join(
        f"{key} is {mine.get(key)!r} (expected {wanted.get(key)!r})" for key in differ[:5]
    )
    more = f" and {len(differ) - 5} more" if len(differ) > 5 else ""
    return f"{name} differs in {len(differ)} field(s): {shown}{more}"


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in d.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = tuple(value) if isinstance(value, list) else value
    return out


# ---------------------------------------------------------------------- kinds of values
def _torch() -> Any:
    return sys.modules.get("torch")  # a tensor exists only once torch is imported


def _is_tensor(x: Any) -> bool:
    torch = _torch()
    return torch is not None and isinstance(x, torch.Tensor)


def _is_bool(x: Any) -> bool:
    return isinstance(x, bool | np.bool_)


def _is_scalar(x: Any) -> bool:
    """A single real or complex number: Python or numpy scalars, 0-d arrays and tensors."""
    if isinstance(x, numbers.Number | np.number):
        return True
    if isinstance(x, np.ndarray) or _is_tensor(x):
        return x.ndim == 0 and not _is_bool(_item(x))
    return False


def _is_array(x: Any) -> bool:
    return isinstance(x, np.ndarray) or _is_tensor(x)


def _item(x: Any) -> Any:
    if isinstance(x, np.ndarray) or _is_tensor(x):
        return x.item()
    if isinstance(x, np.generic):
        return x.item()
    return x


def _to_numpy(x: Any) -> np.ndarray:
    if _is_tensor(x):
        return x.detach().cpu().numpy()
    return np.asarray(x)


def _size(x: Any) -> int | None:
    if _is_array(x):
        return int(np.prod(tuple(x.shape)))
    if isinstance(x, list | tuple):
        return len(x)
    return None


def _describe(x: Any) -> str:
    """A short description of a value, for messages."""
    if _is_tensor(x):
        return f"a tensor of shape {tuple(x.shape)}"
    if isinstance(x, np.ndarray):
        return f"an array of shape {x.shape}"
    if _is_bool(x):
        return repr(bool(x))
    if isinstance(x, numbers.Integral):
        return str(int(x))
    if isinstance(x, numbers.Real):
        return f"{float(x):.6g}"
    text = repr(x)
    if len(text) > 60:
        text = text[:57] + "..."
    if x is None or isinstance(x, numbers.Number | str | list | tuple | dict):
        return text
    return f"a {type(x).__name__} ({text})"
