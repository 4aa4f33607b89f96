"""ISB and TSB on hand-made episodes."""

import dataclasses

import numpy as np
import pytest

from gcrl_bench import envs
from gcrl_bench.baselines.agent import Agent, AgentConfig
from gcrl_bench.envs.grid import ACTION_NAMES, DOWN, LEFT, RIGHT, STAY, UP
from gcrl_bench.run.bias import SUMMARY_KEYS, bias_summary, shifting_bias, shooting_bias
from gcrl_bench.run.budgets import get_budget
from gcrl_bench.run.trainer import Trainer

GAMMA = 0.5


def test_shooting_bias_by_hand():
    q = np.array([[-1.0, -0.8, -0.5, -0.2]])  # Q_0..Q_3, L = 3
    rewards = np.array([[-1.0, -1.0, 0.0]])
    # Q_0 - (r_0 + g r_1 + g^2 r_2 + g^3 Q_3) = -1 - (-1 - 0.5 + 0 + 0.125 * -0.2) = 0.525
    np.testing.assert_allclose(shooting_bias(q, rewards, GAMMA), [0.525])


def test_shifting_bias_by_hand():
    q = np.array([[-1.0, -0.8, -0.5, -0.2], [-2.0, -2.0, -2.0, -1.5]])
    rewards = np.array([[-1.0, -1.0, 0.0], [-1.0, -1.0, -1.0]])
    # Q_L - r_{L-1} / (1 - g): -0.2 - 0 = -0.2 ; -1.5 - (-1 / 0.5) = 0.5
    np.testing.assert_allclose(shifting_bias(q, rewards, GAMMA), [-0.2, 0.5])


def test_summary_splits_successes_and_failures():
    q = np.array([[-1.0, -0.8, -0.5, -0.2], [-2.0, -2.0, -2.0, -1.5]])
    rewards = np.array([[-1.0, -1.0, 0.0], [-1.0, -1.0, -1.0]])
    summary = bias_summary(q, rewards, np.array([1.0, 0.0]), GAMMA)
    isb_failure = -2.0 - (-1 - 0.5 - 0.25 + 0.125 * -1.5)  # -0.0625
    assert summary["isb_success"] == pytest.approx(0.525)
    assert summary["isb_failure"] == pytest.approx(isb_failure)
    assert summary["isb"] == pytest.approx((0.525 + isb_failure) / 2)
    assert summary["isb_abs"] == pytest.approx((0.525 + abs(isb_failure)) / 2)
    assert summary["tsb"] == pytest.approx(0.15) and summary["tsb_abs"] == pytest.approx(0.35)
    none_failed = bias_summary(q[:1], rewards[:1], np.array([1.0]), GAMMA)
    assert none_failed["tsb_failure"] is None and none_failed["tsb_abs_failure"] is None
    assert sorted(summary) == sorted(SUMMARY_KEYS)  # the names a submission's schema allows


class _WalkOrStay(Agent):
    """A grid agent of known episodes: it walks straight to goals in even columns, one cell a
    step, and stays put below the others. Its critic says Q(s, g) = -|s - g|_1."""

    name = "walk-or-stay"

    def act(self, obs, goal, mode):
        dx, dy = (goal - obs).T  # [E] each
        walks = goal[:, 0] % 2 == 0
        move = np.select(
            [~walks, dx > 0, dx < 0, dy > 0, dy < 0], [STAY, RIGHT, LEFT, DOWN, UP], STAY
        )
        return np.eye(len(ACTION_NAMES), dtype=np.float32)[move], np.zeros(len(obs), np.float32)

    def q_value(self, obs, goal):
        self.seen = (obs, goal)  # [n, T+1, 2] each
        return -np.abs(obs - goal).sum(-1)  # [n, T+1]

    def store(self, episodes):
        pass

    def train(self, batches):
        return {}

    def state_dict(self):
        return {}

    def load_state_dict(self, state):
        pass


def test_the_trainers_test_episodes_give_isb_tsb_and_success_as_computed_by_hand():
    spec = envs.task_spec("GridEmpty25")
    T, gamma = spec.horizon, spec.gamma  # 75, 1 - 1/75
    agent = _WalkOrStay(spec, AgentConfig(), seed=0)
    budget = dataclasses.replace(get_budget("smoke"), test_episodes=14)  # 12 copies: two rounds
    success, bias = Trainer(agent, budget, seed=3).test()
    obs, goal = agent.seen
    assert obs.shape == (14, T + 1, 2)
    d = np.abs(obs[:, 0] - goal[:, 0]).sum(-1)  # [n] start-to-goal distance, at least 1
    walks = goal[:, 0, 0] % 2 == 0
    # a walker reaches the goal at step d and stays: r_t = -1 for t < d - 1, then 0, Q_T = 0
    isb_walk = -d + (1 - gamma ** (d - 1)) / (1 - gamma)
    # a stayer never gets there: r_t = -1 throughout and Q_t = -d at every t
    isb_stay = -d * (1 - gamma**T) + (1 - gamma**T) / (1 - gamma)
    isb = np.where(walks, isb_walk, isb_stay)
    tsb = np.where(walks, 0.0, -d + T)
    assert 0 < walks.sum() < 14  # both splits are there
    assert success == pytest.approx(walks.mean())
    assert bias["isb"] == pytest.approx(isb.mean(), rel=1e-5)
    assert bias["tsb"] == pytest.approx(tsb.mean(), rel=1e-5)
    assert bias["isb_success"] == pytest.approx(isb[walks].mean(), rel=1e-5)
    assert bias["tsb_failure"] == pytest.approx(tsb[~walks].mean(), rel=1e-5)
