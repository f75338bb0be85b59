format: jb-book
root: intro
parts:
  - caption: The problem
    chapters:
      - file: notebooks/01_dynamics_families
      - file: notebooks/02_causal_graph
  - caption: The method
    chapters:
      - file: notebooks/03_cde_acde
      - file: notebooks/04_relation_loss_and_mi
      - file: notebooks/05_training
      - file: notebooks/06_planning
  - caption: Analysis and results
    chapters:
      - file: notebooks/07_cluster_analysis
      - file: notebooks/08_results
      - file: notebooks/09_your_own_family
  - caption: Reference
    chapters:
      - file: notation
      - file: references
      - file: execution
