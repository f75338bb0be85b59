"""Checks for the book's exercises: they test the learner's answer, never the solution's.

Every exercise of a chapter has three cells: the learner's (``answer_1 = None  # your code
here``), a hidden solution cell, and a check cell. The solution cell runs only when
:func:`solutions_enabled`, that is when the ``RIA_SOLUTIONS`` environment variable is set
(``make notebooks``, ``make book-smoke`` and ``make book`` set it, so CI and the built book show
and check the solutions)::

    if solutions_enabled():
        answer_1 = ...

The check cell calls :func:`check`::

    if check("answer_1", answer_1, expected_1, tol=1e-9, hint="which terms contain Z?"):
        print(f"CDE = {answer_1:.3f}")

In a learner's Run All (``RIA_SOLUTIONS`` unset) an answer still at its placeholder (``None``,
``"?"`` or ``...``) prints "answer_1 is empty: ..." and the chapter runs on; a wrong answer
raises :class:`ExerciseError` with what was expected in kind and the hint; a right one prints
"answer_1: correct". With ``RIA_SOLUTIONS`` set, an empty answer is an error too: the solution
cell should have filled it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

SOLUTIONS_VARIABLE = "RIA_SOLUTIONS"
"""The environment variable that turns the solution cells on (``1``, ``true``, ``yes``, ``on``)."""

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
        True for a right answer (after printing "NAME: correct"); False for an empty one
        (after printing "NAME is empty: ..."), so that the rest of the chapter still runs.

    Raises:
        ExerciseError: The answer is wrong, or empty although ``RIA_SOLUTIONS`` is set.
    """
    __tracebackhide__ = True  # pytest and IPython show the message, not this frame
    if expected is _NOTHING and predicate is None:
        raise TypeError("check() needs expected, predicate or both")
    if is_empty(answer, allow_none=allow_none):
        if solutions_enabled():
            raise ExerciseError(
                f"{name} is empty although {SOLUTIONS_VARIABLE} is set: the solution cell "
                "above did not fill it"
            )
        print(
            f"{name} is empty: replace {answer!r} with your code in the cell above, then run "
            "this check again"
        )
        return False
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
        raise ExerciseError(problem + (f". Hint: {hint}" if hint else ""))
    print(f"{name}: correct")
    return True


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
