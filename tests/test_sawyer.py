"""Sawyer tasks: mocap control, boxes, the puck, solvability, rewards, seeding, rendering.

Tolerances are what the physics gives, measured on metaworld's model: the hand trails its mocap
target through a soft weld, so one step from rest lands within 3.1 mm of 0.02 * a, and eight
idle steps later within 0.05 mm; under saturated random actions the hand overshoots its box by
at most 2.6 mm and dips at most 5.6 mm below the push height.
"""

import itertools
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import says

from gcrl_bench import envs
from gcrl_bench.envs.sawyer import SUCCESS_DISTANCE

REACH, PUSH = "SawyerReachXYZ", "SawyerPushAndReachEasy"
FINGERS = np.array([0.0, 0.005])  # centre of the closed fingers' footprint, from the hand, in x, y


@pytest.fixture(scope="module")
def reach():
    env = envs.make(REACH)
    yield env
    env.close()


@pytest.fixture(scope="module")
def push():
    env = envs.make(PUSH)
    yield env
    env.close()


def _idle(env, steps):
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(env.action_space.shape))
    return obs


def _toward(target, position):
    return np.clip((target - position) / 0.02, -1.0, 1.0)


def _around(hand, puck, target):
    """A waypoint toward `target` that passes beside the puck rather than through it."""
    rel, to_target = hand - puck, target - hand
    if np.linalg.norm(rel) > 0.075 or to_target @ rel >= 0:
        return target  # far from the puck, or moving away from it
    side = rel - (rel @ to_target) / (to_target @ to_target + 1e-12) * to_target
    if np.linalg.norm(side) < 1e-3:
        side = np.array([-to_target[1], to_target[0]])
    heading = to_target / (np.linalg.norm(to_target) + 1e-12)
    return puck + 0.07 * side / np.linalg.norm(side) + 0.02 * heading


def push_then_reach(obs):
    """Scripted: get behind the puck, push it along the line to its goal, then reach the hand's."""
    hand = obs["observation"][:2] + FINGERS
    puck, puck_goal = obs["observation"][3:], obs["desired_goal"][3:]
    to_goal = puck_goal - puck
    if np.linalg.norm(to_goal) < 0.015:
        return _toward(_around(hand, puck, obs["desired_goal"][:2] + FINGERS), hand)
    heading = to_goal / np.linalg.norm(to_goal)
    rel = hand - puck
    across = rel - (rel @ heading) * heading
    if rel @ heading < -0.03 and np.linalg.norm(across) < 0.01:
        return _toward(puck - across + 0.02 * heading, hand)  # lined up behind it: push through
    return _toward(_around(hand, puck, puck - 0.05 * heading), hand)


# -- control -----------------------------------------------------------------------------------
def test_an_action_moves_the_end_effector_by_0_02_per_unit(reach, push):
    rng = np.random.default_rng(0)
    for env in (reach, push):
        for seed in range(10):
            obs, _ = env.reset(seed=seed)
            if env is push:  # it starts on the box's y edge: step inside, then come to rest
                for _ in range(5):
                    obs, *_ = env.step(np.array([0.0, 1.0]))
                obs = _idle(env, 8)
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            expected = np.zeros(3)
            expected[: action.size] = 0.02 * action
            start = obs["observation"][:3].copy()
            obs, *_ = env.step(action)
            np.testing.assert_allclose(obs["observation"][:3] - start, expected, atol=3.5e-3)
            obs = _idle(env, 8)
            np.testing.assert_allclose(obs["observation"][:3] - start, expected, atol=2e-4)


def test_actions_are_clipped_to_unit_size(reach):
    obs, _ = reach.reset(seed=0)
    start = obs["observation"].copy()
    for _ in range(4):
        obs, *_ = reach.step(np.array([5.0, 0.0, 0.0], dtype=np.float32))
    assert obs["observation"][0] - start[0] == pytest.approx(0.08, abs=3e-3)


@pytest.mark.parametrize("name", [REACH, PUSH])
def test_the_hand_reaches_every_corner_of_its_box(name, reach, push):
    env = reach if name == REACH else push
    box = env.unwrapped
    dims = env.action_space.shape[0]
    for corner in itertools.product(*zip(box.HAND_LOW[:dims], box.HAND_HIGH[:dims], strict=True)):
        obs, _ = env.reset(seed=0)
        for _ in range(45):
            obs, *_ = env.step(_toward(np.array(corner), obs["observation"][:dims]))
        np.testing.assert_allclose(obs["observation"][:dims], corner, atol=1e-3)


