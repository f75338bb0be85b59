"""`ria_core`'s public face: every name the notebooks import from the package resolves."""

import ast
import pkgutil
from pathlib import Path

import pytest

import ria_core

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("0*.py"))


@pytest.mark.parametrize("name", sorted(ria_core.PUBLIC))
def test_each_public_name_is_its_modules(name):
    assert name not in {m.name for m in pkgutil.iter_modules(ria_core.__path__)}  # no shadowing
    module, attribute = ria_core.PUBLIC[name]
    assert getattr(ria_core, name) is getattr(__import__(module, fromlist=[attribute]), attribute)
    assert attribute == name  # one name for one thing, in the library as in the notebooks


def test_an_unknown_name_is_an_attribute_error_that_names_it():
    with pytest.raises(AttributeError, match="no attribute 'no_such_thing'"):
        ria_core.no_such_thing  # noqa: B018


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_a_notebook_imports_ria_core_in_one_statement_from_the_face(path):
    tree = ast.parse(path.read_text())
    imports = [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ria_core")
    ]
    assert [node.module for node in imports] == ["ria_core"], path.name
    submodules = {m.name for m in pkgutil.iter_modules(ria_core.__path__)}  # e.g. paper
    assert {a.name for a in imports[0].names} <= set(ria_core.__all__) | submodules
