"""Tests of companion.studies.study (the bandit map) and its figures."""

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from companion.cli import commands as cli
from companion.pipeline import profiles
from companion.studies import intersect, study, studymap
from companion.bounds import intersect_bounds
from companion.studies.study import Cell, StudyBudget, simulate_bandits
from companion.ucb import CausalUCB, cap_binds_until

TINY = StudyBudget(seeds=6, horizon=300, records=200, n_records=(20, 200), boot=100)


class ReplayTies:
    """Stands in for CausalUCB's generator: a tie among n arms in round t -> floor(u_t n)."""

    def __init__(self, u):
        self.u, self.t = u, 0

    def integers(self, n):
        return int(np.floor(self.u[self.t] * n))


def reference_arms(model, lower, upper, seed, horizon, scale, tie, u):
    bandit = CausalUCB(model.n_arms, lower, upper, seed=seed, scale=scale, tie=tie)
    bandit._rng = ReplayTies(u)
    table = model.sample_rounds(horizon, np.random.default_rng(seed), study.NOISE)
    arms = []
    for t in range(horizon):
        bandit._rng.t = t
        k = bandit.select()
        bandit.update(k, table[t][k])
        arms.append(k)
    return np.array(arms)


@pytest.mark.parametrize("tie", ["mean", "index", "random"])
@pytest.mark.parametrize("bound", ["eq3", "eq4", None])
@pytest.mark.parametrize("cell", [Cell(scale=36.0), Cell(p_context=0.2, scale=9.0, order="best=0"),
                                  Cell(p_context=0.7, accuracy=0.6, scale=144.0)])
def test_simulate_bandits_matches_causal_ucb_exactly(tie, bound, cell):
    model, seeds, T = cell.model(), [0, 3, 11], 800
    values = study.episodes(model, T, seeds)
    lower, upper = study.data_bounds(model, 50, seeds, bound) if bound else (None, None)
    u = study.tie_uniforms(T, seeds)
    out = simulate_bandits(values, lower, upper, scale=cell.scale, tie=tie, tie_draws=u)
    for j, s in enumerate(seeds):
        ref = reference_arms(model, None if bound is None else lower[j],
                             None if bound is None else upper[j], s, T, cell.scale, tie, u[j])
        assert np.array_equal(ref, out["arms"][j])


@pytest.mark.parametrize("explore", ["log", "inverse"])
@pytest.mark.parametrize("mean_rule", ["running", "paper"])
def test_simulate_bandits_matches_causal_ucb_with_other_f_and_line7(explore, mean_rule):
    """The errata chapter's readings of Algorithm 1 (f(i) = 1/i, line 7 as printed) run
    through batch.simulate_bandits: the same arms and final means as CausalUCB, and errata's
    regret curves are bandit.simulate_regret's."""
    from companion.studies import errata
    from companion.bandit.model import simulate_regret
    from companion.ucb import inverse_explore, log_explore

    f = {"log": log_explore, "inverse": inverse_explore}[explore]
    model, seeds, T = Cell(p_context=0.3, scale=36.0).model(), [0, 5], 600
    kw = dict(scale=36.0, explore=f, mean_rule=mean_rule)
    out = simulate_bandits(study.episodes(model, T, seeds), **kw)
    for j, s in enumerate(seeds):
        bandit = CausalUCB(model.n_arms, seed=s, **kw)
        table = model.sample_rounds(T, np.random.default_rng(s), study.NOISE)
        arms = []
        for t in range(T):
            k = bandit.select()
            bandit.update(k, table[t][k])
            arms.append(k)
        assert np.array_equal(out["arms"][j], arms)
        assert np.array_equal(out["means"][j], bandit.means)
    ref = simulate_regret(model, lambda s: CausalUCB(model.n_arms, seed=s, **kw), T, seeds, study.NOISE)
    assert np.array_equal(errata.final_regret(model, T, seeds, study.NOISE, **kw), ref)
    # with eq. (4)'s common cap the tie rule decides: it must reach the simulation
    lo, hi = (b[0] for b in study.data_bounds(model, 50, [0], "eq4"))
    capped = dict(kw, lower=lo, upper=hi, tie="index")
    by_index = simulate_regret(model, lambda s: CausalUCB(model.n_arms, seed=s, **capped), T, seeds, study.NOISE)
    assert np.array_equal(errata.final_regret(model, T, seeds, study.NOISE, **capped), by_index)
    assert not np.array_equal(by_index, errata.final_regret(model, T, seeds, study.NOISE, **dict(capped, tie="mean")))


