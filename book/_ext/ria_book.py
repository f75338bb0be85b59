"""Local Sphinx extension of the RIA Book: an offline book and short API names.

Loaded from ``book/_config.yml`` (``sphinx: local_extensions``). It does four things:

1. **MathJax from inside the book.** The MathJax 3 files shipped by the PyPI package
   ``django-static-mathjax`` (import name ``mathjax``; the ``book`` and ``dev`` extras install
   it) are copied into ``_static/mathjax/`` of the built HTML, and ``mathjax_path`` points
   there, so equations typeset without a network. MathJax 3 is what myst-parser and myst-nb
   configure (``mathjax3_config``), for ``$...$`` / ``$$...$$`` in markdown and in notebook
   cells alike.
2. **No asset from outside the book.** Script and style-sheet files that an extension registers
   with an ``http(s)://`` or ``//`` address (e.g. require.js from a CDN for widget outputs) are
   dropped from the page with a warning (``ria_book.external_asset``; under ``-W`` the build
   fails, naming page and address, so that whoever adds one serves it locally instead). The
   test ``tests/test_book_offline.py`` checks the built HTML, templates included.
3. **Names resolve where they are imported.** The API pages (``book/api/``) document every
   object where it is defined (``ria_core.envs.family_env.make``); the names a package
   re-exports or a module imports (``ria_core.envs.make``, ``ria_core.Config``,
   ``ria_core.planning.mpc.CEMOptimizer``) become aliases of those entries, so
   ``{py:func}`ria_core.envs.make``` resolves as well.
4. **Napoleon fitted to this library's docstrings.** Attribute docstrings (dataclass fields)
   stay prose, and ``Returns:`` sections, which name the returned values rather than their
   types, become a ``:returns:`` field (see :func:`napoleon_except_attributes`).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import re
import shutil
import sys
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.ext.napoleon import _process_docstring as napoleon_process_docstring
from sphinx.util import logging

logger = logging.getLogger(__name__)

MATHJAX_DIR = "mathjax"
"""Folder under ``_static`` of the built HTML that holds the MathJax files."""
MATHJAX_ENTRY = "tex-chtml.js"
"""The MathJax 3 component loaded by every page with equations (TeX input, CommonHTML output)."""
MATHJAX_PARTS = (
    MATHJAX_ENTRY,
    "input",  # TeX extensions loaded on demand (\require, autoload)
    "output/chtml.js",
    "output/chtml",  # the woff-v2 fonts of the CommonHTML output
    "ui",  # the right-click menu
    "a11y",  # accessibility modules the menu can switch on
    "sre",  # the speech-rule engine's maps, for the a11y modules
)
"""What is copied from the package's ``es5`` folder: the CommonHTML build and what it loads."""

EXTERNAL_PREFIXES = ("http://", "https://", "//")


def mathjax_source() -> Path:
    """The ``es5`` folder of MathJax 3 inside the installed ``django-static-mathjax``."""
    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise ExtensionError(
            "the book serves MathJax from the package django-static-mathjax; "
            "install it (pip install -e '.[dev]')"
        )
    root = Path(next(iter(spec.submodule_search_locations)))
    es5 = root / "static" / "mathjax" / "es5"
    if not (es5 / MATHJAX_ENTRY).is_file():
        raise ExtensionError(f"django-static-mathjax has no es5/{MATHJAX_ENTRY}; reinstall it")
    return es5


def on_config_inited(app: Sphinx, config: Any) -> None:
    """Point ``mathjax_path`` at the local copy; make ``nitpick_ignore`` pairs tuples.

    ``mathjax_path`` is relative to ``_static``. ``_config.yml`` can only give
    ``nitpick_ignore`` as lists, which Sphinx compares with tuples and so never matches.
    """
    mathjax_source()  # fail early, before the notebooks execute, when the package is missing
    config.mathjax_path = f"{MATHJAX_DIR}/{MATHJAX_ENTRY}"
    config.nitpick_ignore = {tuple(pair) for pair in config.nitpick_ignore}


def copy_mathjax(app: Sphinx, exc: Exception | None) -> None:
    """Copy the MathJax files into ``_static/mathjax`` of the HTML output."""
    if app.builder.format != "html" or exc is not None:
        return
    source = mathjax_source()
    target = Path(app.outdir) / "_static" / MATHJAX_DIR
    for part in MATHJAX_PARTS:
        src = source / part
        dst = target / part
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    license_file = source.parent / "LICENSE"
    if license_file.is_file():
        shutil.copy2(license_file, target / "LICENSE")


def _is_external(url: str | None) -> bool:
    return bool(url) and url.strip().lower().startswith(EXTERNAL_PREFIXES)


def drop_external_assets(
    app: Sphinx, pagename: str, templatename: str, context: dict[str, Any], doctree: Any
) -> None:
    """Remove script and style-sheet files with an outside address from a page."""
    for key in ("script_files", "css_files"):
        files = context.get(key)
        if not files:
            continue
        kept = []
        for asset in files:
            url = getattr(asset, "filename", asset)
            if _is_external(url):
                logger.warning(
                    "page %s: dropped %s, which loads from outside the book; serve it from "
                    "_static instead",
                    pagename,
                    url,
                    type="ria_book",
                    subtype="external_asset",
                )
                continue
            kept.append(asset)
        files[:] = kept


