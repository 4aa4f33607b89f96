"""The multi-step targets on tiny hand-made episodes, their edge cases, and the agents using them.

The episodes have T = 4 steps and states s_0..s_4 whose id k is stored in the observation; the
stub critic reads it: Q'(s_k) = V[k], Q'(s_k, a_k) = QA[k], log pi(a_k | s_k) = LOG_PI[k].
With gamma = 0.5 and lam = 0.5 every expected target below is worked out by hand.
"""

import math

import numpy as np
import pytest
import torch

from gcrl_bench.baselines.agents.her import her_target
from gcrl_bench.baselines.agents.is_mher import clipped_gaussian_log_prob, is_mher_target
from gcrl_bench.baselines.agents.mher import mher_target
from gcrl_bench.baselines.agents.mher_lambda import mher_lambda_target
from gcrl_bench.baselines.agents.tmher_lambda import tmher_lambda_target
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import truncated_length
from gcrl_bench.envs import make, task_spec
from gcrl_bench.run.collect import collect
from gcrl_bench.run.plugins import builtin_agents

GAMMA, LAM, T = 0.5, 0.5, 4
V = torch.tensor([100.0, -4.0, -2.0, -1.0, -8.0])  # Q'(s_k); s_0 is never bootstrapped
QA = torch.tensor([100.0, -3.0, -6.0, -5.0, -7.0])  # Q'(s_k, a_k), the stored action
LOG_MU = math.log(0.25)  # every stored action: mu(a_k | s_k) = 0.25
LOG_PI = torch.log(torch.tensor([1.0, 0.5, 0.125, 0.2, 1.0]))  # pi / mu = 2, 0.5, 0.8 at s_1..s_3

NEVER = [-1.0, -1.0, -1.0, -1.0]  # r(ag_k, g) for k = 1..4: g never reached
PASSES = [-1.0, 0.0, -1.0, -1.0]  # g reached at s_2, then left
LAST = [-1.0, -1.0, 0.0, -1.0]  # g reached at s_3


def q_next(obs, goal):
    return V[obs[..., 0].long()]


def q_taken(obs, goal, action):
    return QA[obs[..., 0].long()]


def log_pi(obs, goal, action):
    return LOG_PI[obs[..., 0].long()]


def window(episode_rewards, t, n):
    """The transition at step t with its n-step window, laid out as the sampler lays it out."""
    i = np.arange(n)
    inside = t + i < T
    step = np.minimum(t + i, T - 1)  # a_{t+i}, clamped
    obs = torch.zeros(1, 3)
    obs[0, 0] = t
    next_obs = torch.zeros(1, n, 3)
    next_obs[0, :, 0] = torch.as_tensor(step + 1, dtype=torch.float32)  # s_{t+i+1}
    rewards = np.where(inside, np.take(episode_rewards, step), 0.0)  # r_i, 0 past the end
    return Batch(
        obs=obs,
        action=torch.zeros(1, 2),
        goal=torch.zeros(1, 2),
        rewards=torch.tensor(rewards, dtype=torch.float32)[None],
        next_obs=next_obs,
        actions=torch.zeros(1, n, 2),
        log_mu=torch.full((1, n), LOG_MU),
        steps_left=torch.tensor([T - t]),
        goal_offset=torch.zeros(1, dtype=torch.long),
    )


def concat(batches):
    return Batch(*(torch.cat(fields) for fields in zip(*batches, strict=True)))


def mix(*y):
    """lam-weighted mean of y^(1), y^(2), y^(3) with lam = 0.5: weights 0.5, 0.25, 0.125."""
    return (0.5 * y[0] + 0.25 * y[1] + 0.125 * y[2]) / 0.875


# -- MHER (Eq. A4) ------------------------------------------------------------------------------
def test_mher_inside_the_episode():
    # -1 + 0.5 * -1 + 0.25 * -1 + 0.125 * Q'(s_3) = -1.75 - 0.125
    assert mher_target(window(NEVER, 0, 3), q_next, GAMMA).item() == -1.875


def test_mher_window_cut_at_the_episode_end():
    # t = 2: two steps left, so y^(2) = -1 + 0.5 * -1 + 0.25 * Q'(s_4) = -1.5 - 2
    assert mher_target(window(NEVER, 2, 3), q_next, GAMMA).item() == -3.5
    # t = 3: one step left, y^(1) = -1 + 0.5 * Q'(s_4)
    assert mher_target(window(NEVER, 3, 3), q_next, GAMMA).item() == -5.0


