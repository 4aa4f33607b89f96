"""Hindsight relabelling and n-step windows of the sampler."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from gcrl_bench.baselines.buffer import EpisodeBuffer, Episodes
from gcrl_bench.baselines.sampler import normalizer_goals, sample_windows

T, EPISODES = 5, 4


def sample(buffer, batch_size, n_steps, relabel_prob, seed):
    """sample_windows' batch, its tensors as numpy arrays (the expected values are numpy)."""
    batch = sample_windows(
        buffer, batch_size, n_steps, relabel_prob, threshold_reward, np.random.default_rng(seed)
    )
    assert all(isinstance(field, torch.Tensor) for field in batch)
    return SimpleNamespace(**{key: field.numpy() for key, field in batch._asdict().items()})


def threshold_reward(achieved, desired):
    return -(np.linalg.norm(achieved - desired, axis=-1) > 0.5).astype(np.float32)


@pytest.fixture
def buffer():
    """Episodes whose observations and achieved goals spell out (episode, step)."""
    episode, step = np.meshgrid(np.arange(EPISODES), np.arange(T + 1), indexing="ij")
    ids = np.stack([episode, step], axis=-1).astype(np.float32)  # [E, T+1, 2]
    buffer = EpisodeBuffer(T, obs_dim=2, goal_dim=2, action_dim=1, capacity=100)
    buffer.add(
        Episodes(
            obs=ids,
            achieved_goals=ids,
            goal=np.full((EPISODES, 2), -9.0, np.float32),
            actions=ids[:, :T, :1],
            log_mu=-ids[:, :T, 1],
        )
    )
    return buffer


def test_about_80_percent_of_goals_are_relabelled(buffer):
    batch = sample(buffer, 20_000, 1, 0.8, seed=0)
    relabelled = batch.goal_offset > 0
    assert abs(relabelled.mean() - 0.8) < 0.015
    np.testing.assert_array_equal(batch.goal[~relabelled], -9.0)  # the original goal


def test_a_relabelled_goal_is_a_later_achieved_goal_of_the_same_episode(buffer):
    batch = sample(buffer, 5_000, 1, 1.0, seed=1)
    episode, t = batch.obs[:, 0], batch.obs[:, 1]
    goal_episode, goal_step = batch.goal[:, 0], batch.goal[:, 1]
    np.testing.assert_array_equal(goal_episode, episode)
    assert np.all(goal_step > t) and np.all(goal_step <= T)
    np.testing.assert_array_equal(goal_step - t, batch.goal_offset)
    # uniform over the later steps: from t = 0 each of the 5 later steps is drawn ~1/5 of the time
    counts = np.bincount(goal_step[t == 0].astype(int), minlength=T + 1)[1:]
    assert counts.min() > 0.7 * counts.mean()


def spelled_out_episodes(count, horizon):
    """Episodes whose achieved goals spell out (episode, step) and whose goal is (-1, -1)."""
    episode, step = np.meshgrid(np.arange(count), np.arange(horizon + 1), indexing="ij")
    ids = np.stack([episode, step], axis=-1).astype(np.float32)  # [E, T+1, 2]
    return Episodes(
        obs=ids,
        achieved_goals=ids,
        goal=np.full((count, 2), -1.0, np.float32),
        actions=ids[:, :horizon, :1],
        log_mu=np.zeros((count, horizon), np.float32),
    )


def test_the_normalizer_learns_from_t_goals_per_episode_four_in_five_a_later_achieved_goal():
    horizon, count = 4, 5_000
    goals = normalizer_goals(spelled_out_episodes(count, horizon), 0.8, np.random.default_rng(0))
    assert goals.shape == (count * horizon, 2)
    desired = (goals == -1.0).all(axis=1)
    assert abs(desired.mean() - 0.2) < 0.01
    # the other goals are ag_{t'} of the episode's own later steps, each t' in [t + 1, T] for a
    # uniform t in [0, T): P(t' = k) = (1/T) sum_{t < k} 1 / (T - t), by hand for T = 4
    later = goals[~desired]
    np.testing.assert_array_equal(later[:, 0], np.repeat(np.arange(count), horizon)[~desired])
    step_share = np.bincount(later[:, 1].astype(int), minlength=horizon + 1) / len(later)
    np.testing.assert_allclose(step_share, [0, 3 / 48, 7 / 48, 13 / 48, 25 / 48], atol=0.01)


@pytest.mark.parametrize(("relabel_prob", "desired_share"), [(0.0, 1.0), (1.0, 0.0)])
def test_the_normalizer_s_goals_follow_the_agent_s_relabelling_probability(
    relabel_prob, desired_share
):
    goals = normalizer_goals(spelled_out_episodes(3, 6), relabel_prob, np.random.default_rng(1))
    assert (goals == -1.0).all(axis=1).mean() == desired_share


def test_window_rewards_are_the_reward_function_of_the_pair(buffer):
    n = 3
    batch = sample(buffer, 2_000, n, 0.8, seed=2)
    episode, t = batch.obs[:, 0].astype(int), batch.obs[:, 1].astype(int)
    assert np.all(batch.steps_left == T - t)
    for i in range(n):
        inside = i < batch.steps_left
        step = np.minimum(t + i + 1, T)
        achieved = buffer.achieved_goals[episode, step]
        expected = np.where(inside, threshold_reward(achieved, batch.goal), 0.0)
        np.testing.assert_array_equal(batch.rewards[:, i], expected)
        np.testing.assert_array_equal(
            batch.next_obs[:, i, 1], step
        )  # s_{t+i+1}, repeated at the end
        np.testing.assert_array_equal(batch.actions[:, i, 0], episode)
        np.testing.assert_array_equal(batch.log_mu[:, i], -np.minimum(t + i, T - 1))
    # a relabelled goal is reached at its own step, so some in-window rewards are 0
    assert (batch.rewards == 0).sum() > (batch.rewards == -1).sum() * 0.1


def test_the_buffer_is_a_fifo_with_capacity_in_transitions(buffer):
    assert buffer.max_episodes == 100 // T and buffer.size == EPISODES
    more = Episodes(
        obs=np.ones((20, T + 1, 2), np.float32),
        achieved_goals=np.ones((20, T + 1, 2), np.float32),
        goal=np.ones((20, 2), np.float32),
        actions=np.ones((20, T, 1), np.float32),
        log_mu=np.zeros((20, T), np.float32),
    )
    buffer.add(more)
    assert buffer.size == 20 and buffer.transitions == 100 and buffer.next_index == EPISODES
    assert np.all(buffer.obs == 1.0)  # the four oldest were overwritten
    with pytest.raises(ValueError, match="horizon"):
        buffer.add(more._replace(obs=np.ones((20, T + 2, 2), np.float32)))


def test_a_buffer_that_holds_no_whole_episode_is_refused():
    with pytest.raises(ValueError, match="10 transitions holds no whole episode of 50 steps"):
        EpisodeBuffer(50, obs_dim=2, goal_dim=2, action_dim=1, capacity=10)


def test_a_buffer_s_memory_is_what_its_arrays_take():
    """The plan refuses a buffer_size that cannot fit in memory from this count."""
    buffer = EpisodeBuffer(horizon=5, obs_dim=3, goal_dim=2, action_dim=4, capacity=23)
    arrays = (buffer.obs, buffer.achieved_goals, buffer.goal, buffer.actions, buffer.log_mu)
    assert (
        EpisodeBuffer.nbytes(5, 3, 2, 4, 23) == sum(a.nbytes for a in arrays) == 4 * 4 * 57
    )  # 4 episodes of 57 floats
