"""TaskSpec: the declarative description of one goal-conditioned task."""

from __future__ import annotations

import importlib
import inspect
import numbers
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

Family = Literal["fetch", "hand", "sawyer", "grid"]
ActionKind = Literal["continuous", "discrete"]


def is_whole_number(value: Any, least: int) -> bool:
    """An int of at least `least`, numpy's included; never a bool (an int to Python)."""
    return not isinstance(value, bool) and isinstance(value, numbers.Integral) and value >= least


def check_seed(task: str, seed: Any) -> int | None:
    """A seed as Gymnasium takes it (a Python int, not np.int64), or ValueError naming the task."""
    if seed is None:
        return None
    if not is_whole_number(seed, 0):
        raise ValueError(f"{task}: seed {seed!r} is not a whole number of at least 0")
    return int(seed)


def check_image_size(task: str, **sizes: Any) -> None:
    """Rendering sizes (width, height, tile_size) are whole numbers of pixels, checked when the
    env is made rather than deep in the renderer at the first render()."""
    for key, value in sizes.items():
        if not is_whole_number(value, 1):
            raise ValueError(f"{task}: {key}={value!r}, give a whole number of pixels, 1 or more")


@dataclass(frozen=True)
class GoalSlice:
    """Maps observations to achieved goals: obs[..., start:stop]. Picklable, unlike a lambda."""

    start: int
    stop: int

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return obs[..., self.start : self.stop]


@dataclass(frozen=True)
class TaskSpec:
    """One task of the suite.

    `entry_point` ("module:function") builds the raw goal env from `kwargs`; the registry wraps it
    in a `GoalTask` that enforces the shared interface (horizon, action checks, vectorized rewards).
    """

    name: str
    family: Family
    entry_point: str
    horizon: int  # T: every episode is truncated after exactly T steps
    cycles_per_epoch: int  # Table 1 of the study: 50 (Fetch, Hand) or 10 (Sawyer, grid)
    action_kind: ActionKind
    obs_dim: int
    goal_dim: int
    action_dim: int  # continuous: size of the action vector; discrete: number of actions
    obs_to_goal: Callable[[np.ndarray], np.ndarray]  # [..., obs_dim] -> [..., goal_dim]
    kwargs: dict[str, Any] = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and re.fullmatch(r"[A-Za-z0-9][\w.-]*", self.name)):
            raise ValueError(
                f"TaskSpec name {self.name!r}: it names the runs' folders and the Gymnasium id, "
                "so give letters, digits, '.', '_' or '-', starting with a letter or digit"
            )
        for key, allowed in (("family", get_args(Family)), ("action_kind", get_args(ActionKind))):
            if getattr(self, key) not in allowed:
                raise ValueError(
                    f"TaskSpec {self.name!r}: {key} is one of {', '.join(allowed)}, "
                    f"got {getattr(self, key)!r}"
                )
        for key in ("horizon", "cycles_per_epoch", "obs_dim", "goal_dim", "action_dim"):
            value = getattr(self, key)
            if not (isinstance(value, int) and is_whole_number(value, 1)):
                raise ValueError(
                    f"TaskSpec {self.name!r}: {key} is a whole number of at least 1, got {value!r}"
                )
        if not (
            isinstance(self.entry_point, str) and re.fullmatch(r"[\w.]+:\w+", self.entry_point)
        ):
            raise ValueError(
                f"TaskSpec {self.name!r}: entry_point is 'package.module:function', "
                f"got {self.entry_point!r}"
            )

    @property
    def gamma(self) -> float:
        """Discount 1 - 1/T, as in the study."""
        return 1.0 - 1.0 / self.horizon

    @property
    def discrete(self) -> bool:
        return self.action_kind == "discrete"

    @property
    def gym_id(self) -> str:
        return f"gcrl_bench/{self.name}-v0"

    def build_raw(self, **overrides: Any):
        """Builds the underlying env (without the GoalTask wrapper)."""
        module_name, function_name = self.entry_point.split(":")
        builder = getattr(importlib.import_module(module_name), function_name)
        _check_options(self, builder, overrides)
        return builder(**{**self.kwargs, **overrides})


def _check_options(spec: TaskSpec, builder: Callable, options: dict[str, Any]) -> None:
    """Names the options a builder takes when it is given one it lacks (a builder that takes
    **kwargs checks its own)."""
    parameters = inspect.signature(builder).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    if unknown := sorted(set(options) - set(parameters)):
        takes = [name for name in parameters if name not in spec.kwargs]
        raise ValueError(
            f"{spec.name}: {', '.join(unknown)} "
            f"{'is not an option' if len(unknown) == 1 else 'are not options'} of this task; it "
            f"takes {', '.join(takes) or 'none'}"
        )
