"""The book's one number formatter and the cells it makes: scientific notation where plain
notation would open with four zeros, and no line break inside an interval or a relation."""

import pandas as pd

from companion.book import tables

NB = tables.NBSP


def test_figures_writes_float_noise_in_scientific_notation():
    assert tables.figures(0.0000982) == f"9.82{NB}×{NB}10⁻⁵"
    assert tables.figures(-0.0000097) == f"-9.7{NB}×{NB}10⁻⁶"
    # from 10^-4 up, plain notation as before (the README's numbers do not move)
    assert [tables.figures(v) for v in (0.0001, 0.000239, -0.000463, 0.0112)] == \
        ["0.0001", "0.000239", "-0.000463", "0.0112"]


def test_an_interval_or_a_relation_never_breaks():
    text = tables.unbroken(tables.interval(0.0000097, 0.0000044, 0.000016))
    # the estimate may stand over its interval; inside either, no line breaks
    assert text == f"9.7{NB}×{NB}10⁻⁶ [4.4{NB}×{NB}10⁻⁶,{NB}1.6{NB}×{NB}10⁻⁵]"
    assert tables.unbroken("< 0.0001") == f"<{NB}0.0001"
    assert tables.unbroken("[0.0072, 0.0378]") == f"[0.0072,{NB}0.0378]"
    # words around them still break between words
    assert tables.unbroken("ties to the higher mean, 1 [0.5, 2] (some trials never)") == \
        f"ties to the higher mean, 1 [0.5,{NB}2] (some trials never)"
    assert tables.unbroken(3) == 3


def test_every_frame_shown_in_a_kernel_keeps_its_intervals_whole():
    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance()
    tables.show_frames_with_corner_names()
    df = pd.DataFrame({"95% interval": ["[0.0072, 0.0378]"], "Holm p": ["< 0.0001"]})
    html = shell.display_formatter.formatters["text/html"](df)
    assert f"[0.0072,{NB}0.0378]" in html and f"&lt;{NB}0.0001" in html
    assert df.iloc[0, 0] == "[0.0072, 0.0378]"   # the frame itself is unchanged
    styled = tables.wrapped(pd.DataFrame({"m": ["1 [0, 2]"]})).to_html()
    assert f"1 [0,{NB}2]" in styled
