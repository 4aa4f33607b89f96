"""The shared TD3 learner and HER's target."""

import numpy as np
import pytest
import torch

from gcrl_bench.baselines.agents.her import HER, her_target
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.envs import task_spec

GAMMA = 0.98  # FetchReach: T = 50


def tiny_batch(rewards, values, obs_dim=10, goal_dim=3, action_dim=4):
    """A batch of one-step windows whose next observation carries an id the stub critic reads."""
    B = len(rewards)
    next_obs = torch.zeros(B, 1, obs_dim)
    next_obs[:, 0, 0] = torch.arange(B, dtype=torch.float32)
    stub_values = torch.tensor(values, dtype=torch.float32)

    def q_next(obs, goal):
        return stub_values[obs[..., 0].long()]

    batch = Batch(
        obs=torch.zeros(B, obs_dim),
        action=torch.zeros(B, action_dim),
        goal=torch.zeros(B, goal_dim),
        rewards=torch.tensor(rewards, dtype=torch.float32)[:, None],
        next_obs=next_obs,
        actions=torch.zeros(B, 1, action_dim),
        log_mu=torch.zeros(B, 1),
        steps_left=torch.full((B,), 5),
        goal_offset=torch.zeros(B, dtype=torch.long),
    )
    return batch, q_next


def test_her_target_by_hand():
    batch, q_next = tiny_batch(rewards=[-1.0, 0.0, -1.0], values=[-3.0, -0.5, -80.0])
    y = her_target(batch, q_next, GAMMA)
    expected = [-1 + 0.98 * -3.0, 0 + 0.98 * -0.5, -1 + 0.98 * -80.0]  # -3.94, -0.49, -79.4
    np.testing.assert_allclose(y.numpy(), expected, rtol=1e-6)


@pytest.fixture
def agent():
    agent = HER(task_spec("FetchReach"), HER.Config(batch_size=64), seed=0)
    rng = np.random.default_rng(0)
    E, T = 4, agent.spec.horizon
    obs = rng.normal(size=(E, T + 1, 10)).astype(np.float32)
    agent.store(
        Episodes(
            obs=obs,
            achieved_goals=obs[..., :3],
            goal=rng.normal(size=(E, 3)).astype(np.float32),
            actions=rng.uniform(-1, 1, (E, T, 4)).astype(np.float32),
            log_mu=np.zeros((E, T), np.float32),
        )
    )
    return agent


def test_targets_are_clipped_to_the_return_range(agent):
    batch, q_next = tiny_batch(rewards=[-1.0, 0.0, 0.0], values=[-80.0, 5.0, -1.0])
    agent.bootstrap_value = q_next
    y = agent.clipped_target(batch)
    # -1 + 0.98 * -80 = -79.4 is below -1 / (1 - 0.98) = -50; 0.98 * 5 is above 0
    np.testing.assert_allclose(y.numpy(), [-50.0, 0.0, -0.98], rtol=1e-6)


def test_critic_loss_falls_on_a_fixed_batch(agent):
    torch.manual_seed(0)
    batch = agent.sample()
    first = agent.update(batch)["critic_loss"]
    for _ in range(60):
        last = agent.update(batch)["critic_loss"]
    assert last < 0.5 * first


def _params(module):
    return [p.detach().clone() for p in module.parameters()]


def test_actor_and_targets_update_every_second_critic_step_by_tau(agent):
    batch = agent.sample()
    actor_0, actor_target_0 = _params(agent.actor), _params(agent.actor_target)
    critic_target_0 = _params(agent.critic_target)

    stats = agent.update(batch)  # critic step 1: no actor step, targets untouched
    assert "actor_loss" not in stats
    for before, after in zip(actor_0, _params(agent.actor), strict=True):
        torch.testing.assert_close(before, after, rtol=0, atol=0)
    for before, after in zip(critic_target_0, _params(agent.critic_target), strict=True):
        torch.testing.assert_close(before, after, rtol=0, atol=0)

    stats = agent.update(batch)  # critic step 2: actor step, then the soft update
    assert "actor_loss" in stats
    assert any(not torch.equal(a, b) for a, b in zip(actor_0, _params(agent.actor), strict=True))
    tau = agent.config.tau
    for old, new, target in zip(
        actor_target_0, _params(agent.actor), _params(agent.actor_target), strict=True
    ):
        torch.testing.assert_close(target, (1 - tau) * old + tau * new)
    for old, new, target in zip(
        critic_target_0, _params(agent.critic), _params(agent.critic_target), strict=True
    ):
        torch.testing.assert_close(target, (1 - tau) * old + tau * new)


