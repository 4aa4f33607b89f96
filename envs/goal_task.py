"""GoalTask: the one interface every gcrl-bench task honours."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import EzPickle

from gcrl_bench.envs.spec import TaskSpec, check_seed


class GoalTask(gym.Wrapper):
    """Wraps a raw goal env so that it behaves like every other task of the suite.

    - observations are Dicts of float arrays `observation`, `achieved_goal`, `desired_goal`;
    - `compute_reward(achieved_goal, desired_goal, info)` works on any leading batch shape and
      returns float32 sparse rewards (0 on success, -1 otherwise; a goal with a NaN or infinite
      component is never reached);
    - `info["is_success"]` is a float after every reset and step and agrees with the reward;
    - episodes never terminate early and are truncated after exactly `spec.horizon` steps;
    - actions are checked: a wrong shape, a NaN or infinite component or an out-of-range discrete
      action raises ValueError, and a step or a render before the first reset RuntimeError;
    - `make(name, seed=s)` seeds the first reset and the action space; seeds, there and in
      `reset`, are whole numbers of at least 0, numpy's included;
    - `spec` is the task's Gymnasium registration (max_episode_steps its horizon), so that
      `gym.make(env.spec)` builds the task again;
    - the env's spaces are the sizes its TaskSpec gives, or it is refused when made.
    """

    def __init__(
        self,
        env: gym.Env,
        spec: TaskSpec,
        seed: int | None = None,
        raw_kwargs: dict[str, Any] | None = None,  # what `env` was built with, for `self.spec`
        registered: bool = False,  # `spec` is the task table's own, under its Gymnasium id
    ):
        super().__init__(env)
        _check_spaces(env, spec)
        self.task = spec
        self._raw_kwargs = dict(raw_kwargs or {})
        self._registered = registered
        self._goal_env = env.unwrapped
        self._elapsed = 0
        self._was_reset = False
        self._pending_seed = seed
        if seed is not None:
            self.action_space.seed(seed)

    def __setstate__(self, state: dict[str, Any]) -> None:
        """A copy (deepcopy, pickle). An env that pickles by its constructor arguments, as
        gymnasium-robotics' do, comes back new, so the copy must be reset before it steps."""
        self.__dict__.update(state)
        if isinstance(self._goal_env, EzPickle):
            self._was_reset, self._elapsed = False, 0

    # -- episode -------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = check_seed(self.task.name, seed)
        if seed is None and self._pending_seed is not None:
            seed = self._pending_seed
        self._pending_seed = None
        obs, info = self.env.reset(seed=seed, options=options)
        self._elapsed = 0
        self._was_reset = True
        if "is_success" not in info:  # Fetch and Hand say it only after a step
            reward = self.compute_reward(obs["achieved_goal"], obs["desired_goal"])
            info["is_success"] = float(reward == 0)
        info["is_success"] = float(info["is_success"])
        return obs, info

    def step(self, action):
        if not self._was_reset:
            raise RuntimeError(f"{self.task.name}: call reset() before the first step()")
        action = self._check_action(action)
        obs, reward, _terminated, truncated, info = self.env.step(action)
        self._elapsed += 1
        info["is_success"] = float(info["is_success"])
        truncated = bool(truncated) or self._elapsed >= self.task.horizon
        return obs, float(reward) + 0.0, False, truncated, info

    def render(self):
        if not self._was_reset:  # Fetch and Hand would fail inside their renderer, unexplained
            raise RuntimeError(f"{self.task.name}: call reset() before render()")
        return self.env.render()

    @property
    def spec(self) -> EnvSpec | None:
        """The task's registration `gcrl_bench/<Task>-v0` with the kwargs the env was built with;
        None for a task that is not registered, such as `grid_task(9)`, or a variant of one."""
        registered = gym.registry.get(self.task.gym_id)
        if registered is None or not self._registered:
            return None
        return dataclasses.replace(registered, kwargs={**registered.kwargs, **self._raw_kwargs})

    # -- rewards -------------------------------------------------------------------------------
    def compute_reward(self, achieved_goal, desired_goal, info: Any = None) -> np.ndarray:
        """Sparse reward r(ag, g) in {-1, 0}, float32, over any batch shape [..., goal_dim]."""
        achieved_goal = np.asarray(achieved_goal, dtype=np.float64)
        desired_goal = np.asarray(desired_goal, dtype=np.float64)
        achieved_goal, desired_goal = np.broadcast_arrays(achieved_goal, desired_goal)
        batch_shape = achieved_goal.shape[:-1]
        goal_dim = self.task.goal_dim
        if achieved_goal.shape[-1] != goal_dim:
            raise ValueError(
                f"{self.task.name}: goals have {goal_dim} components, "
                f"got shape {achieved_goal.shape}"
            )
        # Some underlying envs (Hand's quaternion maths) only accept [batch, goal_dim].
        flat = self._goal_env.compute_reward(
            achieved_goal.reshape(-1, goal_dim), desired_goal.reshape(-1, goal_dim), None
        )
        rewards = np.asarray(flat, dtype=np.float32).reshape(batch_shape)
        # Fetch and HandReach compare a distance with a threshold, which a NaN passes
        finite = np.isfinite(achieved_goal).all(axis=-1) & np.isfinite(desired_goal).all(axis=-1)
        # + 0 turns gymnasium-robotics' -0.0 on success (it negates the failures) into 0.0
        return np.where(finite, rewards, np.float32(-1)) + np.float32(0)

    # -- checks --------------------------------------------------------------------------------
    def _check_action(self, action):
        if self.task.discrete:
            value = np.asarray(action)
            if value.shape != () or not np.issubdtype(value.dtype, np.integer):
                raise ValueError(
                    f"{self.task.name} takes one integer action in [0, {self.task.action_dim}), "
                    f"got {action!r}"
                )
            if not 0 <= int(value) < self.task.action_dim:
                raise ValueError(
                    f"{self.task.name}: action {int(value)} is out of range; "
                    f"valid actions are 0..{self.task.action_dim - 1}"
                )
            return int(value)
        action = np.asarray(action, dtype=np.float32)
        if action.shape != (self.task.action_dim,):
            raise ValueError(
                f"{self.task.name} takes actions of shape ({self.task.action_dim},), "
                f"got shape {action.shape}"
            )
        if not np.isfinite(action).all():  # MuJoCo would step on, its simulation unstable
            raise ValueError(f"{self.task.name}: the action {action.tolist()} is not finite")
        return action


def _check_spaces(env: gym.Env, spec: TaskSpec) -> None:
    """The env is the one its TaskSpec describes: the agents size their networks by the spec."""
    actions = env.action_space
    found = {  # key: (what, its size in the env)
        "obs_dim": ("observations", env.observation_space["observation"].shape),
        "goal_dim": ("goals", env.observation_space["desired_goal"].shape),
        "action_dim": ("actions", (actions.n,) if spec.discrete else actions.shape),
    }
    for key, (what, shape) in found.items():
        if shape != (getattr(spec, key),):
            raise ValueError(
                f"TaskSpec {spec.name!r} says {key} {getattr(spec, key)}, but its env's {what} "
                f"have shape {shape}"
            )
