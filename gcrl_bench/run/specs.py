"""A run's identity: agent, task, seed, budget and settings; its label, its resolved config, and
the seeds a command line names."""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass
from typing import Any

from gcrl_bench.baselines.agent import Agent
from gcrl_bench.envs import task_spec
from gcrl_bench.run.budgets import FIELDS as BUDGET_FIELDS
from gcrl_bench.run.budgets import Budget, get_budget, with_settings
from gcrl_bench.run.plugins import agent_class, build_config, is_multi_step


@dataclass(frozen=True)
class ResolvedRun:
    """What a run's description comes to: the budget and agent config it trains with, and the
    label that names its folder. Every stage after the command line reads these."""

    budget: Budget
    config: Any  # the agent's Config, with its task-dependent defaults filled in
    label: str
    unused_settings: tuple[str, ...]  # --set keys the task has no use for (continuous-only)


@dataclass(frozen=True, kw_only=True)
class RunSpec:
    """One run as a command describes it: (agent, task, seed, budget, settings, execution).
    `resolved` holds what that comes to, worked out once, on first use."""

    agent: str
    task: str
    seed: int
    budget: str = "quick"
    # --set key=value, n_steps (--steps) among them; budget fields go to the budget
    settings: tuple[tuple[str, str], ...] = ()
    overlap: bool = False  # collect the next cycle while training this one (see trainer.py)
    precision: str = "fp32"  # the updates' precision: fp32 or bf16 autocast
    compiled: bool = False  # the agent's MLPs through torch.compile

    @functools.cached_property
    def resolved(self) -> ResolvedRun:
        """The budget, config and label; a ValueError names a setting the run cannot take."""
        budget, config, unused = _resolve(self)
        return ResolvedRun(budget, config, _label(self, config), unused)

    def __getstate__(self) -> dict[str, Any]:
        # a worker process resolves the spec again: a plug-in's config class may not unpickle
        # before its module was found the way --agent finds it
        return {k: v for k, v in self.__dict__.items() if k != "resolved"}

    @property
    def label(self) -> str:
        return self.resolved.label

    def execution(self) -> list[str]:
        """How the run executes where that is not the study's serial fp32 loop."""
        return (
            (["overlap"] if self.overlap else [])
            + ([f"precision={self.precision}"] if self.precision != "fp32" else [])
            + (["compile"] if self.compiled else [])
        )

    def describe(self) -> str:
        return f"{self.label} on {self.task}, seed {self.seed}"


def _resolve(spec: RunSpec) -> tuple[Budget, Any, tuple[str, ...]]:
    """The budget and the agent config, with the settings applied to whichever has them, and
    the settings left unused on the task."""
    settings = dict(spec.settings)
    budget = with_settings(
        get_budget(spec.budget), {k: v for k, v in settings.items() if k in BUDGET_FIELDS}
    )
    agent = agent_class(spec.agent)
    if spec.overlap and agent.behaviour_state is Agent.behaviour_state:  # returns None
        raise ValueError(
            f"agent {spec.agent!r} defines no behaviour_state, so no copy of it can collect "
            "in another process: run it without --overlap"
        )
    task = task_spec(spec.task)
    # continuous-only keys on a discrete task are dropped, so that they name no second run
    unused = tuple(k for k in settings if task.discrete and k in agent.Config.CONTINUOUS_ONLY)
    agent_settings = {
        k: v for k, v in settings.items() if k not in BUDGET_FIELDS and k not in unused
    }
    config = build_config(agent, agent_settings)
    n_steps = getattr(config, "n_steps", 1)
    if n_steps > task.horizon:  # every window would be cut at the episode's end
        raise ValueError(
            f"n = {n_steps} is longer than {task.name}'s episodes of {task.horizon} steps; "
            f"give --steps (--set n_steps) of at most {task.horizon}"
        )
    buffer_size = getattr(config, "buffer_size", task.horizon)
    if buffer_size < task.horizon:  # the replay keeps whole episodes
        raise ValueError(
            f"buffer_size = {buffer_size} transitions holds no whole episode of "
            f"{task.name}'s {task.horizon} steps; give --set buffer_size of at least "
            f"{task.horizon}"
        )
    return budget, config.for_task(task), unused  # task-dependent defaults, as recorded


