"""The task table, named suites, `make`, and Gymnasium registration."""

from __future__ import annotations

import difflib
import functools
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from gcrl_bench.envs.goal_task import GoalTask
from gcrl_bench.envs.spec import GoalSlice, TaskSpec, check_seed, is_whole_number

_ROBOTICS = "gcrl_bench.envs.robotics:make_robotics_env"


# The task table reads as a table, one spec per task: the formatter leaves it as written.
# fmt: off
def _fetch(name: str, obs_dim: int, goal_start: int, description: str) -> TaskSpec:
    return TaskSpec(
        name=name, family="fetch", entry_point=_ROBOTICS, kwargs={"env_id": f"{name}-v4"},
        horizon=50, cycles_per_epoch=50, action_kind="continuous",
        obs_dim=obs_dim, goal_dim=3, action_dim=4,
        obs_to_goal=GoalSlice(goal_start, goal_start + 3), description=description,
    )


def grid_task(size: int) -> TaskSpec:
    """The empty-room grid task with size x size free cells (horizon 3 x size), registered or not.

    GridEmpty25 and GridEmpty50 are the study's; other sizes serve as smaller or larger variants:
    `make(grid_task(9))` builds one, and the agents and the trainer accept its spec.
    """
    if not is_whole_number(size, 2):
        raise ValueError(
            f"grid_task({size!r}): size counts the free cells per side, a whole number of at "
            "least 2 (the study's grids are 25 and 50)"
        )
    size = int(size)
    return TaskSpec(
        name=f"GridEmpty{size}", family="grid", entry_point="gcrl_bench.envs.grid:GridGoalEnv",
        kwargs={"size": size}, horizon=3 * size, cycles_per_epoch=10, action_kind="discrete",
        obs_dim=2, goal_dim=2, action_dim=5, obs_to_goal=GoalSlice(0, 2),
        description=f"walk to a goal cell in an empty {size}x{size} minigrid",
    )


TASKS: tuple[TaskSpec, ...] = (
    _fetch("FetchReach", 10, 0, "move the gripper to a 3D point (extra task, learns in a minute)"),
    _fetch("FetchPush", 25, 3, "push a block to a point on the table (extra task)"),
    _fetch("FetchPickAndPlace", 25, 3, "pick a block up and place it at a 3D point"),
    _fetch("FetchSlide", 25, 3, "slide a puck to a point out of the gripper's reach"),
    TaskSpec(
        name="HandReach", family="hand", entry_point=_ROBOTICS, kwargs={"env_id": "HandReach-v3"},
        horizon=50, cycles_per_epoch=50, action_kind="continuous",
        obs_dim=63, goal_dim=15, action_dim=20, obs_to_goal=GoalSlice(48, 63),
        description="bring the five fingertips to target positions (mean error < 1 cm)",
    ),
    TaskSpec(
        name="HandManipulateBlockRotateXYZ", family="hand", entry_point=_ROBOTICS,
        kwargs={"env_id": "HandManipulateBlockRotateXYZ-v1"},
        horizon=100, cycles_per_epoch=50, action_kind="continuous",
        obs_dim=61, goal_dim=7, action_dim=20, obs_to_goal=GoalSlice(54, 61),
        description="rotate a block in hand to a target orientation (within 0.1 rad)",
    ),
    TaskSpec(
        name="SawyerReachXYZ", family="sawyer", entry_point="gcrl_bench.envs.sawyer:SawyerReachXYZ",
        horizon=100, cycles_per_epoch=10, action_kind="continuous",
        obs_dim=3, goal_dim=3, action_dim=3, obs_to_goal=GoalSlice(0, 3),
        description="move the Sawyer end effector to a 3D point (within 0.06)",
    ),
    TaskSpec(
        name="SawyerPushAndReachEasy", family="sawyer",
        entry_point="gcrl_bench.envs.sawyer:SawyerPushAndReachEasy",
        horizon=100, cycles_per_epoch=10, action_kind="continuous",
        obs_dim=5, goal_dim=5, action_dim=2, obs_to_goal=GoalSlice(0, 5),
        description="push a puck to a point and bring the hand to another (both within 0.06)",
    ),
    grid_task(25),
    grid_task(50),
)

_BY_NAME = {spec.name: spec for spec in TASKS}
_STUDY_SUITE = (
    "FetchPickAndPlace", "FetchSlide", "HandReach", "HandManipulateBlockRotateXYZ",
    "SawyerReachXYZ", "SawyerPushAndReachEasy", "GridEmpty25", "GridEmpty50",
)
# fmt: on

SUITES: dict[str, tuple[str, ...]] = {
    "suite": _STUDY_SUITE,  # the eight tasks of the study
    "quick": ("FetchReach", "SawyerReachXYZ"),  # HER learns each in minutes on two cores
    "all": tuple(_BY_NAME),
    **{
        family: tuple(spec.name for spec in TASKS if spec.family == family)
        for family in ("fetch", "hand", "sawyer", "grid")
    },
}


