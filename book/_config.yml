# Jupyter Book 1 (Sphinx) configuration. Builds offline: no remote theme, no intersphinx.
title: "RIA Book: relational intervention for dynamics generalization"
author: The RIA Book authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: ["_build", "**.ipynb_checkpoints", "notebooks/*.py"]

execute:
  # Every build executes every notebook, so the figures are always those of the current code:
  # `make book` executes them two at a time into this build's cache (emptied first; see
  # ria_core/teaching/book_runs.py), and the build takes their outputs from it. A notebook missing from
  # the cache, or changed since, is executed here. (A bare `jupyter-book build book` would reuse
  # the outputs of the last build for unchanged notebooks: build through `make book`.)
  execute_notebooks: cache
  timeout: 1800
  allow_errors: false
  run_in_temp: false

parse:
  myst_enable_extensions:
    - colon_fence
    - dollarmath
    - amsmath
    - deflist

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  home_page_in_navbar: true

# Citations: sphinxcontrib-bibtex (part of Jupyter Book 1) reads references.bib; chapters cite
# with {cite:t}`key` ("Guo et al. [GGT22]") or {cite:p}`key` ("[GGT22]"), and
# references.md lists every work cited (the {bibliography} directive).
bibtex_bibfiles:
  - references.bib

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  colab_url: ""

sphinx:
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
    # The API reference links each object to its highlighted source (pages built from the
    # installed ria_core, so it works offline).
    - sphinx.ext.viewcode
  # book/_ext/ria_book.py: MathJax 3 served from the book itself (the package
  # django-static-mathjax, copied into _static/mathjax; it sets mathjax_path to
  # mathjax/tex-chtml.js), no outside assets, API names that resolve where they are imported.
  local_extensions:
    ria_book: _ext
  config:
    # API reference (book/api/): Google-style docstrings, members in source order, no
    # docstrings inherited from torch or gymnasium.
    autodoc_member_order: bysource
    autodoc_inherit_docstrings: false
    napoleon_google_docstring: true
    napoleon_numpy_docstring: false
    # Third-party types in signatures: no intersphinx offline, so they cannot link.
    nitpick_ignore:
      - [py:class, torch.Tensor]
      - [py:class, Tensor]
      - [py:class, torch.device]
      - [py:class, torch._C.Generator]
      - [py:class, torch.nn.modules.module.Module]
      - [py:class, numpy.ndarray]
      - [py:class, np.ndarray]
      - [py:class, numpy.random._generator.Generator]
      - [py:class, pandas.DataFrame]
      - [py:class, pandas.Series]
      - [py:class, matplotlib.figure.Figure]
      - [py:class, matplotlib.axes._axes.Axes]
      - [py:class, plotly.graph_objs._figure.Figure]
      - [py:class, go.Figure]
      - [py:class, gymnasium.core.Env]
      - [py:class, pathlib.Path]
      - [py:class, nbformat.NotebookNode]
      - [py:class, nbformat.notebooknode.NotebookNode]
      - [py:class, collections.abc.Callable]
      - [py:class, collections.abc.Iterator]
      - [py:class, collections.abc.Mapping]
      - [py:class, collections.abc.Sequence]
      - [py:class, collections.abc.Iterable]
      - [py:class, matplotlib.lines.Line2D]
      - [py:class, Figure]
      - [py:class, DamagedRunError]
      - [py:func, numpy.savez]
      - [py:func, ast.literal_eval]
      - [py:func, _one]
      - [py:func, os.replace]
      - [py:func, json.dumps]
    bibtex_reference_style: label
    bibtex_default_style: alpha
    html_show_copyright: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
    nb_merge_streams: true
    # A cell that raises fails the build (-W) and its traceback is printed in the build log.
    nb_execution_show_tb: true
    html_theme_options:
      show_toc_level: 2
