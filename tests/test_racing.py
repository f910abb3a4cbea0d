"""Tests of the racing environment (companion.racing.env; paper Sec. 4)."""

import math

import gymnasium as gym
import matplotlib
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from companion.racing import drivers, env as racing
from companion.book.plotting.racing import draw_track, film  # noqa: E402
from companion.racing.env import ENV_ID, ContextRacingEnv  # noqa: E402
from companion.racing.rollout import discounted, evaluate, rollout  # noqa: E402


def test_registered_and_passes_gymnasium_checker():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == racing.MAX_STEPS == 500
    assert isinstance(env.unwrapped, ContextRacingEnv)
    check_env(env.unwrapped, skip_render_check=True)


def test_spaces_follow_the_paper():
    env = ContextRacingEnv()
    assert env.action_space == gym.spaces.Discrete(5) and len(racing.ACTIONS) == 5
    assert env.observation_space.shape == (10,) == (len(racing.OBSERVATION),)
    obs, _ = env.reset(seed=0)
    assert np.all(obs[2:7] == 0)                      # no last action after reset
    obs, *_ = env.step(3)
    assert obs[2:7].tolist() == [0, 0, 0, 1, 0]       # one-hot of the last action


def test_same_seed_and_actions_give_the_same_trajectory():
    actions = np.random.default_rng(1).integers(5, size=300)

    def run():
        env = gym.make(ENV_ID)
        obs, info = env.reset(seed=42)
        out = [obs]
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            out.append(np.append(obs, [r, info["x"], info["y"], info["context"]]))
            if term or trunc:
                obs, info = env.reset()
        return out

    a, b = run(), run()
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


@pytest.mark.parametrize("u", [0, 1])
def test_forced_context_is_reported(u):
    env = gym.make(ENV_ID)
    for seed in range(20):
        _, info = env.reset(seed=seed, options={"context": u})
        assert info["context"] == u
        _, _, _, _, info = env.step(0)
        assert info["context"] == u


def test_drawn_context_frequency():
    n, p = 4000, racing.P_STRAIGHT
    env = ContextRacingEnv()
    env.reset(seed=7)
    freq = np.mean([env.reset()[1]["context"] == 0 for _ in range(n)])
    sd = math.sqrt(p * (1 - p) / n)               # binomial standard deviation of the mean
    assert abs(freq - p) < 4 * sd, (freq, p, sd)
    for q, u in ((1.0, 0), (0.0, 1)):
        env = ContextRacingEnv(p_straight=q)
        assert {env.reset(seed=s)[1]["context"] for s in range(50)} == {u}


def test_first_observation_does_not_reveal_the_context():
    env = ContextRacingEnv()
    for seed in range(50):
        o0, _ = env.reset(seed=seed, options={"context": 0})
        o1, _ = env.reset(seed=seed, options={"context": 1})
        assert np.array_equal(o0, o1)


def test_sensor_readings_match_the_geometry():
    env = ContextRacingEnv()
    env.reset(seed=0, options={"context": 0})
    obs = env.set_pose(0.0, 20.0, 0.0)            # centre of the straight corridor
    side = (racing.WIDTH / 2) / math.sin(racing.RAY_ANGLE) / racing.RAY_RANGE
    assert obs[7] == pytest.approx(side, abs=1e-6) and obs[9] == pytest.approx(side, abs=1e-6)
    assert obs[8] == 1.0                          # nothing ahead within range
    obs = env.set_pose(0.0, 20.0, math.pi / 2)    # facing the left wall, 5 units away
    assert obs[8] == pytest.approx(racing.WIDTH / 2 / racing.RAY_RANGE, abs=1e-6)


def test_the_rays_read_what_pymunks_segment_query_reads():
    """The sensors call Chipmunk's ray query directly (racing._read_sensors); on poses all
    over both tracks, hits and misses, every reading equals pymunk's public query's."""
    env = ContextRacingEnv()
    rng = np.random.default_rng(0)
    hits = misses = 0
    for u in (0, 1):
        env.reset(seed=0, options={"context": u})
        space = env._space
        for x, y, phi in zip(rng.uniform(-25, 25, 2000), rng.uniform(-10, 160, 2000),
                             rng.uniform(-math.pi, math.pi, 2000)):
            expected = []
            for da in (racing.RAY_ANGLE, 0.0, -racing.RAY_ANGLE):
                end = (x + racing.RAY_RANGE * math.cos(phi + da), y + racing.RAY_RANGE * math.sin(phi + da))
                hit = space.segment_query_first((x, y), end, 0.0, env._filter)
                expected.append(1.0 if hit is None else hit.alpha)
            assert env._read_sensors(x, y, phi) == tuple(expected)
            hits += sum(r < 1.0 for r in expected)
            misses += sum(r == 1.0 for r in expected)
    assert hits > 1000 and misses > 1000   # both branches are compared


