"""Whole episodes from E env copies in lockstep, with one batched policy call per step."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from gcrl_bench.baselines.agent import ActMode, Agent
from gcrl_bench.baselines.buffer import Episodes
from gcrl_bench.envs import GoalTask


class Rollout(NamedTuple):
    episodes: Episodes
    rewards: np.ndarray  # [E, T], the env's rewards for the desired goal
    success: np.ndarray  # [E], is_success at the last step


def collect(envs: list[GoalTask], agent: Agent, mode: ActMode) -> Rollout:
    """Runs one episode in each env. Every task has a fixed horizon, so all finish together."""
    spec = envs[0].task
    T, E = spec.horizon, len(envs)
    obs = np.zeros((E, T + 1, spec.obs_dim), np.float32)
    achieved = np.zeros((E, T + 1, spec.goal_dim), np.float32)
    actions = np.zeros((E, T, spec.action_dim), np.float32)
    log_mu = np.zeros((E, T), np.float32)
    rewards = np.zeros((E, T), np.float32)
    success = np.zeros(E, np.float32)

    first = [env.reset()[0] for env in envs]
    goal = np.stack([o["desired_goal"] for o in first]).astype(np.float32)
    obs[:, 0] = [o["observation"] for o in first]
    achieved[:, 0] = [o["achieved_goal"] for o in first]
    for t in range(T):
        actions[:, t], log_mu[:, t] = agent.act(obs[:, t], goal, mode)
        env_actions = actions[:, t].argmax(-1) if spec.discrete else actions[:, t]
        for e, env in enumerate(envs):
            o, rewards[e, t], _, truncated, info = env.step(env_actions[e])
            obs[e, t + 1], achieved[e, t + 1] = o["observation"], o["achieved_goal"]
            if t == T - 1:
                assert truncated, "a GoalTask truncates at its horizon"
                success[e] = info["is_success"]
    return Rollout(Episodes(obs, achieved, goal, actions, log_mu), rewards, success)
