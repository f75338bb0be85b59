"""The paper's parameter lists for the six dynamics families, and the helpers that expand them.

Values are copied from the paper's table of environment settings (train lists) and from the
authors' released code (test groups, each a small cross product), so that the library never reads
a data file at run time. ``tests/test_envs.py`` compares every value against the paper's table.

A *setting* is one concrete parameter dict, e.g. ``{"mass": 0.8, "length": 1.1}``. A *grid* is a
dict of per-parameter lists whose cross product gives settings.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

Grid = Mapping[str, Sequence[float]]
"""Per-parameter value lists, e.g. ``{"mass": [0.5, 0.7], "length": [1.3, 1.5]}``."""

# ---------------------------------------------------------------------------------------------
# Train grids (the paper's table) and test groups (the reference code's pairing of the paper's
# test sets: e.g. small masses go with long pendulums, so the test settings lie far from the
# train box in both directions at once).
# ---------------------------------------------------------------------------------------------

PENDULUM_TRAIN: Grid = {
    "mass": [0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.25],
    "length": [0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.25],
}
PENDULUM_TEST_GROUPS: list[Grid] = [
    {"mass": [0.2, 0.4], "length": [1.6, 1.8]},
    {"mass": [0.5, 0.7], "length": [1.3, 1.5]},
    {"mass": [1.3, 1.5], "length": [0.5, 0.7]},
    {"mass": [1.6, 1.8], "length": [0.2, 0.4]},
]

HALFCHEETAH_TRAIN: Grid = {
    "mass": [0.75, 0.85, 1.0, 1.15, 1.25],
    "damping": [0.75, 0.85, 1.0, 1.15, 1.25],
}
HALFCHEETAH_TEST_GROUPS: list[Grid] = [
    {"mass": [0.2, 0.3], "damping": [0.2, 0.3]},
    {"mass": [0.4, 0.5], "damping": [0.4, 0.5]},
    {"mass": [1.5, 1.6], "damping": [1.5, 1.6]},
    {"mass": [1.7, 1.8], "damping": [1.7, 1.8]},
]

CRIPPLE_JOINT_NAMES: tuple[str, ...] = ("bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot")
"""HalfCheetah's actuated joints in action order; ``crippled_joint`` indexes this tuple."""

CRIPPLE_HALFCHEETAH_TRAIN: Grid = {"crippled_joint": [0, 1, 2, 3]}
CRIPPLE_HALFCHEETAH_TEST_GROUPS: list[Grid] = [
    {"crippled_joint": [4]},
    {"crippled_joint": [5]},
]

ANT_TRAIN: Grid = {"leg_mass": [0.85, 0.9, 0.95, 1.0]}
ANT_TEST_GROUPS: list[Grid] = [
    {"leg_mass": [0.2, 0.25, 0.3, 0.35, 0.4]},
    {"leg_mass": [0.4, 0.45, 0.5, 0.55, 0.6]},
]

SLIM_HUMANOID_TRAIN: Grid = {
    "mass": [0.8, 0.9, 1.0, 1.15, 1.25],
    "damping": [0.8, 0.9, 1.0, 1.15, 1.25],
}
SLIM_HUMANOID_TEST_GROUPS: list[Grid] = [
    {"mass": [0.4, 0.5], "damping": [0.4, 0.5]},
    {"mass": [0.6, 0.7], "damping": [0.6, 0.7]},
    {"mass": [1.5, 1.6], "damping": [1.5, 1.6]},
    {"mass": [1.7, 1.8], "damping": [1.7, 1.8]},
]

HOPPER_TRAIN: Grid = {"mass": [0.5, 0.75, 1.0, 1.25, 1.5]}
HOPPER_TEST_GROUPS: list[Grid] = [
    {"mass": [0.25, 0.375]},
    {"mass": [1.75, 2.0]},
]

# The paper's table lists only the test *sets* (its reading would allow any combination, e.g.
# pendulum mass 0.2 with length 0.2). Kept for reference and for drawing; the library's test
# split follows the reference code's groups above.
TEST_SETS_PAPER: dict[str, Grid] = {
    "pendulum": {
        "mass": [0.2, 0.4, 0.5, 0.7, 1.3, 1.5, 1.6, 1.8],
        "length": [0.2, 0.4, 0.5, 0.7, 1.3, 1.5, 1.6, 1.8],
    },
    "halfcheetah": {
        "mass": [0.2, 0.3, 0.4, 0.5, 1.5, 1.6, 1.7, 1.8],
        "damping": [0.2, 0.3, 0.4, 0.5, 1.5, 1.6, 1.7, 1.8],
    },
    "cripple_halfcheetah": {"crippled_joint": [4, 5]},
    "ant": {"leg_mass": [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6]},
    "slim_humanoid": {
        "mass": [0.4, 0.5, 0.6, 0.7, 1.5, 1.6, 1.7, 1.8],
        "damping": [0.4, 0.5, 0.6, 0.7, 1.5, 1.6, 1.7, 1.8],
    },
    "hopper": {"mass": [0.25, 0.375, 1.75, 2.0]},
}

EPISODE_LENGTHS: dict[str, int] = {
    "pendulum": 200,
    "halfcheetah": 1000,
    "cripple_halfcheetah": 1000,
    "ant": 1000,
    "slim_humanoid": 1000,
    "hopper": 500,
}


def grid(lists: Grid) -> list[dict[str, float]]:
    """Expand a grid into its cross product, in a stable order.

    The first parameter varies slowest, e.g. ``{"m": [1, 2], "l": [3, 4]}`` gives
    ``[{m:1,l:3}, {m:1,l:4}, {m:2,l:3}, {m:2,l:4}]``.
    """
    names = list(lists)
    value_lists = [lists[n] for n in names]
    return [dict(zip(names, values, strict=True)) for values in itertools.product(*value_lists)]


def union_of_groups(groups: Sequence[Grid]) -> tuple[list[dict[str, float]], list[list[int]]]:
    """Expand each group's grid and merge them without duplicates (first occurrence wins).

    Returns:
        settings: the deduplicated settings in order of first appearance.
        group_indices: for each group, the indices into ``settings`` of that group's settings
            (a setting shared by two groups, e.g. ant's 0.4, appears in both).
    """
    settings: list[dict[str, float]] = []
    index_of: dict[tuple, int] = {}
    group_indices: list[list[int]] = []
    for group in groups:
        members = []
        for setting in grid(group):
            key = tuple(sorted(setting.items()))
            if key not in index_of:
                index_of[key] = len(settings)
                settings.append(setting)
            members.append(index_of[key])
        group_indices.append(members)
    return settings, group_indices