def test_simulate_bandits_rejects_bad_explore_and_mean_rule():
    values = np.zeros((1, 5, 2))
    with pytest.raises(ValueError, match=r"explore\(3\)=-1"):
        simulate_bandits(values, explore=lambda i: -1.0 if i == 3 else 1.0)
    with pytest.raises(ValueError, match="mean_rule='typo'"):
        simulate_bandits(values, mean_rule="typo")


def test_simulate_bandits_prunes_like_line1():
    model = Cell().model()
    values = study.episodes(model, 50, [0, 1])
    out = simulate_bandits(values, [6.4, 6.45], [6.42, 6.9], scale=1.0)  # h_0 < l_1: arm 0 removed
    assert out["active"].tolist() == [[False, True]] * 2 and np.all(out["arms"] == 1)


def test_binds_until_matches_cap_binds_until():
    hs = [6.3, 6.5, 6.6, 6.85, 7.0, 11.0]
    for scale in (1.0, 9.0, 144.0):
        got = study.binds_until(hs, 6.5, scale, 10**5)
        assert got.tolist() == [cap_binds_until(h, 6.5, scale, 10**5) for h in hs]


def test_prune_threshold_matches_simulated_pruning():
    model = Cell().model()
    q = intersect.prune_threshold(model)
    assert q == pytest.approx(12 / 12.5)
    lo_hi = [model.causal_bounds(0.0, 12.0, expert_optimal=True)]
    for arm, share in ((1, q + 0.01), (0, q + 0.01)):
        lo_hi.append(intersect.cautious_driver(model, arm, share).causal_bounds(0.0, 12.0, False))
    lower, upper = intersect_bounds(*lo_hi)
    assert upper[0] < lower[1]


@pytest.mark.parametrize("kwargs, word", [
    ({"p_context": 1.2}, "p_context=1.2"), ({"accuracy": -0.1}, "accuracy=-0.1"),
    ({"n_records": 0}, "n_records=0"), ({"scale": 0.0}, "scale=0.0"), ({"tie": "coin"}, "tie='coin'"),
    ({"bound": "eq2"}, "bound='eq2'"), ({"gap": 0.0}, "gap=0.0"), ({"order": "up"}, "order='up'")])
def test_bad_cell_raises_naming_the_value(kwargs, word):
    with pytest.raises(ValueError, match=word.replace("(", r"\(")):
        Cell(**kwargs).check()


def test_bad_simulator_input_raises():
    with pytest.raises(ValueError, match="tie='x'"):
        simulate_bandits(np.zeros((1, 5, 2)), tie="x")
    with pytest.raises(ValueError, match="scale=-1"):
        simulate_bandits(np.zeros((1, 5, 2)), scale=-1.0)
    with pytest.raises(ValueError, match="tie_draws"):
        simulate_bandits(np.zeros((1, 5, 2)), tie="random")
    with pytest.raises(ValueError, match="shape"):
        simulate_bandits(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="share=1.5"):
        intersect.cautious_driver(Cell().model(), 0, 1.5)


def test_ratio_interval_contains_estimate():
    rng = np.random.default_rng(0)
    a, b = rng.exponential(1.0, 200), rng.exponential(2.0, 200)
    est, lo, hi = study.ratio_interval(a, b, boot=500)
    assert lo < est < hi and lo < 0.5 < hi
    with pytest.raises(ValueError, match="mean"):
        study.ratio_interval(a, 0 * b, boot=10)


@pytest.fixture(scope="module")
def tiny_map(monkeypatch_module):
    monkeypatch_module.setitem(study.BUDGETS, "ci", TINY)
    return studymap.bandit_map(profiles.Config("ci"))


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


