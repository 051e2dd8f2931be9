"""The Gymnasium environment: API check, seeding, and the documented reward and termination."""

import importlib
import sys
import warnings
from dataclasses import replace

import numpy as np
import pytest

from groupnav.errors import GroupnavError
from groupnav.sim.scenario import GroupSpec, RobotSpec, Scenario, load_scenario

gym = pytest.importorskip("gymnasium", reason="needs the gym extra: pip install 'groupnav[gym]'")
gym_env = importlib.import_module("groupnav.integrations.gym_env")


def short(seconds=3.0):
    return replace(load_scenario("paper-2groups"), duration=seconds)


def test_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(gym_env.ENV_ID, scenario=short())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # the one remark: the action space is (v, ω) in physical units, not [-1, 1]
    assert [str(w.message) for w in caught if "symmetric and normalized" not in str(w.message)] == []


def test_make_by_module_path_and_scenario_name():
    env = gym.make("groupnav.integrations.gym_env:groupnav/CrowdNav-v0", scenario="paper-2groups", max_tracks=5)
    obs, info = env.reset(seed=0)
    assert obs["tracks"].shape == (5, 4) and obs["robot"].shape == (7,) and info["seed"] == 0
    assert obs["robot"][5] == pytest.approx(18.0)  # the goal 18 m straight ahead of the robot


def run(env, seed, steps=25):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(1)
    seen, rewards = [obs], []
    for _ in range(steps):
        action = rng.uniform(env.action_space.low, env.action_space.high)
        obs, reward, terminated, truncated, _ = env.step(action)
        seen.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return seen, rewards


def test_reset_seed_reproduces_the_episode():
    a, b = gym_env.CrowdNavEnv(short()), gym_env.CrowdNavEnv(short())
    (obs_a, rew_a), (obs_b, rew_b) = run(a, 7), run(b, 7)
    assert rew_a == rew_b and len(obs_a) == len(obs_b)
    for x, y in zip(obs_a, obs_b):
        assert all(np.array_equal(x[k], y[k]) for k in x)
    assert obs_a[-1]["tracks_mask"].sum() > 0  # perception saw people
    obs_c, _ = run(a, 8)
    assert not np.array_equal(obs_a[-1]["tracks"], obs_c[-1]["tracks"])


def open_area(**robot):
    return Scenario("open", (12.0, 6.0), RobotSpec((1.0, 3.0), (6.0, 3.0), **robot), duration=8.0)


def test_reward_on_reaching_the_goal():
    env = gym_env.CrowdNavEnv(open_area())
    env.reset(seed=0)
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], np.float32))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    left = float(np.linalg.norm(env.world.robot.position - env.world.robot_goal))
    assert terminated and info["success"] and left < 0.3
    assert total == pytest.approx((5.0 - left) * 1.0 + 1.0)  # progress 1 per metre, success +1


def test_collision_ends_the_episode_with_its_penalty():
    walker = GroupSpec(size=1, start=(4.0, 3.0), goal=(0.5, 3.0))
    scenario = replace(open_area(visible=False), individuals=(walker,))  # the walker does not avoid the robot
    env = gym_env.CrowdNavEnv(scenario)
    env.reset(seed=0)
    while True:
        _, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        if terminated or truncated:
            break
    assert terminated and info["collision"] and not info["success"]
    # standing still: no progress; the penalty and the discomfort of a gap just below 0
    assert reward == pytest.approx(-0.25 - 0.5 * (0.2 - info["min_gap"]) * 0.1)
    stay = gym_env.CrowdNavEnv(scenario, reward=gym_env.RewardConfig(end_on_collision=False))
    stay.reset(seed=0)
    for _ in range(int(8.0 / 0.1) - 1):
        *_, terminated, truncated, _ = stay.step(np.zeros(2, np.float32))
        assert not terminated and not truncated
    *_, terminated, truncated, _ = stay.step(np.zeros(2, np.float32))
    assert truncated and not terminated  # the scenario's duration


def test_missing_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "groupnav.integrations.gym_env")
    with pytest.raises(GroupnavError, match=r"pip install 'groupnav\[gym\]'"):
        importlib.import_module("groupnav.integrations.gym_env")


def test_a_negative_discomfort_distance_is_refused():
    with pytest.raises(GroupnavError, match="reward.discomfort_distance must be >= 0"):
        gym_env.RewardConfig(discomfort_distance=-0.2)
    assert gym_env.RewardConfig(progress=-1.0, success=-1.0).progress == -1.0  # weights take either sign


def test_a_render_mode_it_cannot_serve_is_refused_up_front():
    from groupnav.errors import GroupnavError
    from groupnav.integrations.gym_env import CrowdNavEnv

    with pytest.raises(GroupnavError, match="render_mode 'human': this environment renders nothing"):
        CrowdNavEnv("paper-2groups", render_mode="human")


def test_the_observation_carries_the_tracked_groups():
    from groupnav.integrations.gym_env import CrowdNavEnv

    env = CrowdNavEnv("paper-2groups")
    obs, _ = env.reset(seed=0)
    for _ in range(30):  # 3 s: tracks confirmed, 8-sample histories filled
        obs, *_ = env.step(np.array([0.5, 0.0], np.float32))
    assert obs in env.observation_space
    group, mask = obs["tracks_group"], obs["tracks_mask"]
    assert (group[mask == 0] == -1).all()
    labels, counts = np.unique(group[group >= 0], return_counts=True)
    assert len(labels) >= 1 and (counts >= 2).all()  # groups of two or more among the tracks
