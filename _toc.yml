format: jb-book
root: book/intro
parts:
  - caption: The bandit example
    chapters:
      - file: notebooks/01_bandit_example
      - file: notebooks/02_causal_bounds
      - file: notebooks/03_causal_ucb
  - caption: About this companion
    chapters:
      - file: notebooks/08_errata
      - file: notebooks/09_reproduce
