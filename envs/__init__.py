"""gcrl_bench.envs: goal-conditioned Gymnasium tasks behind one interface. Imports no torch.

>>> from gcrl_bench import envs
>>> env = envs.make("FetchReach", seed=0)
>>> obs, info = env.reset()
>>> env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)

Gymnasium ids, without importing this package first:
>>> gymnasium.make("gcrl_bench.envs:gcrl_bench/FetchReach-v0")
"""

from gcrl_bench.envs.goal_task import GoalTask
from gcrl_bench.envs.registry import (
    SUITES,
    TASKS,
    UnknownNameError,
    grid_task,
    make,
    register_gym_ids,
    resolve_tasks,
    suites,
    task_spec,
    tasks,
)
from gcrl_bench.envs.spec import GoalSlice, TaskSpec

register_gym_ids()

__all__ = [
    "GoalSlice",
    "GoalTask",
    "SUITES",
    "TASKS",
    "TaskSpec",
    "UnknownNameError",
    "grid_task",
    "make",
    "resolve_tasks",
    "suites",
    "task_spec",
    "tasks",
]
