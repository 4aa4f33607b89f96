"""Finding agents by name: the built-in ones, or `package.module:Class` for any other."""

from __future__ import annotations

import dataclasses
import importlib
import json
from typing import Any

from gcrl_bench.envs import UnknownNameError


def builtin_agents() -> dict[str, type]:
    from gcrl_bench.baselines.agents import AGENTS

    return dict(AGENTS)


def agent_class(name: str) -> type:
    """The agent class for a built-in name or a `package.module:Class` path."""
    if ":" in name:
        module_name, class_name = name.split(":", 1)
        try:
            return getattr(importlib.import_module(module_name), class_name)
        except (ImportError, AttributeError) as error:
            raise UnknownNameError("agent", name, list(builtin_agents())) from error
    agents = builtin_agents()
    if name not in agents:
        raise UnknownNameError("agent", name, list(agents))
    return agents[name]


def resolve_agents(selection: str) -> list[str]:
    """Agent names from `all`, a name, or a comma-separated list."""
    names = []
    for part in (p.strip() for p in selection.split(",") if p.strip()):
        if part == "all":
            names.extend(builtin_agents())
        else:
            agent_class(part)  # fails early on a bad name
            names.append(part)
    return list(dict.fromkeys(names))


def is_multi_step(agent: type) -> bool:
    """Multi-step agents are those whose config has a window of more than one step."""
    default = {f.name: f.default for f in dataclasses.fields(agent.Config)}.get("n_steps", 1)
    return default > 1


def build_config(agent: type, steps: int | None, overrides: dict[str, str]) -> Any:
    """The agent's config: study defaults, then `--steps` (multi-step agents), then `--set`."""
    fields = {f.name: f for f in dataclasses.fields(agent.Config)}
    values: dict[str, Any] = {}
    if steps is not None and is_multi_step(agent):
        values["n_steps"] = steps
    for key, text in overrides.items():
        if key not in fields:
            raise ValueError(
                f"unknown setting {key!r} for agent {agent.name!r}; valid settings: "
                f"{', '.join(fields)}"
            )
        values[key] = parse_value(text, fields[key].default)
    return agent.Config(**values)


def parse_value(text: str, default: Any) -> Any:
    """Reads a `--set` value with the type of the field's default."""
    if isinstance(default, bool):
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError(f"expected true or false, got {text!r}")
        return text.lower() in ("true", "1")
    if isinstance(default, (int, float)):
        return type(default)(text)
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text