def test_mher_is_not_truncated_when_the_goal_is_reached_mid_window():
    # -1 + 0.5 * 0 + 0.25 * -1 + 0.125 * Q'(s_3)
    assert mher_target(window(PASSES, 0, 3), q_next, GAMMA).item() == -1.375


def test_mher_evaluates_the_critic_once_per_transition():
    calls = []

    def counting(obs, goal):
        calls.append(obs.shape)
        return q_next(obs, goal)

    mher_target(concat([window(NEVER, 0, 3), window(NEVER, 2, 3)]), counting, GAMMA)
    assert calls == [torch.Size([2, 3])]  # one state s_{t+h} per transition


# -- MHER(lambda) (Eq. A5) ----------------------------------------------------------------------
def test_mher_lambda_inside_the_episode():
    # y^(1) = -1 + 0.5 * -4 = -3; y^(2) = -1.5 + 0.25 * -2 = -2; y^(3) = -1.875
    y = mher_lambda_target(window(NEVER, 0, 3), q_next, GAMMA, LAM).item()
    assert y == pytest.approx(mix(-3.0, -2.0, -1.875))


def test_mher_lambda_repeats_the_last_target_past_the_episode_end():
    # t = 2: y^(1) = -1 + 0.5 * Q'(s_3) = -1.5; y^(2) = -3.5; y^(3) = y^(2)
    y = mher_lambda_target(window(NEVER, 2, 3), q_next, GAMMA, LAM).item()
    assert y == pytest.approx(mix(-1.5, -3.5, -3.5))


def test_mher_lambda_tends_to_the_one_step_target_as_lambda_goes_to_0():
    batch = window(NEVER, 0, 3)
    assert mher_lambda_target(batch, q_next, GAMMA, 0.0).item() == -3.0  # y^(1)
    assert mher_lambda_target(batch, q_next, GAMMA, 1e-6).item() == pytest.approx(-3.0, abs=1e-5)


# -- truncation: TMHER(lambda) (Eq. A13) ----------------------------------------------------------
def test_truncated_length():
    rewards = torch.tensor(
        [
            [-1.0, -1.0, -1.0],  # never reached
            [-1.0, 0.0, -1.0],  # reached at i = 1
            [0.0, 0.0, -1.0],  # reached at once
            [-1.0, 0.0, 0.0],  # one step left: the padding never counts
        ]
    )
    h = torch.tensor([3, 3, 3, 1])
    assert truncated_length(rewards, h).tolist() == [3, 2, 1, 1]


def test_truncation_changes_the_target_when_the_goal_is_reached_mid_window():
    # g first reached at s_2: y^(1) = -3; y^(2) = -1 + 0 + 0.25 * Q'(s_2) = -1.5; y^(3) = y^(2)
    batch = window(PASSES, 0, 3)
    truncated = tmher_lambda_target(batch, q_next, GAMMA, LAM).item()
    assert truncated == pytest.approx(mix(-3.0, -1.5, -1.5))
    # MHER(lambda) keeps going: y^(3) = -1 + 0 - 0.25 + 0.125 * Q'(s_3) = -1.375
    untruncated = mher_lambda_target(batch, q_next, GAMMA, LAM).item()
    assert untruncated == pytest.approx(mix(-3.0, -1.5, -1.375))


def test_truncation_at_the_first_step_is_the_one_step_target():
    # t = 1: r_0 = r(ag_2, g) = 0, so every y^(j) = 0 + 0.5 * Q'(s_2)
    y = tmher_lambda_target(window(PASSES, 1, 3), q_next, GAMMA, LAM).item()
    assert y == pytest.approx(-1.0)


def test_truncation_changes_nothing_when_the_goal_is_not_reached_early():
    # LAST: g reached at the window's last step; (NEVER, 2): the window runs past the end
    batch = concat([window(NEVER, 0, 3), window(LAST, 0, 3), window(NEVER, 2, 3)])
    y = tmher_lambda_target(batch, q_next, GAMMA, LAM)
    torch.testing.assert_close(y, mher_lambda_target(batch, q_next, GAMMA, LAM))
    assert y[2].item() == pytest.approx(mix(-1.5, -3.5, -3.5))