def test_the_hand_stays_in_its_box(reach, push):
    rng = np.random.default_rng(1)
    for env, slack in ((reach, [4e-3] * 3), (push, [4e-3, 4e-3, 8e-3])):
        box = env.unwrapped
        for seed in range(6):
            env.reset(seed=seed)
            for t in range(100):
                action = rng.uniform(-1, 1, env.action_space.shape)
                if (t // 20) % 2:  # saturated stretches drive it hard into the walls
                    action = np.sign(action)
                obs = env.step(action)[0]
                assert env.observation_space.contains(obs)
                hand = obs["observation"][:3]
                assert np.all(hand >= box.HAND_LOW - slack), (seed, t, hand)
                assert np.all(hand <= box.HAND_HIGH + slack), (seed, t, hand)


# -- the puck ----------------------------------------------------------------------------------
def test_the_hand_at_push_height_pushes_the_puck_without_touching_the_table(push):
    obs, _ = push.reset(seed=0)
    raw = push.unwrapped
    fingertips = []
    for _ in range(12):  # straight at the puck, from (0, 0.4) to (0, 0.64)
        obs, *_ = push.step(np.array([0.0, 1.0]))
        fingertips.append(raw.data.site("rightEndEffector").xpos[2])
    assert obs["observation"][4] > 0.6 + 0.03  # pushed forward, not passed over
    assert abs(obs["observation"][3]) < 0.01
    assert min(fingertips) > 0.0  # metaworld's table surface is z = 0
    quaternion = raw.data.qpos[raw._puck_pose][3:]
    assert abs(quaternion[0]) > 0.99  # still upright


def test_the_puck_stays_in_its_box(push):
    raw = push.unwrapped
    rng = np.random.default_rng(2)
    on_edge = 0
    for seed in range(4):
        obs, _ = push.reset(seed=seed)
        # Push it hard toward a random wall of the box (a puck goal a metre away), then at random.
        heading = rng.normal(size=2)
        heading /= np.linalg.norm(heading)
        for t in range(100):
            if t < 60:
                beyond = {**obs, "desired_goal": obs["desired_goal"].copy()}
                beyond["desired_goal"][3:] = obs["observation"][3:] + heading
                action = push_then_reach(beyond)
            else:
                action = rng.uniform(-1, 1, 2)
            obs, *_ = push.step(action)
            puck = obs["observation"][3:]
            assert np.all(puck >= raw.PUCK_LOW) and np.all(puck <= raw.PUCK_HIGH), (seed, t, puck)
            on_edge += np.any(puck == raw.PUCK_LOW) or np.any(puck == raw.PUCK_HIGH)
    assert on_edge > 0  # the clamp was exercised


# -- solvability -------------------------------------------------------------------------------
def test_a_scripted_reach_policy_succeeds(reach):
    for seed in range(5):
        obs, info = reach.reset(seed=seed)
        for _ in range(30):
            obs, reward, terminated, truncated, info = reach.step(
                _toward(obs["desired_goal"], obs["observation"])
            )
        assert info["is_success"] == 1.0 and reward == 0.0 and not terminated
        assert info["hand_distance"] < 0.01


def test_a_scripted_push_then_reach_policy_solves_the_task(push):
    wins = 0
    for seed in range(10):
        obs, _ = push.reset(seed=seed)
        start_puck = obs["observation"][3:].copy()
        for _ in range(push.task.horizon):
            obs, reward, terminated, truncated, info = push.step(push_then_reach(obs))
            assert terminated is False
            assert (reward == 0.0) == (info["is_success"] == 1.0)
        moved = np.linalg.norm(obs["observation"][3:] - start_puck) > 0.02
        wins += bool(info["is_success"]) and moved
        assert truncated
    assert wins >= 6, f"the scripted policy solved {wins}/10 episodes (measured: 10/10)"


def test_hand_only_reward_is_a_bool():
    with pytest.raises(ValueError) as error:
        envs.make(PUSH, hand_only_reward="False")
    says(str(error.value), PUSH, "hand_only_reward", "'False'", "True or False")


def test_success_needs_the_puck_unless_hand_only_reward():
    both, hand_only = envs.make(PUSH), envs.make(PUSH, hand_only_reward=True)
    obs, _ = both.reset(seed=0)
    hand_only.reset(seed=0)
    at_hand_goal = obs["desired_goal"].copy()
    at_hand_goal[3:] += 0.1  # hand on its goal, puck 0.14 off
    assert both.compute_reward(at_hand_goal, obs["desired_goal"], None) == -1.0
    assert hand_only.compute_reward(at_hand_goal, obs["desired_goal"], None) == 0.0
    assert both.compute_reward(obs["desired_goal"], obs["desired_goal"], None) == 0.0
    # the original study's quirk: the hand alone on its goal is a success, wherever the puck is
    for _ in range(40):
        obs, reward, _, _, info = hand_only.step(
            _toward(obs["desired_goal"][:2], obs["observation"][:2])
        )
    assert info["is_success"] == 1.0 and reward == 0.0 and info["puck_distance"] > 0.06


# -- rewards and seeding -----------------------------------------------------------------------
@pytest.mark.parametrize("name", [REACH, PUSH])
def test_compute_reward_on_batched_goals_matches_per_item(name, reach, push):
    env = reach if name == REACH else push
    goal_dim = env.task.goal_dim
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(3)
    desired = np.broadcast_to(obs["desired_goal"], (2, 3, goal_dim)).copy()
    achieved = desired + rng.normal(scale=0.04, size=(2, 3, goal_dim))
    achieved[0, 0] = desired[0, 0]  # one certain success
    rewards = env.compute_reward(achieved, desired, None)
    assert rewards.shape == (2, 3) and rewards.dtype == np.float32
    assert set(np.unique(rewards)) <= {-1.0, 0.0} and rewards[0, 0] == 0.0
    for i, j in np.ndindex(2, 3):
        assert rewards[i, j] == env.compute_reward(achieved[i, j], desired[i, j], None)
    raw = env.unwrapped.compute_reward(achieved, desired, None)  # the raw env is batched too
    np.testing.assert_array_equal(raw, rewards)


@pytest.mark.parametrize("name", [REACH, PUSH])
def test_same_seed_gives_the_same_episode(name):
    first, second = envs.make(name), envs.make(name)
    second.reset(seed=99)  # a different history must not matter
    for _ in range(20):
        second.step(second.action_space.sample())
    actions = np.random.default_rng(4).uniform(-1, 1, (60, first.action_space.shape[0]))
    episodes = []
    for env in (first, second):
        obs, _ = env.reset(seed=7)
        trajectory = [obs]
        for action in actions:
            trajectory.append(env.step(action)[0])
        episodes.append(trajectory)
    for a, b in zip(*episodes, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    other, _ = first.reset(seed=8)
    assert not np.array_equal(other["desired_goal"], episodes[0][0]["desired_goal"])


def test_push_goals_keep_hand_and_puck_goals_apart(push):
    raw = push.unwrapped
    for seed in range(200):
        goal = push.reset(seed=seed)[0]["desired_goal"]
        assert np.linalg.norm(goal[:2] - goal[3:]) > 0.07
        assert np.all(goal >= raw.GOAL_LOW) and np.all(goal <= raw.GOAL_HIGH)
        assert goal[2] == raw.PUSH_Z


def test_a_quarter_of_push_goals_need_no_push(push):
    """Puck goals are uniform over the puck's box, so the share of them within the success
    distance of where the puck starts is the area of that disc inside the box over the box's:
    0.271. A policy that brings the hand to its goal and leaves the puck alone scores this
    share, where HER and BR-MHER level off at the study's protocol."""
    raw, r = push.unwrapped, SUCCESS_DISTANCE
    margins = np.concatenate([raw.PUCK_START - raw.PUCK_LOW, raw.PUCK_HIGH - raw.PUCK_START])
    assert sorted(margins)[1] >= r  # the disc crosses one edge of the box only, the top's
    d = margins.min()
    outside = r**2 * np.arccos(d / r) - d * np.sqrt(r**2 - d**2)  # the circular segment past it
    expected = (np.pi * r**2 - outside) / np.prod(raw.PUCK_HIGH - raw.PUCK_LOW)
    first = [push.reset(seed=seed)[0] for seed in range(2000)]
    no_push = [np.linalg.norm(o["desired_goal"][3:] - o["achieved_goal"][3:]) < r for o in first]
    assert expected == pytest.approx(0.271, abs=0.001)
    assert np.mean(no_push) == pytest.approx(expected, abs=0.03)  # 3 sigma of 2,000 draws


# -- rendering ---------------------------------------------------------------------------------
_RENDER_CHECK = """
try:
    import mujoco  # fails here when MUJOCO_GL names a backend that cannot load

    mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8).close()
except Exception as error:
    print("NO_GL", type(error).__name__, error)
    raise SystemExit(3)
import numpy as np
from gcrl_bench import envs
for name in ("SawyerReachXYZ", "SawyerPushAndReachEasy"):
    env = envs.make(name, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    first = env.render()
    env.step(np.ones(env.action_space.shape))
    second = env.render()
    assert first.shape == (48, 64, 3) and first.dtype == np.uint8, first.shape
    assert first.std() > 5 and not np.array_equal(first, second)
    env.close()
# larger than the model's 640 x 480 offscreen buffer, which the env enlarges
env = envs.make("SawyerReachXYZ", render_mode="rgb_array", width=700, height=500, camera="corner")
env.reset(seed=0)
assert env.render().shape == (500, 700, 3)
env.close()
print("OK")
"""


def test_rgb_array_rendering_works_headless():
    # A fresh process: MuJoCo picks its GL backend from MUJOCO_GL when it is first imported.
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, "-c", _RENDER_CHECK], env=env, capture_output=True, text=True, timeout=120
    )
    if done.returncode == 3:
        pytest.skip(f"no headless OpenGL ({env['MUJOCO_GL']}) here: {done.stdout.strip()}")
    assert done.returncode == 0 and "OK" in done.stdout, done.stdout + done.stderr