def _label(spec: RunSpec, config: Any) -> str:
    """The agent's name in records: its name, the window n of multi-step agents, and the agent
    settings changed from their defaults on the task (so a sweep over a setting keeps its runs
    apart), then `overlap`, `precision=bf16` and `compile` where a run uses them. Values are
    shown as parsed, so `0.5` and `.5` name the same run."""
    agent = agent_class(spec.agent)
    label = spec.agent.replace(":", ".")
    if is_multi_step(agent):
        label += f"-n{config.n_steps}"
    default = build_config(agent, {}).for_task(task_spec(spec.task))  # as resolved
    keys = sorted({k for k, _ in spec.settings} - set(BUDGET_FIELDS) - {"n_steps"})
    changed = [k for k in keys if getattr(config, k) != getattr(default, k)]
    label += "".join(f",{k}={_label_text(k, getattr(config, k))}" for k in changed)
    return label + "".join(f",{key}" for key in spec.execution())


def _label_text(key: str, value: Any) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    if any(c in text for c in "/\\") or not text.isprintable():  # the label is a folder name
        raise ValueError(
            f"--set {key}={text!r}: the value names the run's folder, so it cannot hold a slash, "
            "a backslash or a control character"
        )
    if isinstance(value, str) and any(c in text for c in ",="):  # `a=x,b=y` would read as two
        raise ValueError(
            f"--set {key}={text!r}: a text value names the run in its label, where a comma or "
            "an equals sign would read as another setting; give it without them"
        )
    return text


MAX_SEED = 2**32 - 1  # numpy and Gymnasium refuse negative seeds; 32 bits suit every seeder


def check_seed(seed: int, option: str = "--seed") -> int:
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{option} {seed}: a seed is a whole number from 0 to {MAX_SEED}")
    return seed


def parse_seeds(text: str) -> list[int]:
    """`3` means the first three study seeds (111, 222, 333); `1,2,7` means those seeds."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    bad = [p for p in parts if not (p.isascii() and p.isdigit())]
    if not parts or bad:
        raise ValueError(
            f"--seeds {text!r}: give a count of study seeds (such as 3) or a comma-separated "
            f"list of seeds (such as 111,222){f', not {bad[0]!r}' if bad else ''}"
        )
    if len(parts) == 1 and "," not in text:  # `5,` is a list of one seed
        count = int(parts[0])
        if not 1 <= count <= 50:  # `--seeds 111` is a seed, not 111 runs
            one = f", or one seed with --seed {count}" if count <= MAX_SEED else ""
            raise ValueError(
                f"--seeds {count} asks for {count} seeds; give a count from 1 to 50 or a list "
                f"such as 111,222{one}"
            )
        return [111 * (i + 1) for i in range(count)]
    seeds = [check_seed(int(p), "--seeds") for p in parts]
    if repeated := sorted({s for s in seeds if seeds.count(s) > 1}):
        raise ValueError(
            f"--seeds {text!r} names seed {', '.join(map(str, repeated))} more than once; a seed "
            "makes one run, so give each once"
        )
    return seeds


def resolved_config(spec: RunSpec) -> dict[str, Any]:
    """The run's config.json, less the setup it ran on: what makes two runs the same run."""
    budget, config = spec.resolved.budget, spec.resolved.config
    resolved = {
        "agent": spec.agent,
        "label": spec.label,
        "task": spec.task,
        "seed": spec.seed,
        "budget": dataclasses.asdict(budget),
        "config": dataclasses.asdict(config),
    }
    # recorded only where they differ from the serial fp32 loop, so older records still match
    if spec.overlap:
        resolved["overlap"] = True
    if spec.precision != "fp32":
        resolved["precision"] = spec.precision
    if spec.compiled:
        resolved["compile"] = True
    return json.loads(json.dumps(resolved))  # as it reads back from config.json
