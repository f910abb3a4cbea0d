"""Chapter 09's table (:mod:`companion.book.tables.readings`): the paper's words read
another way, beside chapter 07's reading of them."""

from companion.book.tables import readings as reading_tables
from companion.stats import Claim
from companion.studies import readings


def test_each_reading_beside_the_words_and_chapter_07s_verdict():
    first = [Claim("found_vs_ucb", "d", "<0", -1.0, -3.0, 1.0, 0.4, 10, "paired t",
                   holm_p=0.8, verdict="not established", unit="episodes")]
    other = [Claim(readings.ARM_FOUND, "d", "<0", -3.0, -5.0, -1.0, 0.00001, 10, "paired t",
                   holm_p=0.00005, verdict="holds", unit="episodes")]
    frame = reading_tables.readings_frame(other, first, 10)
    assert frame.index.name == "this draw (10 trials)" and list(frame.index) == [
        "finds the best basis policy faster than plain UCB, per episode"]
    row = frame.iloc[0]
    assert row["the paper's words"] == ("“finds the best basis policy function much faster than MAB without "
                                        "causal bounds” (Sec. 4)")
    assert row["chapter 07's reading"] == "fewer episodes than plain UCB: not established"
    assert row["this reading: effect [95%]"] == "-3 [-5, -1] episodes"
    assert row["Holm p"] == "< 0.0001" and row["verdict"] == "holds"
