"""Tests of the racing half of chapter 08: companion.studies.racemap (the map over P(U = 0)),
companion.studies.headroom (the references), the drivers that read the track, and their figures."""

import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from companion.racing import basis, drivers, experts, env as racing
from companion import stats
from companion.racing import ceiling
from companion.book.tables import study as study_tables
from companion.studies import headroom, racemap, readout, studymap
from companion.pipeline import profiles
from companion.book.plotting import headroom as fig
from companion.racing.rollout import evaluate
from standins import stand_in_setup

EB, BB = profiles.Config("ci").budget(experts.BUDGETS), profiles.Config("ci").budget(basis.BUDGETS)


# ---------------------------------------------------------------- keys
def test_default_p_keeps_the_default_keys():
    assert racemap.dataset_params(racing.P_STRAIGHT, EB) == experts.dataset_params(EB, racing.ENV_ID)
    assert racemap.basis_params(racing.P_STRAIGHT, EB, BB) == basis.basis_params(EB, BB, racing.ENV_ID)


def test_another_p_makes_new_keys():
    keys = {p: racemap.dataset_params(p, EB) for p in racemap.P_GRID}
    assert len({json.dumps(k, sort_keys=True, default=repr) for k in keys.values()}) == len(racemap.P_GRID)
    assert keys[0.5]["p_straight"] == 0.5
    assert keys[racing.P_STRAIGHT] == experts.dataset_params(EB, racing.ENV_ID)   # the book's default stage
    assert racemap.basis_params(0.5, EB, BB)["dataset"] == keys[0.5]
    assert racemap.basis_params(0.5, EB, BB) != racemap.basis_params(0.6, EB, BB)


def test_environment_factory_is_picklable_and_keyed_by_p():
    import pickle

    make = pickle.loads(pickle.dumps(racemap.RacingAt(0.6)))
    assert make().unwrapped.p_straight == 0.6
    a = stand_in_setup(make_env=racemap.RacingAt(0.6)).params()["make_env"]
    b = stand_in_setup(make_env=racemap.RacingAt(0.8)).params()["make_env"]
    assert a != b and "0.6" in a["name"]  # the repr (no memory address) keys the trial, with its code
    assert "companion.studies.racemap" in a["code"]


def test_bad_map_budget_is_named():
    with pytest.raises(ValueError, match="RaceMapBudget.replay_trials=1"):
        racemap.RaceMapBudget(table_per_context=10, replay_trials=1, online_trials=2)


@pytest.mark.parametrize("p", [0.0, 1.0, -0.1, 1.5, True, "0.5", None])
def test_bad_p_is_named(p):
    with pytest.raises(ValueError, match="p_straight"):
        racemap.check_p(p)


# ---------------------------------------------------------------- replay and the online pipeline
def _pools(rng, values, n=30):
    return np.stack([rng.normal(v, 0.05, size=(2, n)) for v in values])


def test_replay_summary_on_stand_in_arms():
    setup = stand_in_setup(episodes=40, lower=(-1.0, -1.0), upper=(0.1, 0.1))
    out = racemap.replay_summary(setup, _pools(np.random.default_rng(0), [0.0, 0.3]), trials=8)
    assert out["best_arm"] == 1 and out["trials"] == 8
    assert out["share_diff"].shape == (8,) and out["regret_diff"].shape == (8,)
    assert np.allclose(out["share_diff"], out["share"]["causal_ucb"] - out["share"]["ucb"])
    assert np.all((out["share"]["ucb"] >= 0) & (out["share"]["ucb"] <= 1))


def test_online_pipeline_on_stand_ins(empty_cache):
    setup = stand_in_setup(episodes=8, eval_every=4, p_context=(0.5, 0.5))
    out = racemap.online(setup, pool_per_context=3, trials=2, config=profiles.Config("ci"))
    assert out["trials"] == 2 and out["share_diff"].shape == (2,)
    assert set(out["final"]) == set(setup.methods)
    assert len(list(empty_cache.glob("transfer-trial-*"))) == 2   # cached one per trial


