format: jb-book
root: book/intro
parts:
  - caption: The bandit example
    chapters:
      - file: notebooks/01_bandit_example
      - file: notebooks/02_causal_bounds
      - file: notebooks/03_causal_ucb
  - caption: The racing experiment
    chapters:
      - file: notebooks/04_racing
      - file: notebooks/05_experts
      - file: notebooks/06_basis_policies
      - file: notebooks/07_transfer
      - file: notebooks/08_when_bounds_help
      - file: notebooks/11_draws
  - caption: About this companion
    chapters:
      - file: notebooks/09_errata
      - file: notebooks/10_reproduce
      - file: book/glossary