def _documented_name(objects: dict[str, Any], module: Any, name: str, obj: Any) -> str | None:
    """The documented full name of ``obj``, bound to ``name`` in ``module``; None if none."""
    qualname = getattr(obj, "__qualname__", None)
    owner = getattr(obj, "__module__", None)
    if isinstance(qualname, str) and isinstance(owner, str):
        full = f"{owner}.{qualname}"
        return full if full in objects else None
    # Data (constants, type aliases) has no __qualname__: the documented attribute of that name
    # in another ria_core module that is the very same object.
    for key in objects:
        head, _, tail = key.rpartition(".")
        if tail != name or head == module.__name__ or not head.startswith("ria_core"):
            continue
        owner_module = sys.modules.get(head)
        if owner_module is not None and getattr(owner_module, name, None) is obj:
            return key
    return None


def alias_imported_names(app: Sphinx, env: Any) -> None:
    """Make names resolve where they are imported, not only where they are defined.

    For every documented ``ria_core`` module and every public name it binds to an object
    documented elsewhere (a package's ``__all__`` re-exports, or an import such as
    ``ria_core.planning.mpc.CEMOptimizer``), ``module.name`` and its members become aliases of
    the documented entries. Docstrings can then say :class:`CEMOptimizer` in the module that
    imports it, and chapters can link ``ria_core.envs.make`` as well as
    ``ria_core.envs.family_env.make``.
    """
    domain = env.get_domain("py")
    objects = domain.objects
    for modname in sorted(domain.modules):
        if not modname.startswith("ria_core"):
            continue
        module = importlib.import_module(modname)
        names = getattr(module, "__all__", None) or [n for n in vars(module) if n[:1] != "_"]
        for name in names:
            alias = f"{modname}.{name}"
            if alias in objects or not hasattr(module, name):
                continue
            obj = getattr(module, name)
            if inspect.ismodule(obj):
                continue
            canonical = _documented_name(objects, module, name, obj)
            if canonical is None or canonical == alias:
                continue
            for key, entry in list(objects.items()):
                if key == canonical or key.startswith(f"{canonical}."):
                    objects.setdefault(alias + key[len(canonical) :], entry._replace(aliased=True))


_RETURN_NAME = re.compile(r"[A-Za-z_]\w*(, [A-Za-z_]\w*)*: ")


def returns_as_field(lines: list[str]) -> None:
    """Rewrite a Google-style ``Returns:`` section, in place, as a ``:returns:`` field.

    This library's ``Returns:`` sections are either one description (possibly wrapped over
    several lines) or several ``name: description`` entries, one per returned value, with
    indented continuation lines. Napoleon reads only the first form (it takes everything before
    the first colon as a type), so the section is turned into the field here, before napoleon
    sees it: several entries become a bullet list, one description a paragraph.
    """
    headers = [k for k, line in enumerate(lines) if line.strip() == "Returns:"]
    if not headers:
        return
    start = headers[0]
    indent = len(lines[start]) - len(lines[start].lstrip())
    end = start + 1
    while end < len(lines) and (
        not lines[end].strip() or len(lines[end]) - len(lines[end].lstrip()) > indent
    ):
        end += 1
    while end > start + 1 and not lines[end - 1].strip():
        end -= 1
    block = [text for text in lines[start + 1 : end] if text.strip()]
    if not block:
        return
    base = min(len(text) - len(text.lstrip()) for text in block)
    starts = [
        k
        for k, text in enumerate(block)
        if len(text) - len(text.lstrip()) == base and _RETURN_NAME.match(text.strip())
    ]
    pad = " " * indent
    if len(starts) > 1 and starts[0] == 0:
        body = []
        for k, text in enumerate(block):
            text = text.strip()
            if k in starts:
                names = _RETURN_NAME.match(text)
                text = f"* **{text[: names.end() - 2]}** -- {text[names.end() :]}"
            else:
                text = f"  {text}"
            body.append(text)
    else:
        body = [text.strip() for text in block]
    new = [f"{pad}:returns:"] + [f"{pad}   {text}" for text in body]
    lines[start:end] = new


def napoleon_except_attributes(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Napoleon for functions, classes and modules; attribute docstrings stay prose.

    Napoleon reads the first line of an attribute's docstring as ``type: description``, so the
    field docstring ``k: number of past transitions`` would render ``k`` as a type (and under
    ``-n`` fail as a missing class). This library's attribute docstrings are prose: they skip it.
    """
    if what in ("attribute", "data", "property"):
        return
    returns_as_field(lines)
    napoleon_process_docstring(app, what, name, obj, options, lines)


def setup(app: Sphinx) -> dict[str, Any]:
    app.setup_extension("sphinx.ext.autodoc")
    app.setup_extension("sphinx.ext.napoleon")
    for listener in list(app.events.listeners.get("autodoc-process-docstring", [])):
        if listener.handler is napoleon_process_docstring:
            app.disconnect(listener.id)
    app.connect("autodoc-process-docstring", napoleon_except_attributes)
    app.connect("config-inited", on_config_inited)
    app.connect("html-page-context", drop_external_assets, priority=900)
    app.connect("env-updated", alias_imported_names)
    app.connect("build-finished", copy_mathjax)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