# ---------------------------------------------------------------- the JSON
def _cells():
    table = {f: 0 for f in racemap.TABLE_FIELDS} | {
        "k": 2, "greedy_arm": 0, "best_arm": 1, "expert_best_arm": 1, "trap": True, "expert_trap": True, "h": 0.4,
        "empirical_mean": [0.45, 0.3], "true_value": [0.1, 0.2], "p_arm": [0.7, 0.3]}
    return [{"p_context": p, "measure": m, "meaning": m, "estimate": -0.1 * p, "lo": -0.2, "hi": 0.0, "n": 40,
             "episodes": 60, "replay_best_arm": 1, **table} for p in (0.5, 0.7) for m in racemap.MEASURES]


def test_the_racing_map_sets_each_replay_beside_its_table(monkeypatch):
    """racing_map's own assembly, on made-up stages: per P(U = 0) and measure the mean and
    t interval of the replay's paired differences, beside that P(U)'s Table 2 fields."""
    rng = np.random.default_rng(1)
    diffs = {p: {"share_diff": rng.normal(-p, 0.1, 12), "regret_diff": rng.normal(p, 0.1, 12)} for p in (0.5, 0.7)}
    table = {f: 0 for f in racemap.TABLE_FIELDS}
    monkeypatch.setattr(racemap, "expert_values", lambda config: None)
    monkeypatch.setattr(racemap.artifacts, "prebuild", lambda calls, jobs: None)
    monkeypatch.setattr(racemap, "table_at", lambda p, config: {**table, "h": p})
    monkeypatch.setattr(racemap, "replay_at", lambda p, config: {**diffs[p], "trials": 12, "episodes": 60,
                                                                  "best_arm": 1})
    cells = racemap.racing_map(profiles.Config("ci"), p_grid=(0.5, 0.7))
    assert [(c["p_context"], c["measure"]) for c in cells] == [(p, m) for p in (0.5, 0.7) for m in racemap.MEASURES]
    for c in cells:
        key = racemap.MEASURES[c["measure"]][0]
        m, lo, hi = stats.mean_ci(diffs[c["p_context"]][key])
        assert (c["estimate"], c["lo"], c["hi"], c["n"]) == (pytest.approx(m), pytest.approx(lo), pytest.approx(hi), 12)
        assert c["h"] == c["p_context"] and set(racemap.TABLE_FIELDS) <= set(c)
    doc = json.loads(json.dumps(studymap.to_json({"bandit": []}, racing=cells)))
    assert doc["racing"] == json.loads(json.dumps(cells)) and doc["bandit"] == []


# ---------------------------------------------------------------- drivers
@pytest.mark.parametrize("u", [0, 1])
def test_memory_driver_finishes_both_tracks(u):
    r = evaluate(drivers.memory_driver(v_start=1.0, d_switch=16.0), u, 4, seed=500)
    assert r["finish_rate"] == 1.0


def test_memory_beats_memoryless():
    memory = ceiling.driver_returns(lambda: drivers.memory_driver(v_start=1.0, d_switch=16.0), 6, 500)
    memoryless = ceiling.driver_returns(lambda: drivers.wall_follower(1.0, 0.08), 6, 500)
    assert ceiling.P @ memory.mean(axis=1) > ceiling.P @ memoryless.mean(axis=1) + 0.05
    assert memory[0].mean() > memoryless[0].mean() + 0.1   # it sprints on the straight track


