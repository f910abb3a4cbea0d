"""Chapter 05's tables (:mod:`companion.book.tables.experts`): the experts' PPO runs and
their settings."""

from types import SimpleNamespace

from companion.book.tables import experts as expert_tables


def _run(seed, finish_rate, mean_return, reference):
    return {"seed": seed, "finish_rate": finish_rate, "mean_return": mean_return, "reference": reference,
            "threshold": 0.9, "margin": 0.2, "mean_steps": 150.0, "greedy_mean_return": mean_return + 0.1,
            "greedy_mean_steps": 140.0}


def test_every_run_with_the_chosen_one_marked():
    bundle = SimpleNamespace(runs={0: [_run(3, 0.5, 0.1, None), _run(4, 1.0, 0.4, 0.5)],
                                   1: [_run(3, 0.95, -0.2, None)]}, chosen={0: 1, 1: 0})
    frame = expert_tables.runs_frame(bundle)
    assert frame.index.names == ["expert", "seed"]
    first, second = frame.loc[("U=0 (straight)", 3)], frame.loc[("U=0 (straight)", 4)]
    assert (first["chosen"], first["accepted"], first["track's reference"]) == ("", "no", "")
    # 0.4 is within the margin 0.2 of the reference 0.5: accepted
    assert (second["chosen"], second["accepted"], second["track's reference"]) == ("yes", "yes", 0.5)
    assert frame.loc[("U=1 (curved)", 3), "accepted"] == "yes"


def test_the_ppo_settings_by_what_they_mean():
    budget = SimpleNamespace(timesteps=(100_000, 300_000), max_runs=(2, 4), seed=7, min_finish_rate=0.9,
                             margin=0.25)
    frame = expert_tables.ppo_settings_frame(
        {"n_steps": 2048, "learning_rate": 3e-4, "vf_coef": 0.5},
        {"net_arch": {"pi": [64, 64], "vf": [128]}, "activation_fn": "tanh"}, 0.99, 8, budget)
    v = frame["value"]
    assert frame.index.name is None and list(frame.columns) == ["value"]
    assert v["steps per environment per rollout (n_steps)"] == "2,048"
    assert v["Adam step size (learning_rate)"] == "0.0003"
    assert v["vf_coef (vf_coef)"] == "0.5"   # an argument without a label keeps its name
    assert v["discount γ"] == "0.99" and v["environments per rollout"] == "8"
    assert v["network (net_arch)"] == "actor: 64 x 64; critic: 128"
    assert v["network (activation_fn)"] == "tanh"
    assert v["PPO steps per run, straight / curved"] == "100,000 / 300,000"
    assert v["most PPO runs per expert, straight / curved"] == "2 / 4"
    assert v["PPO seed of run j"] == "7 + j"
    assert v["acceptance: finish rate on its own track at least"] == "90%"
    assert v["acceptance: mean return at most this far below the track's reference"] == "0.25"