def test_save_and_load_round_trip(agent):
    agent.train(3)
    state = agent.state_dict()
    clone = HER(agent.spec, agent.config, seed=123)
    clone.load_state_dict(state)
    obs, goal = (
        np.random.default_rng(5).normal(size=(2, 6, 10)).astype(np.float32)[0],
        np.zeros((6, 3), np.float32),
    )
    np.testing.assert_array_equal(
        agent.act(obs, goal, "greedy")[0], clone.act(obs, goal, "greedy")[0]
    )
    # the exploration RNG travels too, so exploring actions also agree
    np.testing.assert_array_equal(
        agent.act(obs, goal, "explore")[0], clone.act(obs, goal, "explore")[0]
    )
    np.testing.assert_array_equal(agent.q_value(obs, goal), clone.q_value(obs, goal))


def still_episodes(count, horizon, desired):
    """Episodes that never move: observations and achieved goals 0, the desired goal `desired`."""
    return Episodes(
        obs=np.zeros((count, horizon + 1, 10), np.float32),
        achieved_goals=np.zeros((count, horizon + 1, 3), np.float32),
        goal=np.full((count, 3), desired, np.float32),
        actions=np.zeros((count, horizon, 4), np.float32),
        log_mu=np.zeros((count, horizon), np.float32),
    )


def test_goal_statistics_weigh_desired_goals_as_training_draws_them():
    """Where nothing moves, 1 goal in 5 that training sees is the desired goal (relabel_prob
    0.8): the goal normalizer's mean is 0.2 * 10, not 10 / (T + 2) as all achieved goals and the
    desired one would give, and the desired goal is 2 standard deviations away, not 7."""
    agent = HER(task_spec("FetchReach"), HER.Config(), seed=0)
    T = agent.spec.horizon
    agent.store(still_episodes(200, T, desired=10.0))
    mean, std = agent.goal_norm.mean.numpy(), agent.goal_norm.std.numpy()
    assert agent.goal_norm.count == 200 * T  # T goals per episode
    np.testing.assert_allclose(mean, 2.0, atol=0.15)  # binomial sd 10 * sqrt(.16 / 1e4) = 0.04
    np.testing.assert_allclose((10.0 - mean) / std, 2.0, atol=0.15)  # 0.8 / sqrt(.16)


def test_the_goal_statistics_generator_travels_with_the_checkpoint(agent):
    clone = HER(agent.spec, agent.config, seed=123)
    clone.load_state_dict(agent.state_dict())
    for learner in (agent, clone):
        learner.store(still_episodes(3, agent.spec.horizon, desired=1.0))
    for key, value in agent.goal_norm.state_dict().items():
        np.testing.assert_array_equal(value, clone.goal_norm.state_dict()[key])


def test_exploration_and_its_behaviour_density():
    agent = HER(task_spec("FetchReach"), HER.Config(), seed=0)
    obs, goal = np.zeros((4000, 10), np.float32), np.zeros((4000, 3), np.float32)
    actions, log_mu = agent.act(obs, goal, "explore")
    pi = agent.act(obs[:1], goal[:1], "greedy")[0][0]
    assert actions.shape == (4000, 4) and np.all(np.abs(actions) <= 1)
    # only uniform draws land 0.8 (4 noise stds) away from pi; P(|u - pi_k| <= 0.8) per component:
    inside = (np.minimum(pi + 0.8, 1) - np.maximum(pi - 0.8, -1)) / 2
    far = np.abs(actions - pi).max(-1) > 0.8
    assert far.mean() == pytest.approx(0.3 * (1 - inside.prod()), abs=0.02)
    sigma = 0.2
    gauss = np.prod(np.exp(-0.5 * ((actions - pi) / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)), -1)
    np.testing.assert_allclose(np.exp(log_mu), 0.3 / 2**4 + 0.7 * gauss, rtol=1e-4)
    random, random_log_mu = agent.act(obs, goal, "random")
    np.testing.assert_allclose(random_log_mu, -4 * np.log(2.0))