def test_the_speed_clock_is_memoryless_and_sprints_the_straight_track():
    """The speed clock decides from the current observation alone (a pure function: the
    same observation, in any order and from any instance, gives the same action), and
    with that it sprints on the straight track where the wall follower cannot."""
    from companion.racing import memoryless
    from companion.racing.rollout import rollout

    ep = rollout(racing.make(), memoryless.speed_clock(), 11, context=0)
    obs = ep.observations[:-1]
    fresh = memoryless.speed_clock()
    assert [fresh(o) for o in obs[::-1]][::-1] == list(ep.actions)
    assert ep.finished and ep.observations[:, 1].max() == racing.V_MAX   # it reached full speed
    clock = ceiling.driver_returns(lambda: memoryless.speed_clock(), 6, 500)
    wall = ceiling.driver_returns(lambda: drivers.wall_follower(1.0, 0.12), 6, 500)
    assert clock[0].mean() > wall[0].mean() + 0.1 and ceiling.P @ clock.mean(axis=1) > ceiling.P @ wall.mean(axis=1)
    with pytest.raises(ValueError, match="dwell=5"):
        memoryless.speed_clock(dwell=5)
    with pytest.raises(ValueError, match="v_trigger=1.2"):
        memoryless.speed_clock(v_trigger=1.2)


def test_the_reference_line_stays_inside_the_learners_class():
    """A driver with memory is context-unaware but outside Problem 1's class: never the line."""
    refs = {"oracle (PPO, chapter 07)": {"value": 0.26}, "driver, speed clock": {"value": 0.33},
            ceiling.WITH_MEMORY: {"value": 0.37}, "expert, sees U": {"value": 0.41}}
    assert ceiling.reference_line(refs) == ("driver, speed clock", 0.33)
    tuned = {"wall follower": {"tuning_value": 0.2}, "speed clock": {"tuning_value": 0.3}, "memory": {"tuning_value": 0.9}}
    assert ceiling.best_memoryless(tuned) == "speed clock"
    with pytest.raises(ValueError, match="memoryless"):
        ceiling.reference_line({ceiling.WITH_MEMORY: {"value": 0.37}})


def test_memory_resets_at_each_episode():
    d, env = drivers.memory_driver(v_start=1.0, d_switch=16.0), racing.make()
    first = evaluate(d, 0, 2, seed=7, env=env)        # one instance, two episodes in a row
    again = evaluate(drivers.memory_driver(v_start=1.0, d_switch=16.0), 0, 2, seed=7, env=env)
    assert first == again


def test_bad_driver_settings_are_named():
    with pytest.raises(ValueError, match="d_switch"):
        drivers.MemoryDriver(d_switch=0)
    with pytest.raises(ValueError, match="v_start"):
        drivers.MemoryDriver(v_start=3.0)
    with pytest.raises(ValueError, match="driver='fast'"):
        ceiling.make_driver("fast", {})
    with pytest.raises(ValueError, match="which="):
        ceiling.ppo_reference("bogus", profiles.Config("ci"))
    with pytest.raises(ValueError, match="n_per_context"):
        ceiling.driver_returns(drivers.curve_driver, 0, 0)


# ---------------------------------------------------------------- headroom arithmetic
def test_mixed_value_and_interval():
    r = np.array([[1.0, 3.0, 2.0, 2.0], [0.0, 0.0, 0.0, 0.0]])
    m = stats.stratified_mean(r, (0.5, 0.5))
    assert m["value"] == pytest.approx(1.0) and m["lo"] < 1.0 < m["hi"] and m["n"] == 4
    with pytest.raises(ValueError, match="shape"):
        stats.stratified_mean(np.zeros((3, 4)), (0.5, 0.5))


def test_reference_line_gap_and_steps():
    refs = {"a": {"value": 0.2}, "b": {"value": 0.35}, "h, eq. (4)": {"value": 0.42},
            "expert, sees U": {"value": 0.45}}
    assert ceiling.reference_line(refs) == ("b", 0.35)
    assert np.allclose(headroom.gap_closed([0.2, 0.275], 0.2, 0.35), [0.0, 0.5])
    with pytest.raises(ValueError, match="above the best basis"):
        headroom.gap_closed([0.1], 0.3, 0.2)
    assert headroom.steps_to([(0, 0.1), (10, 0.2), (20, 0.3)], 0.25) == 20
    assert headroom.steps_to([(0, 0.1)], 0.25) == math.inf
    with pytest.raises(ValueError, match="HeadroomBudget.ppo_steps"):
        ceiling.HeadroomBudget(1, 1, 0, 1)


