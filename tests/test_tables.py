"""The book's one number formatter and the cells it makes (:mod:`companion.book.formatting`):
scientific notation where plain notation would open with four zeros, no line break inside
an interval or a relation; and every public function of the presentation's tables and
claims has a test."""

import importlib
import inspect
import math
import pkgutil
import re
from pathlib import Path

import pandas as pd

from companion.book import formatting

NB = formatting.NBSP
TESTS = Path(__file__).resolve().parent


def test_figures_writes_float_noise_in_scientific_notation():
    assert formatting.figures(0.0000982) == f"9.82{NB}×{NB}10⁻⁵"
    assert formatting.figures(-0.0000097) == f"-9.7{NB}×{NB}10⁻⁶"
    # from 10^-4 up, plain notation as before (the README's numbers do not move)
    assert [formatting.figures(v) for v in (0.0001, 0.000239, -0.000463, 0.0112)] == \
        ["0.0001", "0.000239", "-0.000463", "0.0112"]


def test_an_interval_or_a_relation_never_breaks():
    text = formatting.unbroken(formatting.interval(0.0000097, 0.0000044, 0.000016))
    # the estimate may stand over its interval; inside either, no line breaks
    assert text == f"9.7{NB}×{NB}10⁻⁶ [4.4{NB}×{NB}10⁻⁶,{NB}1.6{NB}×{NB}10⁻⁵]"
    assert formatting.unbroken("< 0.0001") == f"<{NB}0.0001"
    assert formatting.unbroken("[0.0072, 0.0378]") == f"[0.0072,{NB}0.0378]"
    # words around them still break between words
    assert formatting.unbroken("ties to the higher mean, 1 [0.5, 2] (some trials never)") == \
        f"ties to the higher mean, 1 [0.5,{NB}2] (some trials never)"
    assert formatting.unbroken(3) == 3


def test_every_frame_shown_in_a_kernel_keeps_its_intervals_whole():
    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance()
    formatting.show_frames_with_corner_names()
    df = pd.DataFrame({"95% interval": ["[0.0072, 0.0378]"], "Holm p": ["< 0.0001"]})
    html = shell.display_formatter.formatters["text/html"](df)
    assert f"[0.0072,{NB}0.0378]" in html and f"&lt;{NB}0.0001" in html
    assert df.iloc[0, 0] == "[0.0072, 0.0378]"   # the frame itself is unchanged
    styled = formatting.wrapped(pd.DataFrame({"m": ["1 [0, 2]"]})).to_html()
    assert f"1 [0,{NB}2]" in styled


def test_an_interval_is_the_estimate_and_its_ends_or_the_estimate_alone():
    assert formatting.interval(0.5, 0.25, 0.75) == "0.5 [0.25, 0.75]"
    assert formatting.interval(0.123456, 0.1, 0.2, 2) == "0.12 [0.1, 0.2]"
    assert formatting.interval(0.5, math.nan, math.nan) == "0.5"


def test_numbers_listed_as_a_sentence_lists_them():
    assert formatting.listed([0.5, 0.6, 0.9]) == "0.5, 0.6, 0.9"
    assert formatting.listed([]) == "none" and formatting.listed((), "no value") == "no value"


def test_relation_of_two_intervals():
    assert formatting.relation((0.0, 1.0), (2.0, 3.0)) == "fewer than"
    assert formatting.relation((4.0, 5.0), (2.0, 3.0)) == "more than"
    assert formatting.relation((1.0, 2.5), (2.0, 3.0)) == "within the interval of"
    assert formatting.relation((0.0, 1.0), (2.0, 3.0), ("below", "above", "beside")) == "below"


def test_a_constant_or_a_budget_as_a_cell():
    assert formatting.value_text((1.0, 2.5)) == "1, 2.5"          # one entry per track
    assert formatting.value_text(0.7853981633974483) == "0.7854"  # four significant figures
    assert formatting.value_text(100_000) == "100,000"
    assert formatting.value_text(True) == "yes" and formatting.value_text(False) == "no"
    assert formatting.value_text("tanh") == "tanh"


def test_arm_names_and_symbols_take_subscripts():
    assert formatting.arm(0) == "μ₀" and formatting.arm(12) == "μ₁₂" and formatting.arm("k") == "μₖ"
    assert formatting.symbol_label("V_u") == "Vᵤ" and formatting.symbol_label("h_0") == "h₀"
    assert formatting.symbol_label("E[V]") == "E[V]"


# ---- every public function of the presentation's tables and claims has a test ------------

def _presentation_functions():
    from companion.book import tables

    names = ["companion.book.formatting", "companion.book.claims"] + \
        [m.name for m in pkgutil.iter_modules(tables.__path__, "companion.book.tables.")]
    for name in names:
        module = importlib.import_module(name)
        for fn_name, fn in inspect.getmembers(module, inspect.isfunction):
            if not fn_name.startswith("_") and fn.__module__ == name:
                yield name, fn_name


def test_every_table_and_claims_function_has_a_test():
    calls = "\n".join(p.read_text() for p in TESTS.glob("test_*.py"))
    functions = list(_presentation_functions())
    assert len(functions) > 40   # the modules were found
    untested = [f"{m}.{n}" for m, n in functions if not re.search(rf"\b{n}\(", calls)]
    assert not untested, f"table functions without a test: {untested}"
