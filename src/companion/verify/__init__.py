"""Verification: the committed results files and what a build is held to.

- :mod:`~companion.verify.files`: where the reference and draws files are, by profile and
  numerics kind;
- :mod:`~companion.verify.provenance`: what made a results file (commit, numerics, code
  digest) and which files are stale;
- :mod:`~companion.verify.compare`: one build's numbers against a reference, exactly (one
  numerics identity) or as one more draw against the draws' spread;
- :mod:`~companion.verify.check`: ``python -m companion check``, the check ``make book``
  ends with;
- :mod:`~companion.verify.readme`: the README's generated block of claims
  (``python -m companion readme``).
"""