# ---------------------------------------------------------------- figures
def test_figures_draw_and_name_bad_input():
    f = fig.racing_map_figure(_cells())
    assert len(f.axes) == 3
    plt.close(f)
    _, ax = plt.subplots()
    fig.plot_references(ax, {"a": {"value": 0.2, "lo": 0.1, "hi": 0.3}, "h": {"value": 0.4, "lo": math.nan,
                                                                          "hi": math.nan}}, 0.15, "a")
    fig.plot_ppo_curves(ax, {"ppo": [(0, 0.1), (100, 0.2)]}, {"halfway": 0.25})
    plt.close("all")
    with pytest.raises(ValueError, match="empty"):
        fig.racing_map_figure([])
    with pytest.raises(ValueError, match="lack the field"):
        fig.plot_racing_table(plt.gca(), [{"p_context": 0.5}])
    with pytest.raises(ValueError, match="measure='nope'"):
        fig.plot_racing_gain(plt.gca(), _cells(), "nope")
    with pytest.raises(ValueError, match="rows \\(steps, value\\)"):
        fig.plot_ppo_curves(plt.gca(), {"x": [1, 2, 3]})
    plt.close("all")


def _long():
    return {"curves": {"line 6": np.array([[0.2, 0.21, 0.19], [0.18, 0.2, 0.22]]),
                       "best": np.array([[0.2, 0.28, 0.33], [0.22, 0.3, 0.36]])},
            "eval_at": np.array([100, 200, 300]), "start": 0.2, "line": 0.34, "line_name": "driver, speed clock",
            "halfway": 0.27, "chosen": "line 6"}


def test_the_long_curves_read_and_drawn():
    """Line 6 run longer: what the chapter reads off the curves, and their figure (every
    run thin, each scheme's mean bold, the three levels)."""
    rows = readout.long_rows(_long())
    assert rows["line 6"]["halfway_at"] == math.inf and rows["line 6"]["budget"] == 300
    assert rows["best"]["halfway_at"] == 200 and np.isclose(rows["best"]["closed"], (0.345 - 0.2) / 0.14)
    assert rows["best"]["peak"] == (pytest.approx(0.345), 300.0) and rows["best"]["runs"] == 2
    from companion.studies import search

    said = study_tables.long_sentences(_long(), rows, 100, {"line 6": search.SCHEMES["sb3-rollouts"],
                                                          "best": search.SCHEMES["ppo-replay+anchor"]})
    assert "*line 6* does not reach it within 300 episodes" in said["reach"]
    assert "*best* reaches it at episode 200, 2.0 times" in said["reach"]
    assert "the scheme decides" in said["why"] and "a pull of 0.1 towards the clone" in said["why"]
    frame = study_tables.long_frame(rows)
    assert frame.loc["line 6", "episodes to halfway"] == "not within 300"
    assert frame.loc["best", "episodes to halfway"] == "200"
    _, ax = plt.subplots()
    fig.plot_long_curves(ax, _long())
    means = [ln for ln in ax.lines if "mean of 2 runs" in ln.get_label()]
    assert len(means) == 2 and np.allclose(means[1].get_ydata(), [0.21, 0.29, 0.345])
    assert len(ax.lines) == 2 * 3 + 3   # two runs and a mean per scheme, three levels
    plt.close("all")
    with pytest.raises(ValueError, match="no curves"):
        fig.plot_long_curves(plt.gca(), {"curves": {}})
    with pytest.raises(ValueError, match="above the start"):
        readout.long_rows({**_long(), "line": 0.1})


# ---------------------------------------------------------------- chapter 08's readout
def _one(trap, estimates, lo, hi, greedy=0, best=1):
    ps = (0.5, 0.6, 0.7, 0.8, 0.9)
    return pd.DataFrame({"trap": trap, "estimate": estimates, "lo": lo, "hi": hi,
                         "greedy_arm": greedy, "best_arm": best}, index=pd.Index(ps, name="p_context"))