def test_discrete_actions_are_one_hot_and_mu_mixes_softmax_and_uniform():
    agent = HER(task_spec("GridEmpty25"), HER.Config(), seed=0)
    obs = np.full((3000, 2), 5.0, np.float32)
    actions, log_mu = agent.act(obs, obs, "explore")
    assert set(actions.sum(-1)) == {1.0} and set(np.unique(actions)) == {0.0, 1.0}
    with torch.no_grad():
        x = agent.inputs(torch.as_tensor(obs[:1]), torch.as_tensor(obs[:1]))
        probs = torch.softmax(agent.actor.logits(x), -1).numpy()[0]
    chosen = actions.argmax(-1)
    np.testing.assert_allclose(np.exp(log_mu), 0.3 / 5 + 0.7 * probs[chosen], rtol=1e-5)
    frequencies = np.bincount(chosen, minlength=5) / len(chosen)
    np.testing.assert_allclose(frequencies, 0.3 / 5 + 0.7 * probs, atol=0.03)
    greedy, _ = agent.act(obs[:1], obs[:1], "greedy")
    assert greedy[0].argmax() == probs.argmax()


def test_gumbel_actor_logits_are_bounded_so_its_policy_never_saturates():
    agent = HER(task_spec("GridEmpty25"), HER.Config(), seed=0)
    with torch.no_grad():  # drive the last layer's raw outputs far from 0
        agent.actor.body[-1].bias.copy_(torch.tensor([50.0, -50.0, 0.0, 0.0, 0.0]))
    x = torch.randn(256, 4)
    logits = agent.actor.logits(x)
    assert logits.min() >= -1 and logits.max() <= 1
    probs = torch.softmax(logits, -1)
    top = np.e / (np.e + 4 / np.e)  # one logit at 1, four at -1
    assert probs.max() <= top + 1e-6 and probs.min() >= (1 / np.e) / (4 * np.e + 1 / np.e) - 1e-6
    # the straight-through sample still carries a gradient into the network
    sample = agent.actor(x, hard_sample=True)
    (sample * torch.arange(5.0)).sum().backward()
    assert agent.actor.body[0].weight.grad.abs().sum() > 0


@pytest.mark.parametrize("task", ["FetchReach", "GridEmpty25"])
def test_q_value_is_the_smaller_critic_at_the_action_the_test_episodes_take(task):
    spec = task_spec(task)
    agent = HER(spec, HER.Config(), seed=0)
    rng = np.random.default_rng(1)
    obs = rng.uniform(1, 25, size=(256, spec.obs_dim)).astype(np.float32)
    goal = rng.uniform(1, 25, size=(256, spec.goal_dim)).astype(np.float32)
    greedy, _ = agent.act(obs, goal, "greedy")  # [256, action_dim], one-hot on the grid
    with torch.no_grad():
        x = agent.inputs(torch.as_tensor(obs), torch.as_tensor(goal))
        q1, q2 = agent.critic(x, torch.as_tensor(greedy))
    assert (q1 < q2).any() and (q2 < q1).any()  # so min is told from either head
    np.testing.assert_allclose(agent.q_value(obs, goal), torch.minimum(q1, q2).numpy(), rtol=1e-6)


@pytest.mark.parametrize("window", [2, 3])  # window == batch: a mix-up would pass unnoticed
def test_inputs_give_every_step_of_a_window_its_samples_own_goal(agent, window):
    obs = torch.zeros(3, window, 10)  # [B, n, obs_dim]
    goal = torch.arange(9, dtype=torch.float32).view(3, 3)  # [B, goal_dim], sample b's goal
    x = agent.inputs(obs, goal)  # [B, n, obs_dim + goal_dim]
    for b in range(3):
        for i in range(window):
            torch.testing.assert_close(x[b, i, 10:], agent.goal_norm(goal[b]))