class UnknownNameError(KeyError):
    """A task, suite or agent name that is not known. The message lists the valid names."""

    def __init__(
        self,
        kind: str,
        name: str,
        valid: list[str],
        plural: str | None = None,
        hint: str | None = None,
    ):
        if hint is None:
            close = difflib.get_close_matches(name, valid, n=1, cutoff=0.5)
            if not close:  # case-insensitive second chance: "fetchreach" -> "FetchReach"
                lowered = {v.lower(): v for v in valid}
                close = [lowered[m] for m in difflib.get_close_matches(name.lower(), lowered, n=1)]
            hint = f" Did you mean {close[0]!r}?" if close else ""
        plural = plural or f"{kind}s"
        super().__init__(f"unknown {kind} {name!r}.{hint} Valid {plural}: {', '.join(valid)}")
        self.name, self.valid = name, valid

    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


def tasks() -> list[str]:
    """The names of every task, in table order."""
    return list(_BY_NAME)


def suites() -> dict[str, tuple[str, ...]]:
    """Named suites: `suite` (the study's eight), `quick`, `all`, and one per family."""
    return dict(SUITES)


def task_spec(name: str | TaskSpec) -> TaskSpec:
    """The TaskSpec of a task (a TaskSpec is its own), or an UnknownNameError naming the valid
    tasks."""
    if isinstance(name, TaskSpec):
        return name
    if not isinstance(name, str):
        raise TypeError(f"a task is given by its name (a str) or its TaskSpec, got {name!r}")
    if name in SUITES:
        hint = (
            f" It is a suite of {len(SUITES[name])} tasks, made one at a time: suites()[{name!r}]."
        )
        raise UnknownNameError("task", name, tasks(), hint=hint)
    try:
        return _BY_NAME[name]
    except KeyError:
        raise UnknownNameError("task", name, tasks()) from None


def resolve_tasks(selection: str) -> list[str]:
    """Task names from a task name, a suite name, or a comma-separated list of either."""
    if not isinstance(selection, str):
        raise TypeError(f"tasks are selected by a str such as 'fetch,HandReach', got {selection!r}")
    names: list[str] = []
    for part in (p.strip() for p in selection.split(",") if p.strip()):
        if part in SUITES:
            names.extend(SUITES[part])
        elif part in _BY_NAME:
            names.append(part)
        else:
            valid = tasks() + list(SUITES)
            raise UnknownNameError("task or suite", part, valid, plural="tasks and suites")
    return list(dict.fromkeys(names))  # keeps order, drops repeats


def make(task: str | TaskSpec, seed: int | None = None, **kwargs: Any) -> GoalTask:
    """Builds a task from its name or its TaskSpec. `seed` seeds its first reset and its action
    space."""
    spec = task_spec(task)
    if fixed := sorted(set(kwargs) & set(spec.kwargs)):
        example = ", such as grid_task(9)" if spec.family == "grid" else ""
        raise ValueError(
            f"{spec.name}: {', '.join(fixed)} {'is' if len(fixed) == 1 else 'are'} the task's own "
            f"({', '.join(f'{k}={spec.kwargs[k]!r}' for k in fixed)}); another value is another "
            f"task: give its TaskSpec{example}"
        )
    seed = check_seed(spec.name, seed)
    registered = _BY_NAME.get(spec.name) == spec
    env = spec.build_raw(**kwargs)
    return GoalTask(env, spec, seed=seed, raw_kwargs=kwargs, registered=registered)


def __getattr__(attribute: str) -> Callable[..., GoalTask]:
    """`make_<Task>`, the entry point of the task's Gymnasium id: `make` with the task bound, so
    that no kwarg of gym.make can build another task under the id (and its horizon)."""
    name = attribute.removeprefix("make_")
    if attribute.startswith("make_") and name in _BY_NAME:
        return functools.partial(make, name)
    raise AttributeError(f"module {__name__!r} has no attribute {attribute!r}")


def register_gym_ids() -> None:
    """Registers every task as `gcrl_bench/<Task>-v0`, so `gym.make` builds it too.

    Importing gcrl_bench.envs registers them; where nothing imported it, Gymnasium's module prefix
    does: `gym.make("gcrl_bench.envs:gcrl_bench/FetchPush-v0")`. The env comes back inside
    Gymnasium's wrappers: `env.get_wrapper_attr("compute_reward")` and `("task")` reach the
    GoalTask's.
    """
    for spec in TASKS:
        if spec.gym_id not in gym.registry:
            gym.register(
                id=spec.gym_id,
                entry_point=f"gcrl_bench.envs.registry:make_{spec.name}",
                max_episode_steps=spec.horizon,
                disable_env_checker=True,
            )
