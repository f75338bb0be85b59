format: jb-book
root: intro
parts:
  - caption: Start here
    chapters:
      - file: getting_started
      - file: instructors
  - caption: The problem
    chapters:
      - file: notebooks/01_dynamics_families
      - file: notebooks/02_causal_graph
  - caption: The method
    chapters:
      - file: notebooks/03_cde_acde
      - file: notebooks/04_relation_loss_and_mi
      - file: notebooks/05_training
      # After training (its loss and loop), before chapters 6-8, which plan with, cluster and
      # compare the baselines it explains.
      - file: baselines
      - file: notebooks/06_planning
  - caption: Analysis and results
    chapters:
      - file: notebooks/07_cluster_analysis
      - file: notebooks/08_findings
      - file: notebooks/09_your_own_family
      - file: notebooks/10_reproduce
  - caption: Research record
    chapters:
      - file: notebooks/r1_study_design
      - file: notebooks/r2_study_results
      - file: notebooks/r3_earlier_study
      - file: notebooks/r4_root_causes
      - file: notebooks/r5_mujoco
      - file: notebooks/r6_returns
      - file: notebooks/r7_ablations
      - file: notebooks/r8_method_engineering
      - file: notebooks/r9_planning_protocol
  - caption: Reference
    chapters:
      - file: notation
      - file: references
      - file: execution
  - caption: API reference
    chapters:
      - file: api/index
        sections:
          - file: api/config
          - file: api/envs
          - file: api/data
          - file: api/models
          - file: api/model
          - file: api/intervention
          - file: api/losses
          - file: api/methods
          - file: api/training
          - file: api/curve
          - file: api/planning
          - file: api/evaluation
          - file: api/analysis
          - file: api/results
          - file: api/runs
          - file: api/cli