def test_speed_limits_and_turn_rate():
    env = ContextRacingEnv()
    obs, _ = env.reset(seed=0, options={"context": 0})
    assert obs[1] == racing.V_MIN                           # starts slow, cannot stand still
    obs, *_ = env.step(2)
    assert obs[1] == racing.V_MIN
    obs, *_ = env.step(1)
    assert obs[1] == racing.V_MIN + racing.DV_UP
    obs, *_ = env.step(2)                                   # braking is slower than speeding up
    assert obs[1] == pytest.approx(racing.V_MIN + racing.DV_UP - racing.DV_DOWN)
    for _ in range(10):
        obs, *_ = env.step(1)
    assert obs[1] == racing.V_MAX
    h0 = obs[0]
    obs, *_ = env.step(3)                                   # clockwise = heading decreases
    assert obs[0] - h0 == pytest.approx(-racing.TURN_GAIN / (1 + racing.V_MAX) ** 2, abs=1e-6)
    assert racing.turn_rate(0.5) > racing.turn_rate(1.0) > racing.turn_rate(2.0)


def test_step_reward_and_finish_line():
    env = ContextRacingEnv()
    env.reset(seed=0, options={"context": 0})
    _, r, term, trunc, info = env.step(0)
    assert (r, term, trunc, info["contact"], info["finished"]) == (racing.R_STEP, False, False, False, False)
    env.set_pose(0.0, racing.STRAIGHT_LENGTH - 0.2, 0.0)
    _, r, term, trunc, info = env.step(0)
    assert (r, term, trunc, info["finished"]) == (racing.R_FINISH, True, False, True)


def test_finish_line_of_the_curved_track():
    env = ContextRacingEnv()
    env.reset(seed=0, options={"context": 1})
    (fx, fy), forward = racing.TRACKS[1].finish.mean(axis=0), racing.TRACKS[1].forward
    heading = math.atan2(forward[1], forward[0]) - math.pi / 2
    env.set_pose(fx - 0.2 * forward[0], fy - 0.2 * forward[1], heading)
    _, r, term, _, info = env.step(0)
    assert (r, term, info["finished"]) == (racing.R_FINISH, True, True)


def test_contact_holds_the_car_and_ends_the_episode_after_max_contacts():
    env = ContextRacingEnv()
    env.reset(seed=0, options={"context": 0})
    env.set_pose(-3.6, 20.0, math.pi / 2, speed=1.0)      # nose to the left wall
    rewards = []
    for k in range(1, racing.MAX_CONTACTS + 1):
        _, r, term, trunc, info = env.step(0)
        rewards.append(r)
        assert info["contact"] and (info["x"], info["y"]) == (-3.6, 20.0)
        assert info["speed"] == 1.0                       # no braking on the wall
        assert term == (k == racing.MAX_CONTACTS) and not trunc
    assert rewards == [racing.R_CONTACT] * racing.MAX_CONTACTS


def test_a_car_in_contact_can_turn_away_in_place():
    env = ContextRacingEnv()
    env.reset(seed=0, options={"context": 0})
    env.set_pose(-3.6, 20.0, math.pi / 2 - 0.3)             # moving would touch the left wall
    _, r, _, _, info = env.step(3)
    assert info["contact"] and r == racing.R_CONTACT
    assert info["heading"] < math.pi / 2 - 0.3               # turned clockwise, in place
    assert (info["x"], info["y"]) == (-3.6, 20.0)


def test_truncation_after_500_steps():
    env = gym.make(ENV_ID)
    env.reset(seed=0, options={"context": 0})
    env.unwrapped.set_pose(3.2, 30.0, 0.0)                  # a slow circle that fits the corridor
    for k in range(1, racing.MAX_STEPS + 1):
        _, r, term, trunc, info = env.step(4)
        assert r == racing.R_STEP and not info["contact"] and not term
        assert trunc == (k == racing.MAX_STEPS)


