"""The book's tables: data frames with human labels, built from the package's results, one
module per chapter (``racing`` for chapter 04, ``experts`` 05, ``basis`` 06, ``transfer``
07, ``study`` 08, ``readings`` 09, ``pipeline`` 10, ``draws`` 11, ``intro`` the landing
page); the numbers in their cells are written by :mod:`companion.book.formatting`. Beside
the tables, ``study``, ``readings``, ``draws`` and ``intro`` build the words and numbers their pages glue (a dict
glue name -> value, glued in a loop), so that a chapter's cells call and do not compute.

Presentation only: nothing cached imports these modules, so changing a label or a format
rebuilds nothing. This package re-exports nothing: a chapter imports its own module.
"""