FACTORS = ("p_context", "accuracy", "n_records", "scale", "tie", "bound", "gap", "order")


def test_json_schema(tiny_map, tmp_path, monkeypatch):
    monkeypatch.setitem(study.BUDGETS, "ci", TINY)
    path = tmp_path / "study.json"
    assert cli.main(["study", "--bandit-only", "--profile", "ci", "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    assert set(doc) == {"bandit", "racing"} and doc["racing"] == []
    assert len(doc["bandit"]) == len(tiny_map["bandit"]) + len(tiny_map["intersected"])
    for row in doc["bandit"]:
        assert set(FACTORS) | {"estimate", "lo", "hi", "n", "panel"} <= set(row)
        assert row["lo"] <= row["estimate"] <= row["hi"] and row["n"] == TINY.seeds
        assert row["bound"] in study.BOUNDS and row["tie"] in ("mean", "random", "index")
    panels = {r["panel"] for r in doc["bandit"]}
    assert set(study.PANELS) <= panels and "intersected" in panels


def test_tie_rules_rows(monkeypatch):
    out = study.tie_rules(TINY)
    assert set(out) == {"mean", "random", "index", "plain UCB"}
    assert out["mean"]["regret_ucb"] == out["plain UCB"]["regret_ucb"]


def test_tie_scale_rows_are_read_from_the_map_and_equal_the_computed_ones(tiny_map, monkeypatch):
    scales = (144.0, study.RACING_SCALE, 1.0)
    computed = study.grid_tie_scale(TINY, orders=study.ORDERS, scales=scales)
    with monkeypatch.context() as mp:   # the map holds them: nothing may be run again
        mp.setattr(studymap, "grid_tie_scale", lambda *a, **k: pytest.fail("rows recomputed"))
        from_map = studymap.tie_scale_rows(profiles.Config("ci"), TINY, scales)
        ties = studymap.tie_rules(profiles.Config("ci"), TINY, 144.0)
    assert from_map == computed
    grid_only = ("panel", "cap_matters")   # what a grid adds to run_cell's row
    assert {t: {k: v for k, v in ties[t].items() if k not in grid_only} for t in study.TIE_RULES} == \
        {t: r for t, r in study.tie_rules(TINY).items() if t != "plain UCB"}
    assert ties["plain UCB"] == study.tie_rules(TINY)["plain UCB"]
    # another budget is not the map's: computed
    other = StudyBudget(seeds=3, horizon=50, records=100, n_records=(20,), boot=20)
    assert studymap.tie_scale_rows(profiles.Config("ci"), other, (1.0,), orders=("best=1",)) == \
        study.grid_tie_scale(other, scales=(1.0,))


def test_map_figure_smoke(tiny_map):
    from companion.book.plotting.study import map_figure

    fig = map_figure(tiny_map["bandit"], study.PANELS)
    assert len(fig.axes) == 2 * len(study.PANELS)  # each panel with its colour bar
    plt.close(fig)
    with pytest.raises(ValueError, match="panel 'nope'"):
        map_figure(tiny_map["bandit"], {"nope": ("tie", "scale")})


def test_map_panel_rejects_unknown_factor(tiny_map):
    from companion.book.plotting.study import plot_map_panel

    fig, ax = plt.subplots()
    with pytest.raises(ValueError, match="factor 'colour'"):
        plot_map_panel(ax, tiny_map["bandit"], "colour", "scale")
    plt.close(fig)


def test_intersected_figure_smoke(tiny_map):
    from companion.book.plotting.study import plot_intersected

    fig, ax = plt.subplots()
    plot_intersected(ax, tiny_map["intersected"])
    assert ax.get_yscale() == "log"
    plt.close(fig)


def test_tie_scale_grid_in_two_processes_gives_the_same_rows():
    B = StudyBudget(seeds=4, horizon=60, records=200, n_records=(20,), boot=50)
    one = study.grid_tie_scale(B, orders=study.ORDERS, scales=(1.0, 144.0))
    two = study.grid_tie_scale(B, orders=study.ORDERS, scales=(1.0, 144.0), jobs=2)
    assert one == two and len(one) == 2 * 3 * 2
