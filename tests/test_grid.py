"""Grid tasks: moves, walls, sampling, rewards, rendering and seeding of GridGoalEnv."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import says
from minigrid.core.world_object import Goal

from gcrl_bench import envs
from gcrl_bench.envs.grid import DOWN, LEFT, RIGHT, STAY, UP

SIZE = 25  # GridEmpty25: free cells have x, y in [1, 25]


def _env(seed: int = 0, **kwargs) -> envs.GoalTask:
    env = envs.make("GridEmpty25", seed=seed, **kwargs)
    env.reset()
    return env


def _place(env: envs.GoalTask, x: int, y: int) -> None:
    """Puts the agent on a cell directly, so a test does not depend on where reset put it."""
    env.unwrapped.agent_pos = (x, y)


def _agent(obs: dict) -> tuple[int, int]:
    return int(obs["observation"][0]), int(obs["observation"][1])


@pytest.mark.parametrize(
    "action, expected",
    [(UP, (10, 9)), (DOWN, (10, 11)), (LEFT, (9, 10)), (RIGHT, (11, 10)), (STAY, (10, 10))],
)
def test_each_move_from_an_interior_cell(action, expected):
    env = _env()
    _place(env, 10, 10)
    obs, *_ = env.step(action)
    assert _agent(obs) == expected  # minigrid's frame: y grows downward
    np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"])


@pytest.mark.parametrize(
    "action, cell",
    [(UP, (7, 1)), (DOWN, (7, SIZE)), (LEFT, (1, 7)), (RIGHT, (SIZE, 7)), (UP, (1, 1))],
)
def test_walls_block(action, cell):
    env = _env()
    _place(env, *cell)
    for _ in range(3):
        obs, *_ = env.step(action)
        assert _agent(obs) == cell


def test_pushing_into_a_wall_from_anywhere_stops_at_the_edge():
    env = _env(seed=3)
    for _ in range(SIZE + 5):
        obs, *_ = env.step(LEFT)
    assert _agent(obs)[0] == 1
    for _ in range(SIZE + 5):
        obs, *_ = env.step(DOWN)
    assert _agent(obs)[1] == SIZE


def test_stay_stays_for_many_steps():
    env = _env(seed=1)
    start = tuple(env.unwrapped.agent_pos)
    for _ in range(10):
        obs, *_ = env.step(STAY)
    assert _agent(obs) == start


def test_start_and_goal_are_distinct_free_cells():
    env = _env()
    grid = env.unwrapped.grid
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        start, goal = _agent(obs), tuple(int(v) for v in obs["desired_goal"])
        assert start != goal
        assert grid.get(*start) is None  # free: no wall, and not the goal
        assert isinstance(grid.get(*goal), Goal)
        assert obs["observation"].dtype == np.float64 and obs["desired_goal"].dtype == np.float64


def test_goals_and_starts_cover_the_whole_room():
    env = _env()
    goals, starts = [], []
    for seed in range(3000):
        obs, _ = env.reset(seed=seed)
        goals.append(obs["desired_goal"])
        starts.append(obs["observation"])
    cells = set(range(1, SIZE + 1))
    for points in (np.array(goals), np.array(starts)):
        assert set(points[:, 0].astype(int)) == cells
        assert set(points[:, 1].astype(int)) == cells


def test_reward_zero_exactly_on_the_goal_and_no_termination():
    env = _env(seed=5)
    gx, gy = (int(v) for v in env.unwrapped.goal_pos)
    # Approach from the left when possible, else from the right.
    side, into = ((gx - 1, gy), RIGHT) if gx > 1 else ((gx + 1, gy), LEFT)
    _place(env, *side)
    obs, reward, terminated, truncated, info = env.step(STAY)
    assert reward == -1.0 and info["is_success"] == 0.0
    obs, reward, terminated, truncated, info = env.step(into)
    assert _agent(obs) == (gx, gy)
    assert reward == 0.0 and info["is_success"] == 1.0 and terminated is False
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(STAY)
        assert reward == 0.0 and info["is_success"] == 1.0 and terminated is False
    obs, reward, *_ = env.step(LEFT if into == RIGHT else RIGHT)
    assert reward == -1.0


def test_reward_agrees_with_compute_reward_and_is_success():
    env = _env(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(5)))
        expected = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert reward == float(expected) and info["is_success"] == reward + 1.0
        assert terminated is False
        if truncated:
            env.reset()


def test_compute_reward_batched_matches_per_item():
    env = _env()
    rng = np.random.default_rng(0)
    achieved = rng.integers(1, 4, size=(2, 3, 2)).astype(np.float64)  # small range: some hits
    desired = rng.integers(1, 4, size=(2, 3, 2)).astype(np.float64)
    desired[0, 0] = achieved[0, 0]
    rewards = env.compute_reward(achieved, desired, None)
    assert rewards.shape == (2, 3) and rewards.dtype == np.float32
    for index in np.ndindex(2, 3):
        single = env.compute_reward(achieved[index], desired[index], None)
        assert rewards[index] == single
        assert single == (0.0 if np.array_equal(achieved[index], desired[index]) else -1.0)
    assert rewards[0, 0] == 0.0
    # Replay buffers may store goals as float32: integer cells survive the round trip.
    np.testing.assert_array_equal(
        env.compute_reward(achieved.astype(np.float32), desired.astype(np.float32), None), rewards
    )


def test_rgb_array_render():
    env = _env(render_mode="rgb_array")
    image = env.render()
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    assert image.shape[0] == image.shape[1] > 0
    before = image.copy()
    env.step(RIGHT if env.unwrapped.agent_pos[0] < SIZE else LEFT)
    assert not np.array_equal(env.render(), before)  # the agent is drawn where it is


def test_determinism_under_seed():
    def rollout(seed: int) -> np.ndarray:
        env = envs.make("GridEmpty25", seed=seed)
        obs, _ = env.reset()
        trace = [np.concatenate([obs["observation"], obs["desired_goal"]])]
        for _ in range(2 * env.task.horizon):
            obs, _, _, truncated, _ = env.step(env.action_space.sample())
            trace.append(np.concatenate([obs["observation"], obs["desired_goal"]]))
            if truncated:
                obs, _ = env.reset()
        return np.array(trace)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


@pytest.mark.parametrize("name, size", [("GridEmpty25", 25), ("GridEmpty50", 50)])
def test_horizon_is_three_times_size(name, size):
    env = envs.make(name, seed=0)
    assert env.unwrapped.size == size
    assert env.task.horizon == env.unwrapped.horizon == 3 * size
    assert env.observation_space["desired_goal"].high.tolist() == [size, size]


@pytest.mark.parametrize("size", [0, 1, -3, 9.5, "9", True])
def test_grid_task_refuses_a_size_that_is_no_grid(size):
    with pytest.raises(ValueError) as error:
        envs.grid_task(size)
    says(str(error.value), f"grid_task({size!r})", "size", "whole number of at least 2")


def test_a_grid_of_another_size_trains_from_its_spec_alone():
    """grid_task(n) builds unregistered sizes; the trainer and a TD3 agent take the spec itself."""
    from gcrl_bench.run.budgets import BUDGETS
    from gcrl_bench.run.plugins import agent_class
    from gcrl_bench.run.trainer import Trainer

    spec = envs.grid_task(6)
    assert spec.name not in envs.tasks()
    env = envs.make(spec, seed=0)
    assert env.unwrapped.size == 6 and env.task.horizon == 18
    assert env.observation_space["desired_goal"].high.tolist() == [6, 6]
    her = agent_class("her")
    smoke = BUDGETS["smoke"]
    record = Trainer(her(spec, her.Config(), seed=0), smoke, seed=0).run_epoch()
    assert record.updates == smoke.cycles(spec) * smoke.batches_per_cycle
    assert record.env_steps > 0 and 0.0 <= record.success_rate <= 1.0
