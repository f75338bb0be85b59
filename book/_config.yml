# Jupyter Book 1 (Sphinx) configuration. Builds offline: no remote theme, no intersphinx.
title: "RIA Book: relational intervention for dynamics generalization"
author: The RIA Book authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: ["_build", "**.ipynb_checkpoints", "notebooks/*.py"]

execute:
  # Every build executes every notebook, so the figures are always those of the current code.
  execute_notebooks: force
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

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  colab_url: ""

sphinx:
  config:
    html_show_copyright: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
    nb_merge_streams: true
    html_theme_options:
      show_toc_level: 2