def test_discounted_return():
    assert discounted([1.0, 1.0, 1.0], gamma=0.5) == 1.75
    assert discounted([], racing.GAMMA) == 0.0
    assert racing.GAMMA == 0.99
    with pytest.raises(ValueError, match="gamma=1.5"):
        discounted([1.0], gamma=1.5)


@pytest.mark.parametrize("u", [2, -1, 0.5, "a", True])
def test_bad_context_is_named(u):
    with pytest.raises(ValueError, match="context="):
        ContextRacingEnv().reset(seed=0, options={"context": u})


@pytest.mark.parametrize("p", [-0.1, 1.5, float("nan"), "0.7", None])
def test_bad_p_straight_is_named(p):
    with pytest.raises(ValueError, match="p_straight="):
        ContextRacingEnv(p_straight=p)


@pytest.mark.parametrize("a", [5, -1, 1.0, 2.5, "1", None])
def test_bad_action_is_named(a):
    env = ContextRacingEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action=.*Discrete\(5\)"):
        env.step(a)


def test_numpy_integer_actions_are_accepted():
    env = ContextRacingEnv()
    env.reset(seed=0)
    env.step(np.int64(1))
    env.step(np.array(2))


def test_rollout_episode_is_consistent():
    env = gym.make(ENV_ID)
    ep = rollout(env, drivers.random_driver(0), seed=3, context=1)
    assert ep.context == 1 and ep.steps == len(ep.rewards) == len(ep.contacts)
    assert ep.observations.shape == (ep.steps + 1, 10) and ep.positions.shape == (ep.steps + 1, 2)
    assert ep.ret == discounted(ep.rewards, racing.GAMMA)
    again = rollout(env, drivers.random_driver(0), seed=3, context=1)
    assert np.array_equal(ep.actions, again.actions) and ep.ret == again.ret


def test_scripted_drivers_reproduce_the_paper_ranking():
    """Sec. 4, Table 2: the straight expert wins on its own data, the curve expert overall."""
    stats = {(name, u): evaluate(d, u, 10, seed=0)
             for name, d in (("straight", drivers.straight_driver), ("curve", drivers.curve_driver))
             for u in (0, 1)}
    assert stats["straight", 0]["finish_rate"] == 1.0 and stats["straight", 1]["finish_rate"] == 0.0
    assert stats["curve", 0]["finish_rate"] == 1.0 and stats["curve", 1]["finish_rate"] == 1.0
    assert stats["straight", 0]["steps"] < stats["curve", 0]["steps"]     # slower on the straight
    own = {"straight": stats["straight", 0]["return"], "curve": stats["curve", 1]["return"]}
    assert own["straight"] > own["curve"]                                  # E[V|mu_0] > E[V|mu_1]
    p = racing.P_STRAIGHT
    do = {n: p * stats[n, 0]["return"] + (1 - p) * stats[n, 1]["return"] for n in own}
    assert do["curve"] > do["straight"]                                    # but do(mu_1) is better
    assert stats["straight", 1]["contacts"] == racing.MAX_CONTACTS         # ends, not pinned for 500


def test_speeding_on_open_road_fails_on_the_curved_track():
    """Braking is slow: a driver cannot slow down in time for a curve it has just seen."""
    sprint = evaluate(drivers.sprint_driver, 1, 10, seed=0)
    careful = evaluate(drivers.curve_driver, 1, 10, seed=0)
    assert sprint["contacts"] > 5 and sprint["return"] < careful["return"] - 0.5


def test_no_render_mode_and_draw_track():
    with pytest.raises(ValueError, match="render_mode='rgb_array'"):
        ContextRacingEnv(render_mode="rgb_array")
    env = ContextRacingEnv()
    fig, ax = plt.subplots()
    ep = rollout(env, drivers.curve_driver, seed=0, context=1)
    draw_track(ax, 1, [ep, ep.positions], pose=env.pose, sensors=env.sensors)
    assert len(ax.lines) > 5
    plt.close(fig)
    with pytest.raises(ValueError, match="context=3"):
        draw_track(ax, 3)


def test_film_draws_the_requested_steps():
    fig, axes = plt.subplots(1, 4)
    steps = film(axes, drivers.curve_driver, seed=0, context=1)
    assert len(steps) == 4 and steps[0] == 0 and all(len(ax.lines) > 5 for ax in axes)
    assert [ax.get_title() for ax in axes] == [f"step {t}" for t in steps]
    plt.close(fig)
