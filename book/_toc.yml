format: jb-book
root: intro
parts:
  - caption: The method
    chapters:
      - file: notebooks/01_dynamics_families
  - caption: Reference
    chapters:
      - file: notation
      - file: references