# -- IS-MHER: Retrace(lambda) (Eq. A9) ----------------------------------------------------------
def test_is_mher_by_hand_with_ratios_clipped_at_1():
    # c_1 = 0.5 * min(1, 2) = 0.5 (not 1); c_2 = 0.5 * min(1, 0.5) = 0.25; c_3 = 0
    # [-1 + 0.5 * -4 - 0.5 * 0.5 * -3] = -2.25
    # + 0.5 * 0.5 * [-1 + 0.5 * -2 - 0.5 * 0.25 * -6] = 0.25 * -1.25 = -0.3125
    # + 0.25 * 0.5 * 0.25 * [-1 + 0.5 * -1] = 0.03125 * -1.5 = -0.046875
    y = is_mher_target(window(NEVER, 0, 3), q_next, q_taken, log_pi, GAMMA, LAM).item()
    assert y == pytest.approx(-2.609375)


def test_is_mher_trace_stops_at_the_episode_end():
    # t = 2, two steps left: c_1 = 0.5 * min(1, 0.8) = 0.4 at s_3, c_2 = 0 (the cut)
    # [-1 + 0.5 * -1 - 0.5 * 0.4 * -5] + 0.5 * 0.4 * [-1 + 0.5 * -8] = -0.5 - 1
    y = is_mher_target(window(NEVER, 2, 3), q_next, q_taken, log_pi, GAMMA, LAM).item()
    assert y == pytest.approx(-1.5)


def test_is_mher_with_full_traces_on_policy_is_mher():
    # c_i = 1 (lam = 1, pi >= mu) and Q'(s, a) = Q'(s): the corrections telescope to Eq. A4
    def pi_at_least_mu(obs, goal, action):
        return torch.zeros(obs.shape[:-1])

    def taken_is_greedy(obs, goal, action):
        return q_next(obs, goal)

    batch = concat([window(NEVER, 0, 3), window(PASSES, 0, 3), window(NEVER, 2, 3)])
    y = is_mher_target(batch, q_next, taken_is_greedy, pi_at_least_mu, GAMMA, 1.0)
    torch.testing.assert_close(y, mher_target(batch, q_next, GAMMA))


def test_is_mher_with_lambda_0_is_the_one_step_target():
    batch = concat([window(NEVER, 0, 3), window(PASSES, 1, 3)])
    y = is_mher_target(batch, q_next, q_taken, log_pi, GAMMA, 0.0)
    torch.testing.assert_close(y, her_target(batch, q_next, GAMMA))  # [-3, -1]


def test_clipped_gaussian_density():
    mean = torch.tensor([0.1, -0.2])
    inside = torch.tensor([0.3, -0.6])  # noise 0.2, -0.4: inside the clip of 0.5
    log_normalizer = math.log(0.2 * math.sqrt(2 * math.pi))
    expected = (-0.5 * 1.0**2 - log_normalizer) + (-0.5 * 2.0**2 - log_normalizer)  # z = 1, -2
    assert clipped_gaussian_log_prob(inside, mean, 0.2, 0.5).item() == pytest.approx(expected)
    outside = torch.tensor([0.3, 0.35])  # noise 0.55 > 0.5 in the second dimension
    assert clipped_gaussian_log_prob(outside, mean, 0.2, 0.5).item() == -math.inf


# -- properties every target has ------------------------------------------------------------------
TARGETS = {
    "mher": lambda batch: mher_target(batch, q_next, GAMMA),
    "mher-lambda": lambda batch: mher_lambda_target(batch, q_next, GAMMA, LAM),
    "tmher-lambda": lambda batch: tmher_lambda_target(batch, q_next, GAMMA, LAM),
    "is-mher": lambda batch: is_mher_target(batch, q_next, q_taken, log_pi, GAMMA, LAM),
}


def random_batch(n, size=40, seed=0):
    """Windows from random episodes of the T = 4 step layout above, at random steps t."""
    rng = np.random.default_rng(seed)
    episodes = -(rng.random((size, T)) < 0.6).astype(float)  # rewards of 0 (g reached) or -1
    return concat([window(rewards, int(rng.integers(T)), n) for rewards in episodes])


@pytest.mark.parametrize("name", TARGETS)
def test_one_step_windows_give_her_target(name):
    batch = random_batch(n=1)
    torch.testing.assert_close(TARGETS[name](batch), her_target(batch, q_next, GAMMA))


@pytest.mark.parametrize("name", TARGETS)
def test_batched_targets_equal_one_transition_at_a_time(name):
    batch = random_batch(n=3, seed=1)
    rows = [Batch(*(field[b : b + 1] for field in batch)) for b in range(len(batch.obs))]
    one_at_a_time = torch.cat([TARGETS[name](row) for row in rows])
    torch.testing.assert_close(TARGETS[name](batch), one_at_a_time)


