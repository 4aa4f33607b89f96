"""WGCSL: the weights of Eq. A8, the BAW threshold queue, the advantage, and the agent."""

import copy
import math

import numpy as np
import pytest
import torch

from gcrl_bench.baselines.agents.wgcsl import (
    WGCSL,
    AdvantageQueue,
    advantage,
    best_advantage_weight,
    discounted_relabelling_weight,
    exp_advantage_weight,
    value_target,
    wgcsl_weight,
)
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.envs import task_spec


def test_discounted_relabelling_weight_is_gamma_to_the_goal_offset():
    w = discounted_relabelling_weight(torch.tensor([1, 2, 5]), gamma=0.9)
    np.testing.assert_allclose(w.numpy(), [0.9, 0.81, 0.59049], rtol=1e-6)


def test_exp_advantage_weight_is_clipped_at_K():
    A = torch.tensor([-50.0, -1.0, 0.0, 1.0, math.log(10.0) - 0.01, 3.0, 80.0])
    w = exp_advantage_weight(A, K=10.0)
    expected = [math.exp(-50), math.exp(-1), 1.0, math.e, 10 * math.exp(-0.01), 10.0, 10.0]
    np.testing.assert_allclose(w.numpy(), expected, rtol=1e-6)


def test_best_advantage_weight_is_one_above_the_threshold_and_eps_min_below():
    A = torch.tensor([-2.0, 0.19, 0.2, 0.21, 5.0])
    w = best_advantage_weight(A, threshold=0.2, eps_min=0.05)
    np.testing.assert_allclose(w.numpy(), [0.05, 0.05, 1.0, 1.0, 1.0])  # A = A^ counts as above


def test_total_weight_is_the_product_of_the_three():
    offset, A = torch.tensor([1, 3, 10, 2]), torch.tensor([0.5, -0.3, 4.0, -3.0])
    w = wgcsl_weight(offset, A, threshold=0.0, gamma=0.95, K=10.0, eps_min=0.05)
    expected = [
        0.95 * math.exp(0.5) * 1.0,
        0.95**3 * math.exp(-0.3) * 0.05,
        0.95**10 * 10.0 * 1.0,
        0.95**2 * math.exp(-3.0) * 0.05,
    ]
    np.testing.assert_allclose(w.numpy(), expected, rtol=1e-6)
    product = (
        discounted_relabelling_weight(offset, 0.95)
        * exp_advantage_weight(A, 10.0)
        * best_advantage_weight(A, 0.0, 0.05)
    )
    torch.testing.assert_close(w, product, rtol=0, atol=0)


def test_threshold_queue_is_a_fifo_whose_percentile_rises_by_a_step_up_to_its_cap():
    queue = AdvantageQueue(capacity=5, step=30.0, max_percentile=80.0)
    assert queue.update(np.array([1.0, 2.0, 3.0])) == pytest.approx(np.percentile([1, 2, 3], 30))
    # two more fit, then the oldest (1, 2) make room: the FIFO holds 3..7
    assert queue.update(np.array([4.0, 5.0, 6.0, 7.0])) == pytest.approx(
        np.percentile([3, 4, 5, 6, 7], 60)
    )
    assert queue.percentile == 60.0
    # the percentile stops at 80; a batch larger than the FIFO keeps its last `capacity` values
    assert queue.update(np.arange(10.0, 18.0)) == pytest.approx(
        np.percentile([13, 14, 15, 16, 17], 80)
    )
    assert queue.percentile == 80.0
    assert queue.update(np.array([0.0])) == pytest.approx(np.percentile([0, 14, 15, 16, 17], 80))


def test_the_agent_built_directly_takes_the_tasks_percentile_step():
    for task, step in (("FetchPush", 0.01), ("GridEmpty25", 0.15)):
        agent = WGCSL(task_spec(task), WGCSL.Config(batch_size=8, hidden_size=8), seed=0)
        assert agent.config.baw_step == agent.advantages.step == step
    agent = WGCSL(task_spec("FetchPush"), WGCSL.Config(hidden_size=8, baw_step=0.5), seed=0)
    assert agent.advantages.step == 0.5  # a value given wins


def test_the_0_15_schedule_reaches_the_80th_percentile_after_534_batches():
    queue = AdvantageQueue(capacity=50_000, step=0.15, max_percentile=80.0)
    rng = np.random.default_rng(0)
    for _ in range(533):
        queue.update(rng.normal(size=1024))
    assert queue.percentile == pytest.approx(79.95) and queue.size == 50_000
    queue.update(rng.normal(size=1024))
    assert queue.percentile == 80.0
    queue.update(rng.normal(size=1024))
    assert queue.percentile == 80.0


def one_step_batch(rewards, obs_ids, next_ids):
    B = len(rewards)
    return Batch(
        obs=torch.tensor(obs_ids, dtype=torch.float32)[:, None],
        action=torch.zeros(B, 1),
        goal=torch.zeros(B, 1),
        rewards=torch.tensor(rewards)[:, None],
        next_obs=torch.tensor(next_ids, dtype=torch.float32)[:, None, None],
        actions=torch.zeros(B, 1, 1),
        log_mu=torch.zeros(B, 1),
        steps_left=torch.full((B,), 5),
        goal_offset=torch.ones(B, dtype=torch.long),
    )


