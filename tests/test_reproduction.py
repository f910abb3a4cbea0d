"""The results table: paper beside ours, computed, never typed."""

import numpy as np

from companion import paper
from companion.pipeline import profiles
from companion.book.claims import words
from companion.book import reproduction
from companion.racing import results, table2
from standins import synthetic_result


def fake_table2(**changes) -> table2.Table2:
    fields = dict(p=np.array([0.7, 0.3]), empirical_mean=np.array([0.5, 0.25]), true_value=np.array([-0.1, 0.2]),
                  true_value_se=np.array([0.01, 0.02]), expert_value=np.array([-0.12, 0.25]),
                  expert_value_se=np.array([0.01, 0.02]), lower=np.array([-0.9, -2.7]), upper=np.array([0.4, 0.4]),
                  lower3=np.array([-0.9, -2.7]), upper3=np.array([0.6, 0.8]), value_by_context=np.zeros((2, 2)),
                  ari=1.0, context_agreement=np.ones(2), majority_context=np.array([0, 1]), best_arm=1, gamma=0.99,
                  v_min=-8.0, v_max=1.0, profile="ci", n_expert_episodes=120, n_eval_episodes=400)
    fields.update(changes)
    return table2.Table2(**fields)


def test_example1_rows_are_exact():
    rows = {r["quantity"]: r for r in reproduction.example1_rows()}
    assert len(rows) == len(paper.PAPER_EXAMPLE1) and "π_DI(a=1)" in rows and "E[r | a=1]" in rows
    for r in rows.values():
        assert abs(r["difference"]) < 1e-12, r


def test_example1_rows_follow_the_model(monkeypatch):
    original = reproduction.example1
    monkeypatch.setattr(reproduction, "example1", lambda: original(accuracy=0.8))
    rows = {r["quantity"]: r for r in reproduction.example1_rows()}
    assert abs(rows["E[r | a=1]"]["difference"]) > 0.1   # computed from the model, not copied


def test_table2_rows_compare_each_number():
    rows = reproduction.table2_rows(fake_table2())
    assert len(rows) == 10
    by = {r["quantity"]: r for r in rows}
    assert np.isclose(by["E[V | μ₀]"]["difference"], 0.5 - 0.479)
    # the paper's E[V|do(mu_k)] runs the expert: it is compared with ours, the clone's has no twin
    assert np.isclose(by["E[V | do(μ₁)], expert run"]["difference"], 0.25 - 0.22)
    clone = by["E[V | do(μ₁)], clone run"]
    assert np.isclose(clone["ours"], 0.2) and clone["uncertainty"] == "SE 0.020" and np.isnan(clone["paper"])
    assert np.isclose(by["h of μ₁, eq. (4)"]["paper"], 0.407)


def test_results_table_has_claims_with_intervals():
    res = synthetic_result()
    table = reproduction.results_table(profiles.Config("ci"), fake_table2(), res)
    lists = res.claim_lists()
    ours_n = len(lists[results.OURS])
    claims = table.loc[f"Figure 2b, the paper's claims about Fig. 2b (ci, {res.trials} trials, Holm over these {len(paper.PAPER_CLAIMS)})"]
    assert set(claims.index) == set(paper.PAPER_CLAIMS.values())
    verdicts = {c.name: c.verdict for c in res.claim_list()}
    for key, text in paper.PAPER_CLAIMS.items():
        assert claims.loc[text, "ours"] == verdicts[key]
    assert "[" in claims["uncertainty"].iloc[0]
    # the book's own tests are a list of their own, which the paper does not claim
    own = table.loc[f"Figure 2b, the book's own tests (ci, {res.trials} trials, Holm over these {ours_n})"]
    assert set(own.index) == {words(c.name) for c in lists[results.OURS]} and set(own["paper"]) == {"not claimed"}
    assert not set(own.index) & set(paper.PAPER_CLAIMS)