# -- the agents ------------------------------------------------------------------------------------
AGENTS = builtin_agents()
MULTI_STEP = ["mher", "mher-lambda", "is-mher", "tmher-lambda", "qr-mher", "br-mher"]


@pytest.fixture(scope="module", params=["GridEmpty25", "FetchReach"])
def episodes(request):
    """A random and an exploring episode of the task, collected once for every agent."""
    env = make(request.param, seed=0)
    collector = AGENTS["her"](env.task, AGENTS["her"].Config(), seed=0)
    return env.task, [collect([env], collector, mode).episodes for mode in ("random", "explore")]


@pytest.mark.parametrize("name", MULTI_STEP)
def test_agent_trains_with_finite_losses(name, episodes):
    spec, stored = episodes
    Agent = AGENTS[name]
    agent = Agent(spec, Agent.Config(batch_size=32), seed=0)
    assert agent.config.n_steps == 3 and getattr(agent.config, "lam", 0.7) == 0.7  # the study's
    for episode in stored:
        agent.store(episode)
    batch = agent.sample()
    assert batch.rewards.shape == (32, 3)
    assert torch.isfinite(agent.clipped_target(batch)).all()
    stats = agent.train(2)
    assert {"critic_loss", "actor_loss"} <= set(stats)
    assert all(math.isfinite(value) for value in stats.values())


def synthetic_agents(names, n_steps, spec_name="FetchReach"):
    """Agents of the same seed (so the same networks) over the same random episodes."""
    spec = task_spec(spec_name)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(3, spec.horizon + 1, spec.obs_dim)).astype(np.float32)
    episodes = Episodes(
        obs=obs,
        achieved_goals=obs[..., : spec.goal_dim],
        goal=obs[:, -1, : spec.goal_dim],
        actions=rng.uniform(-1, 1, (3, spec.horizon, spec.action_dim)).astype(np.float32),
        log_mu=np.full((3, spec.horizon), -1.0, np.float32),
    )
    agents = []
    for name in names:
        agent = AGENTS[name](spec, AGENTS[name].Config(batch_size=64, n_steps=n_steps), seed=0)
        agent.store(episodes)
        agents.append(agent)
    return agents


def test_every_agent_with_one_step_windows_has_her_target():
    her, *others = synthetic_agents(["her", *MULTI_STEP], n_steps=1)
    batch = her.sample()
    for agent in others:
        y, expected = agent.clipped_target(batch), her.clipped_target(batch)
        torch.testing.assert_close(y, expected, msg=agent.name)


def test_qr_and_br_use_the_asymmetric_loss_and_the_others_huber():
    q, y = torch.zeros(2), torch.tensor([4.0, -4.0])
    for agent in synthetic_agents(MULTI_STEP, n_steps=3):
        # Huber at |u| = 4 < 10: u^2 / 2 = 8 for each error, weighted 0.75 / 0.25 by QR and BR
        expected = (0.75 * 8 + 0.25 * 8) / 2 if agent.name in ("qr-mher", "br-mher") else 8.0
        assert agent.critic_loss(q, y).item() == pytest.approx(expected), agent.name


def test_is_mher_pi_is_the_target_actor_with_clipped_noise():
    (agent,) = synthetic_agents(["is-mher"], n_steps=3)
    obs, goal = torch.randn(5, 2, agent.spec.obs_dim), torch.randn(5, agent.spec.goal_dim)
    with torch.no_grad():
        mean = agent.actor_target(agent.inputs(obs, goal[:, None]))  # [5, 2, 4]
        at_mean = agent.target_log_prob(obs, goal, mean)
        far = agent.target_log_prob(obs, goal, mean + 0.6)
    peak = -4 * math.log(0.2 * math.sqrt(2 * math.pi))  # 4 action dimensions, noise 0
    np.testing.assert_allclose(at_mean.numpy(), peak, rtol=1e-6)
    assert torch.all(far == -math.inf)


def test_is_mher_pi_on_the_grid_is_the_target_softmax():
    (agent,) = synthetic_agents(["is-mher"], n_steps=3, spec_name="GridEmpty25")
    obs, goal = torch.randn(4, 1, 2), torch.randn(4, 2)
    actions = torch.eye(5)[torch.tensor([0, 1, 3, 4])][:, None]  # [4, 1, 5] one-hot
    with torch.no_grad():
        log_p = torch.log_softmax(agent.actor_target.logits(agent.inputs(obs, goal[:, None])), -1)
        expected = (log_p * actions).sum(-1)
        torch.testing.assert_close(agent.target_log_prob(obs, goal, actions), expected)