def test_the_trap_crossing_is_where_the_two_clones_lines_meet():
    # clone 0 (the data's favourite): 0.5 on the straight track, -1.1 on the curved; clone 1:
    # 0.1 on both. 0.5 p - 1.1 (1 - p) meets 0.1 at p* = 0.75: below it the trap holds
    by_u = np.array([[0.5, -1.1], [0.1, 0.1]])
    out = readout.trap_crossing(_one([True, True, True, False, False], 0, 0, 0), by_u)
    assert out["p_star"] == pytest.approx(0.75)
    assert out["trap_ps"] == [0.5, 0.6, 0.7] and out["no_trap_ps"] == [0.8, 0.9]
    assert out["far_ok"] and out["near_ok"]
    near = readout.trap_crossing(_one([True, True, True, True, False], 0, 0, 0), by_u)   # 0.8: near p*
    assert near["far_ok"] and not near["near_ok"]
    far = readout.trap_crossing(_one([False, True, True, False, False], 0, 0, 0), by_u)  # 0.5: far from it
    assert not far["far_ok"]


def test_clear_effects_read_the_intervals():
    one = _one([True, True, True, False, False], [-0.2, -0.1, 0.0, 0.1, 0.05],
               [-0.3, -0.2, -0.1, 0.02, -0.01], [-0.1, 0.01, 0.1, 0.2, 0.1])
    out = readout.clear_effects(one)
    assert out["gain_ps"] == [0.5] and out["loss_ps"] == [0.8] and out["gains_at_trap"]
    assert not readout.clear_effects(one.assign(trap=False))["gains_at_trap"]


def test_online_runs_beside_the_frozen_replay():
    one = _one([True] * 5, [-0.1] * 5, [-0.2] * 5, [0.0] * 5)
    online = {0.5: {"share_diff": np.array([-0.1, -0.2, -0.15]), "trials": 3},
              0.9: {"share_diff": np.array([0.3, 0.4, 0.35]), "trials": 3}}
    both = readout.online_vs_frozen(online, one)
    assert both.loc[0.5, "same sign"] and not both.loc[0.9, "same sign"]
    assert both.loc[0.5, "contains"] and not both.loc[0.9, "contains"]
    assert both.loc[0.5, "online"][0] == pytest.approx(-0.15) and both.loc[0.9, "trials"] == 3
    shown = study_tables.online_frame(both)
    assert shown.loc[0.5, "same sign"] == "yes" and shown.loc[0.9, "same sign"] == "no"


def test_the_fastest_curve_to_halfway():
    curves = {"slow": [(0, 0.0), (100, 0.2), (200, 0.6)], "fast": [(0, 0.0), (50, 0.6)], "never": [(0, 0.0), (400, 0.1)]}
    half = readout.halfways(curves, best_basis=0.0, line=1.0, mean_length=10.0)
    assert readout.fastest(half) == ("fast", half["fast"]) and half["fast"]["steps"] == 50
    name, rec = readout.fastest({"never": half["never"]})
    assert name == "never" and not rec["reached"] and rec["budget"] == 400
    # a run that continues a trained policy starts above the level: it took nothing to get
    # there, so it is not the fastest, and the table says where it starts
    half = readout.halfways(curves | {"continued": [(30, 0.7), (90, 0.8)]}, 0.0, 1.0, 10.0)
    assert half["continued"]["at_start"] and not half["fast"]["at_start"]
    assert readout.fastest(half)[0] == "fast"
    shown = study_tables.halfway_frame(half)
    assert shown.loc["continued", "PPO steps to reach it"] == "above it from its start (30)"
    assert shown.loc["continued", "episodes to reach it"] == "-"
    m, lo, hi = readout.gap_closed(np.array([0.4, 0.5, 0.6]), 0.0, 1.0)
    assert m == pytest.approx(0.5) and lo < 0.5 < hi
