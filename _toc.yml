format: jb-book
root: book/intro
parts:
  - caption: The bandit example
    chapters:
      - file: notebooks/01_bandit_example
      - file: notebooks/02_causal_bounds
      - file: notebooks/03_causal_ucb