def test_advantage_and_value_target_use_rewards_shifted_to_zero_one():
    values = torch.tensor([10.0, 20.0, 30.0, 40.0])

    def v(obs, goal):  # V(s, g) looked up by the state id
        return values[obs[..., 0].long()]

    batch = one_step_batch(rewards=[-1.0, 0.0], obs_ids=[0, 1], next_ids=[2, 3])
    np.testing.assert_allclose(
        advantage(batch, v, 0.9).numpy(), [0 + 0.9 * 30 - 10, 1 + 0.9 * 40 - 20]
    )
    np.testing.assert_allclose(value_target(batch, v, 0.9).numpy(), [0 + 0.9 * 30, 1 + 0.9 * 40])


def fake_episodes(spec, E=3, seed=0):
    rng = np.random.default_rng(seed)
    T = spec.horizon
    obs = np.cumsum(rng.normal(scale=0.05, size=(E, T + 1, spec.obs_dim)), axis=1).astype(
        np.float32
    )
    if spec.discrete:
        actions = np.eye(spec.action_dim, dtype=np.float32)[
            rng.integers(spec.action_dim, size=(E, T))
        ]
    else:
        actions = rng.uniform(-1, 1, (E, T, spec.action_dim)).astype(np.float32)
    return Episodes(
        obs=obs,
        achieved_goals=spec.obs_to_goal(obs),
        goal=rng.normal(size=(E, spec.goal_dim)).astype(np.float32),
        actions=actions,
        log_mu=np.zeros((E, T), np.float32),
    )


@pytest.fixture(params=["FetchReach", "GridEmpty25"])
def agent(request):
    spec = task_spec(request.param)
    agent = WGCSL(spec, WGCSL.Config(batch_size=64, hidden_size=32), seed=0)
    agent.store(fake_episodes(spec))
    return agent


def test_policy_batches_are_fully_relabelled(agent):
    batch = agent.sample(agent.config.policy_relabel_prob)
    assert bool(batch.is_relabelled.all())
    assert agent.config.policy_relabel_prob == 1.0 and agent.config.relabel_prob == 0.8


@pytest.mark.parametrize("task", ["FetchReach", "GridEmpty25"])
def test_the_policy_regresses_onto_the_replayed_actions(task):
    """No TD3 actor step: with one replayed action everywhere, the weighted loss falls towards 0."""
    spec = task_spec(task)
    agent = WGCSL(spec, WGCSL.Config(batch_size=64, hidden_size=32), seed=0)
    episodes = fake_episodes(spec)
    constant = np.zeros_like(episodes.actions)
    constant[..., 1] = (
        1.0 if spec.discrete else 0.5
    )  # action 1 on the grid, (0, 0.5, 0, 0) on Fetch
    agent.store(episodes._replace(actions=constant))
    first = agent.update(agent.sample(0.8), agent.sample(1.0))
    for _ in range(60):
        last = agent.update(agent.sample(0.8), agent.sample(1.0))
    assert last["actor_loss"] < 0.2 * first["actor_loss"]
    assert agent.advantages.percentile == pytest.approx(61 * 0.15)
    assert set(first) >= {"actor_loss", "critic_loss", "advantage", "threshold", "weight"}
    greedy, _ = agent.act(
        np.zeros((1, spec.obs_dim), np.float32), np.zeros((1, spec.goal_dim), np.float32), "greedy"
    )
    assert greedy[0].argmax() == 1


def test_q_value_is_on_the_task_reward_scale_and_keeps_leading_dims(agent):
    spec = agent.spec
    obs = np.zeros((2, 7, spec.obs_dim), np.float32)
    goal = np.ones((2, 7, spec.goal_dim), np.float32)
    q = agent.q_value(obs, goal)
    assert q.shape == (2, 7)
    with torch.no_grad():
        v = agent.value(torch.as_tensor(obs), torch.as_tensor(goal)).numpy()
    np.testing.assert_allclose(q, v - spec.horizon, rtol=1e-5)  # 1 / (1 - gamma) = T


def test_explores_like_the_td3_agents(agent):
    spec = agent.spec
    obs, goal = (
        np.zeros((500, spec.obs_dim), np.float32),
        np.zeros((500, spec.goal_dim), np.float32),
    )
    actions, log_mu = agent.act(obs, goal, "explore")
    assert actions.shape == (500, spec.action_dim) and np.all(np.isfinite(log_mu))
    greedy, greedy_log_mu = agent.act(obs[:1], goal[:1], "greedy")
    if spec.discrete:
        assert set(actions.sum(-1)) == {1.0} and greedy[0].sum() == 1.0
    else:
        assert np.all(np.abs(actions) <= 1) and not np.allclose(actions, greedy)
    assert greedy_log_mu[0] == 0.0


def test_save_and_load_round_trip(agent):
    agent.train(3)
    clone = WGCSL(agent.spec, agent.config, seed=99)
    clone.load_state_dict(
        copy.deepcopy(agent.state_dict())
    )  # as from disk: no shared optimizer state
    clone.load_buffer_state(copy.deepcopy(agent.buffer_state()))
    obs = np.random.default_rng(1).normal(size=(5, agent.spec.obs_dim)).astype(np.float32)
    goal = np.zeros((5, agent.spec.goal_dim), np.float32)
    np.testing.assert_array_equal(agent.q_value(obs, goal), clone.q_value(obs, goal))
    np.testing.assert_array_equal(
        agent.act(obs, goal, "explore")[0], clone.act(obs, goal, "explore")[0]
    )
    assert clone.advantages.percentile == agent.advantages.percentile
    assert clone.train(2) == agent.train(2)  # same replay, RNG, FIFO and weights: the same updates
