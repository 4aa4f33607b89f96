"""MMHER: the model-based target (Eq. A6, A7), its world model, and the obs-to-goal map it uses."""

import numpy as np
import pytest
import torch

from gcrl_bench import envs
from gcrl_bench.baselines.agents.her import HER, her_target
from gcrl_bench.baselines.agents.mmher import (
    MMHER,
    imagined_return,
    mmher_target,
    observation_reward,
)
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.baselines.normalizer import RunningNormalizer
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.world_model import WorldModel
from gcrl_bench.envs.spec import GoalSlice

GAMMA = 0.9


class PointEnv:
    """A deterministic 2-D point: s' = s + a, reward 0 within 0.5 of the goal, else -1."""

    @staticmethod
    def step(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        return s + a

    @staticmethod
    def reward(achieved: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return np.where(np.abs(achieved - goal).max(-1) < 0.5, 0.0, -1.0).astype(np.float32)

    @staticmethod
    def policy(s: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Steps of at most 1 per axis toward the goal."""
        return np.clip(g - s, -1.0, 1.0)

    @staticmethod
    def value(s: np.ndarray, g: np.ndarray) -> np.ndarray:
        """A stand-in for Q'(s, g): minus the L1 distance to the goal."""
        return -np.abs(s - g).sum(-1)


def torch_fn(fn):
    return lambda *args: torch.as_tensor(fn(*(x.numpy() for x in args)), dtype=torch.float32)


def point_batch():
    """Five transitions into s_{t+1} at various distances from the goal g = (0, 0)."""
    s_1 = torch.tensor([[0.2, 0.0], [1.5, 0.0], [2.5, -1.0], [4.0, 3.0], [-6.0, 0.5]])
    goal = torch.zeros(5, 2)
    r_0 = torch.as_tensor(PointEnv.reward(s_1.numpy(), goal.numpy()))
    return Batch(
        obs=torch.zeros(5, 2),
        action=torch.zeros(5, 2),
        goal=goal,
        rewards=r_0[:, None],
        next_obs=s_1[:, None],
        actions=torch.zeros(5, 1, 2),
        log_mu=torch.zeros(5, 1),
        steps_left=torch.full((5,), 10),
        goal_offset=torch.zeros(5, dtype=torch.long),
    )


def on_policy_return_by_hand(s_1, g, r_0, n):
    """r_0 + sum_{i=1..n-1} gamma^i r(s_{t+1+i}, g) + gamma^n Q'(s_{t+n}), stepping the true env."""
    s, y = s_1.copy(), r_0
    for i in range(1, n):
        s = PointEnv.step(s, PointEnv.policy(s, g))
        y += GAMMA**i * PointEnv.reward(s, g)
    return y + GAMMA**n * PointEnv.value(s, g)


def targets(batch, n, alpha=None):
    pieces = dict(
        model=torch_fn(PointEnv.step),
        policy=torch_fn(PointEnv.policy),
        q_next=torch_fn(PointEnv.value),
        reward=observation_reward(GoalSlice(0, 2), PointEnv.reward),
        gamma=GAMMA,
        n=n,
    )
    if alpha is None:
        return imagined_return(batch, **pieces)
    return mmher_target(batch, **pieces, alpha=alpha)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_with_the_true_dynamics_the_model_target_is_the_on_policy_n_step_return(n):
    batch = point_batch()
    y_M = targets(batch, n)
    expected = [
        on_policy_return_by_hand(s_1, g, r_0, n)
        for s_1, g, r_0 in zip(
            batch.next_obs[:, 0].numpy(),
            batch.goal.numpy(),
            batch.rewards[:, 0].numpy(),
            strict=True,
        )
    ]
    np.testing.assert_allclose(y_M.numpy(), expected, rtol=1e-6)


def test_on_policy_return_by_hand_for_one_path():
    # s_{t+1} = (2.5, -1): r_0 = -1, then (1.5, 0) r = -1, (0.5, 0) r = -1, (0, 0) r = 0;
    # Q'(0, 0) = 0
    batch = point_batch()
    y_M = targets(batch, n=4)[2].item()
    assert y_M == pytest.approx(-1 - GAMMA - GAMMA**2 + 0 + GAMMA**4 * 0.0)


def test_mixture_with_hers_target_eq_a7():
    batch = point_batch()
    y_1 = her_target(batch, torch_fn(PointEnv.value), GAMMA)
    torch.testing.assert_close(
        targets(batch, n=3, alpha=0.0), y_1, rtol=0, atol=0
    )  # alpha = 0: HER
    y = targets(batch, n=3, alpha=0.5)
    torch.testing.assert_close(y, (0.5 * targets(batch, n=3) + y_1) / 1.5)


def test_world_model_loss_falls_on_a_fixed_dataset():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(512, 4)).astype(np.float32) * [1.0, 2.0, 0.1, 5.0]
    action = rng.uniform(-1, 1, size=(512, 2)).astype(np.float32)
    next_obs = obs + 0.1 * np.concatenate(
        [action, action[:, :1] * obs[:, :1], np.ones((512, 1))], -1
    )
    norm = RunningNormalizer(4)
    norm.update(np.concatenate([obs, next_obs]))
    model = WorldModel(
        norm, obs_dim=4, action_dim=2, hidden_size=64, hidden_layers=3
    )  # small, for speed
    optim = torch.optim.Adam(model.parameters(), lr=1e-3)
    s, a, s_next = (torch.as_tensor(x, dtype=torch.float32) for x in (obs, action, next_obs))
    losses = []
    for _ in range(200):
        loss = model.loss(s, a, s_next)
        optim.zero_grad()
        loss.backward()
        optim.step()
        losses.append(loss.item())
    assert losses[-1] < 0.2 * losses[0]
    # the prediction is s + sigma_s * (predicted normalized delta), so its error is the L1 loss's
    with torch.no_grad():
        error = ((model(s, a) - s_next) / norm.std).abs().mean().item()
    assert error == pytest.approx(model.loss(s, a, s_next).item(), rel=1e-4)


@pytest.mark.parametrize("task", envs.tasks())
def test_obs_to_goal_gives_the_envs_achieved_goals_and_rewards_on_tensors(task):
    """MMHER maps imagined torch observations [B, k, obs_dim] to achieved goals, then rewards."""
    spec = envs.task_spec(task)
    env = envs.make(task, seed=0)
    rng = np.random.default_rng(0)
    first, _ = env.reset()
    observations, achieved, rewards = [], [], []
    for _ in range(4):
        action = (
            int(rng.integers(spec.action_dim))
            if spec.discrete
            else rng.uniform(-1, 1, spec.action_dim)
        )
        obs, reward, *_ = env.step(action)
        observations.append(obs["observation"])
        achieved.append(obs["achieved_goal"])
        rewards.append(reward)
    env.close()
    obs = torch.as_tensor(np.stack(observations), dtype=torch.float32)[
        None
    ]  # [1, 4, obs_dim], as replayed
    expected = torch.as_tensor(np.stack(achieved), dtype=torch.float32)[None]  # [1, 4, goal_dim]
    torch.testing.assert_close(spec.obs_to_goal(obs), expected, rtol=0, atol=0)
    goal = torch.as_tensor(first["desired_goal"], dtype=torch.float32)[None]  # [1, goal_dim]
    reward = observation_reward(spec.obs_to_goal, env.compute_reward)(obs, goal)
    np.testing.assert_array_equal(reward.numpy()[0], rewards)


@pytest.fixture
def agent():
    config = MMHER.Config(batch_size=32, model_batch_size=16, model_warmup=7, model_hidden_layers=2)
    agent = MMHER(envs.task_spec("FetchReach"), config, seed=0)
    rng = np.random.default_rng(0)
    E, T = 3, agent.spec.horizon
    obs = np.cumsum(rng.normal(scale=0.01, size=(E, T + 1, 10)), axis=1).astype(np.float32)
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


def test_model_warms_up_once_then_trains_with_every_update(agent):
    stats = agent.train(3)
    assert agent.model_updates == 7 + 3 and np.isfinite(stats["model_loss"])
    agent.train(2)
    assert agent.model_updates == 7 + 3 + 2


def test_save_and_load_carry_the_model(agent):
    agent.train(2)
    clone = MMHER(agent.spec, agent.config, seed=1)
    clone.load_state_dict(agent.state_dict())
    assert clone.model_updates == agent.model_updates
    batch = agent.sample()
    with torch.no_grad():  # as targets always are
        torch.testing.assert_close(
            clone.model(batch.obs, batch.action), agent.model(batch.obs, batch.action)
        )
        torch.testing.assert_close(clone.target(batch), agent.target(batch))


def test_with_one_step_mmher_is_her():
    spec = envs.task_spec("FetchReach")
    her = HER(spec, HER.Config(batch_size=32), seed=0)
    mmher = MMHER(
        spec, MMHER.Config(batch_size=32, n_steps=1), seed=0
    )  # same seed: same actor and critics
    episodes = Episodes(
        obs=np.zeros((1, 51, 10), np.float32) + np.linspace(0, 1, 51)[None, :, None],
        achieved_goals=np.zeros((1, 51, 3), np.float32),
        goal=np.ones((1, 3), np.float32),
        actions=np.zeros((1, 50, 4), np.float32),
        log_mu=np.zeros((1, 50), np.float32),
    )
    her.store(episodes)
    mmher.store(episodes)
    batch = her.sample()
    torch.testing.assert_close(
        mmher.clipped_target(batch), her.clipped_target(batch)
    )  # (0.5 y + y) / 1.5
