"""The getting-started and instructors pages: every `ria` command they print parses with the
real command line (its subcommand, options, methods and families exist), and every Python name
they import exists."""

from __future__ import annotations

import importlib
import re
import shlex
from pathlib import Path

import pytest

from ria_core.experiment.cli import build_parser

BOOK = Path(__file__).resolve().parents[1] / "book"
PAGES = ("getting_started.md", "instructors.md")


def _commands(text: str) -> list[list[str]]:
    """The `ria ...` command lines of the page's bash blocks (continuations joined)."""
    found = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#")[0].strip()
            if not line or Path(line.split()[0]).name not in ("ria", "ria-grade"):
                continue
            words = shlex.split(line)
            if words:
                found.append([Path(words[0]).name, *words[1:]])
    return found


def _options(parser) -> set[str]:
    return {o for action in parser._actions for o in action.option_strings}


def _subparser(name: str):
    parser = build_parser()
    for action in parser._actions:
        if getattr(action, "choices", None) and name in action.choices:
            return action.choices[name]
    raise AssertionError(f"ria has no subcommand {name!r}")


@pytest.mark.parametrize("page", PAGES)
def test_the_pages_commands_exist(page):
    commands = _commands((BOOK / page).read_text())
    if page == "instructors.md":
        assert {c[1] for c in commands if c[0] == "ria"} == {"sweep", "report"}
        assert any(c[0] == "ria-grade" for c in commands)
    for words in commands:
        if words[0] == "ria-grade":
            from ria_core.teaching.grading import main

            with pytest.raises(SystemExit) as info:
                main(["--help"])
            assert info.value.code == 0
            assert {"--source", "--out"} <= {w for w in words if w.startswith("--")}
            continue
        sub = _subparser(words[1])
        known = _options(sub)
        for word in words[2:]:
            if word.startswith("--"):
                assert word.split("=")[0] in known, (page, word)
        args = dict(zip(words[2:], words[3:], strict=False))
        if "--methods" in args:
            from ria_core import METHODS

            for method in args["--methods"].split(","):
                assert method in METHODS, method
        if "--envs" in args:
            from ria_core import families

            for env in args["--envs"].split(","):
                assert env in families(), env


@pytest.mark.parametrize("page", PAGES)
def test_the_pages_python_imports_exist(page):
    text = (BOOK / page).read_text()
    for module, names in re.findall(r"^from (ria_core[\w.]*) import ([\w, ]+)$", text, re.M):
        loaded = importlib.import_module(module)
        for name in names.split(","):
            assert hasattr(loaded, name.strip()), (module, name)


def test_the_pages_are_in_the_table_of_contents_before_the_problem():
    toc = (BOOK / "_toc.yml").read_text()
    start = toc.index("caption: Start here")
    assert start < toc.index("caption: The problem")
    part = toc[start : toc.index("caption: The problem")]
    assert "file: getting_started" in part and "file: instructors" in part
