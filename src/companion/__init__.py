"""Executable companion to Liu, Zhang, Shen and Zavlanos, "Learning without Knowing:
Unobserved Context in Continuous Transfer Reinforcement Learning" (L4DC 2021).

The package is layered; each layer is a folder whose ``__init__`` says its job, and a
module imports only from its own layer and the layers before it
(:data:`companion.pipeline.layers.LAYERS`; a test reads every import and checks it):

=================  =====================================================================
``pipeline``       configuration, the artifact cache, floating-point pins, progress bars
(the root)         the method itself: ``bounds`` (Theorem 1), ``ucb`` (Algorithm 1's
                   index), ``stats`` (intervals and tests), ``paper`` (printed numbers)
``bandit``         Example 1's structural models; Algorithm 1 on many bandit runs
``racing``         the racing experiment of Sec. 4: environment to Fig. 2b
``studies``        beyond the paper: maps, the learner's ceiling, searches, errata
``book``           figures, tables per chapter, words and number formats: in no cached
                   stage's key
``verify``         the committed results files: where they are, what made them, the
                   reference check, one more draw judged, the README's block of claims
``cli``            entry points: the command line, the chapter runner, the PDF printer,
                   the headless browser
=================  =====================================================================

Importing the package changes nothing in the process: the entry points that run the
pipeline set it up with :func:`companion.pipeline.session.start`.
"""

__version__ = "0.1.0"

# first: its clock dates the package's import, against which a module edited later is
# found (companion.pipeline.sources.check); importing it installs nothing
from companion.pipeline import sources as _sources  # noqa: F401
