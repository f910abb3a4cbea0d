"""Entry points: the command line (``python -m companion``, :mod:`~companion.cli.commands`),
the chapter runner that ``make book`` and ``make test`` use (:mod:`~companion.cli.chapters`),
the PDF printer (:mod:`~companion.cli.pdf`) and the headless browser the page tests drive
(:mod:`~companion.cli.browser`). Each builds the :class:`~companion.pipeline.profiles.Config`
and sets up the process (:func:`companion.pipeline.session.start`) before any work."""
