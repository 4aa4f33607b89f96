"""Finding agents by name: entry points of the group `gcrl_bench.agents`, or `package.module:Class`.

Every agent, built-in or plug-in, is an entry point: gcrl-bench declares its own in pyproject.toml
([project.entry-points."gcrl_bench.agents"]), and any installed distribution can add more the same
way, without an edit of gcrl-bench. `--agent package.module:Class` needs no installation at all:
the module is imported from sys.path, with the current directory searched last.
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import functools
import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys
import types
import typing
from importlib import metadata
from pathlib import Path
from typing import Any

from gcrl_bench.baselines.agent import Agent, AgentConfig
from gcrl_bench.envs import UnknownNameError
from gcrl_bench.run.budgets import FIELDS as BUDGET_FIELDS
from gcrl_bench.run.settings import parse_value

GROUP = "gcrl_bench.agents"
BUILTIN_MODULES = "gcrl_bench.baselines.agents."  # where the built-in agents' classes live
DISTRIBUTION = "gcrl-bench"  # the distribution whose entry points are the built-in agents


class PluginError(RuntimeError):
    """An agent plug-in that cannot be used: it fails to load, is not an Agent, or clashes."""


def _normalize(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()  # PEP 503


def _origin(entry: metadata.EntryPoint) -> str:
    dist = entry.dist
    where = (
        f"distribution {dist.name} {dist.version}" if dist is not None else "no known distribution"
    )
    return f"entry point {entry.name!r} = {entry.value!r} (group {GROUP}, {where})"


def is_builtin(entry: metadata.EntryPoint) -> bool:
    return entry.dist is not None and _normalize(entry.dist.name) == _normalize(DISTRIBUTION)


@functools.lru_cache(maxsize=1)
def agent_entry_points() -> dict[str, metadata.EntryPoint]:
    """Every agent entry point by name, the built-ins first; two agents of one name are an error.

    Cached: call `agent_entry_points.cache_clear()` after installing a plug-in in this process.
    """
    found: dict[str, metadata.EntryPoint] = {}
    for entry in sorted(metadata.entry_points(group=GROUP), key=lambda e: not is_builtin(e)):
        other = found.get(entry.name)
        if other is not None and other.value != entry.value:
            raise PluginError(
                f"two agents are named {entry.name!r}: {_origin(other)} and {_origin(entry)}; "
                "agent names must be unique, so rename one of them in its distribution's "
                "entry points (or uninstall one)"
            )
        found.setdefault(entry.name, entry)
    return found


def load_agent(entry: metadata.EntryPoint) -> type:
    """The Agent class an entry point names, or a PluginError saying which one failed and how."""
    try:
        agent = entry.load()
    except (Exception, SystemExit) as error:  # a plug-in can fail in any way while it is imported
        raise PluginError(
            f"the agent plug-in {_origin(entry)} failed to load: {type(error).__name__}: "
            f"{_one_line(error)}; fix that package or uninstall it"
        ) from error
    return _check_agent(agent, _origin(entry))


def _check_agent(agent: Any, origin: str) -> type:
    if not (isinstance(agent, type) and issubclass(agent, Agent)):
        raise PluginError(
            f"{origin} gives {agent!r}, which is not a subclass of "
            "gcrl_bench.baselines.agent.Agent; point it at your Agent class"
        )
    config = getattr(agent, "Config", None)
    if not (isinstance(config, type) and issubclass(config, AgentConfig)):
        raise PluginError(
            f"{origin} gives {agent.__qualname__}, whose Config is {config!r}; make Config a "
            "dataclass subclass of gcrl_bench.baselines.agent.AgentConfig"
        )
    if inspect.isabstract(agent):
        missing = ", ".join(sorted(agent.__abstractmethods__))
        raise PluginError(
            f"{origin} gives {agent.__qualname__}, which leaves abstract: {missing}; "
            "implement them (docs/writing-an-agent.md)"
        )
    return agent


def builtin_entry_points() -> dict[str, metadata.EntryPoint]:
    """The entry points gcrl-bench itself declares, by name, none loaded."""
    builtins = {name: e for name, e in agent_entry_points().items() if is_builtin(e)}
    if not builtins:
        raise PluginError(
            f"no built-in agents found: the {DISTRIBUTION} distribution declares no entry points "
            f"in group {GROUP}; reinstall it (pip install -e . in the repository) so they exist"
        )
    return {name: builtins[name] for name in sorted(builtins)}


def builtin_agents() -> dict[str, type]:
    """The agents gcrl-bench itself declares (its own entry points), by name."""
    return {name: load_agent(entry) for name, entry in builtin_entry_points().items()}


def describe(entry: metadata.EntryPoint) -> str:
    """The first line of the docstring of the class an entry point names (else of its module),
    read from its source without running it: listing agents imports no torch. "" if none."""
    module, _, qualname = entry.value.partition(":")
    try:
        spec = importlib.util.find_spec(module.strip())  # imports the parent packages only
        source = Path(spec.origin).read_text() if spec and spec.origin else ""
        tree = ast.parse(source)
    except (Exception, SystemExit):  # a plug-in that cannot be found says so when it is run
        return ""
    name = qualname.strip().split(".")[-1]
    node = next((n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == name), None)
    text = (ast.get_docstring(node) if node else None) or ast.get_docstring(tree) or ""
    return text.strip().split("\n")[0]


def check_agent_names(selection: str) -> None:
    """An UnknownNameError for the first name of `selection` (as resolve_agents takes it) that
    names no agent, before any agent's code is imported; module:Class paths are checked when
    they are imported."""
    entries = agent_entry_points()
    for part in (p.strip() for p in selection.split(",") if p.strip()):
        if part != "all" and ":" not in part and part not in entries:
            raise UnknownNameError("agent", part, list(entries))


def is_builtin_name(name: str) -> bool:
    """Whether `name` names a built-in agent, decided without loading any agent's code."""
    entry = agent_entry_points().get(name)
    return entry is not None and is_builtin(entry)


def plugin_agents() -> dict[str, metadata.EntryPoint]:
    """The agent entry points of other distributions (not loaded)."""
    return {name: e for name, e in agent_entry_points().items() if not is_builtin(e)}


def agent_class(name: str) -> type:
    """The agent class for an entry-point name (built-in or plug-in) or a `package.module:Class`."""
    if ":" in name:
        return _import_path(name)
    entries = agent_entry_points()
    if name not in entries:
        raise UnknownNameError("agent", name, list(entries))
    return load_agent(entries[name])


MODULE_CLASS = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*")


def _import_path(path: str) -> type:
    if not MODULE_CLASS.fullmatch(path):
        raise PluginError(
            f"--agent {path!r} is not package.module:Class; give a dotted module name, a colon "
            "and the name of an Agent class, such as my_agents.fast:FastAgent"
        )
    module_name, _, class_name = path.partition(":")
    if os.getcwd() not in sys.path:
        sys.path.append(os.getcwd())  # last, so the directory never shadows an installed package
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise PluginError(
            f"--agent {path}: cannot import module {module_name!r} ({error}); give "
            "package.module:Class with the module importable (installed, on PYTHONPATH, or in "
            "the current directory)"
        ) from error
    except (Exception, SystemExit) as error:  # the module's own code failed while importing
        raise PluginError(
            f"--agent {path}: importing module {module_name!r} failed: "
            f"{type(error).__name__}: {_one_line(error)}; fix that module"
        ) from error
    if not hasattr(module, class_name):
        raise PluginError(
            f"--agent {path}: module {module_name!r} ({module.__file__}) has no {class_name!r}; "
            f"give package.module:Class with the name of your Agent class"
        )
    return _check_agent(getattr(module, class_name), f"--agent {path}")


def agent_source(agent: type) -> dict[str, Any] | None:
    """Which code a plug-in agent is, for its runs' records: its class, the SHA-256 of the file
    that defines it (None where it has no file) and the distribution that installed it (None
    where none did); None for a built-in agent, whose code gcrl-bench's own commit names."""
    if agent.__module__.startswith(BUILTIN_MODULES):
        return None
    try:
        path = inspect.getsourcefile(agent)
    except TypeError:  # defined where no file holds it
        path = None
    sha256 = hashlib.sha256(Path(path).read_bytes()).hexdigest() if path else None
    top_level = agent.__module__.partition(".")[0]
    names = metadata.packages_distributions().get(top_level, [])
    distribution = f"{names[0]} {metadata.version(names[0])}" if names else None
    return {
        "agent": f"{agent.__module__}:{agent.__qualname__}",
        "sha256": sha256,
        "distribution": distribution,
    }


def _one_line(error: BaseException) -> str:
    """An exception's message on one line (a SyntaxError's says where)."""
    if isinstance(error, SyntaxError):
        return f"{error.msg} ({error.filename}, line {error.lineno})"
    return " ".join(str(error).split()) or "(no message)"


def resolve_agents(selection: str) -> list[str]:
    """Agent names from `all` (the built-in agents), a name, or a comma-separated list."""
    check_agent_names(selection)  # every name, before the first agent's code loads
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


def recorded_n(agent: type, n_steps: int | None) -> tuple[tuple[str, str], ...]:
    """The setting that gives a multi-step agent the n a record names (none for the others,
    whose n is 1), as a command's `--steps` would."""
    if n_steps is None or not is_multi_step(agent):
        return ()
    return (("n_steps", str(n_steps)),)


def build_config(agent: type, overrides: dict[str, str]) -> Any:
    """The agent's config: study defaults, then the settings (`--set`; `--steps N` is n_steps=N).

    A ValueError names the setting: an unknown key, a value of the wrong type, or one the
    config itself refuses (its own range checks).
    """
    fields = {f.name: f for f in dataclasses.fields(agent.Config)}
    values: dict[str, Any] = {}
    for key, text in overrides.items():
        if key == "n_steps" and key not in fields:  # not a misspelling of another setting
            raise ValueError(
                f"agent {agent.name!r} takes no n; n_steps (--steps) is a setting of the "
                "multi-step agents"
            )
        if key not in fields:
            valid = [*fields, *BUDGET_FIELDS]
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise ValueError(
                f"unknown setting {key!r} for agent {agent.name!r}.{hint} Its settings: "
                f"{', '.join(fields)}; the budget's fields: {', '.join(BUDGET_FIELDS)}"
            )
        kind, optional = _field_kind(agent.Config, fields[key])
        values[key] = parse_value(key, text, kind, optional)
        if key == "n_steps" and values[key] != 1 and not is_multi_step(agent):
            # a one-step agent's target reads one step of the window: a longer one would only
            # change the sampling, under the agent's plain label
            raise ValueError(
                f"agent {agent.name!r} takes one step (n_steps=1); n_steps (--steps) is a "
                "setting of the multi-step agents"
            )
    try:
        return agent.Config(**values)
    except (TypeError, ValueError) as error:
        given = ", ".join(f"{k}={v!r}" for k, v in values.items()) or "its defaults"
        raise ValueError(
            f"agent {agent.name!r} refuses the config {given}: {_one_line(error)}"
        ) from None


def _field_kind(config: type, field: dataclasses.Field) -> tuple[type | None, bool]:
    """(bool, int, float, str or None for JSON; whether None is allowed) of a config field."""
    try:
        hint = typing.get_type_hints(config).get(field.name)
    except Exception:  # a plug-in's annotation that does not evaluate: go by the default
        hint = None
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    args = typing.get_args(hint) if union else (hint,)
    optional = type(None) in args
    scalars = [a for a in args if a in (bool, int, float, str)]
    if len(scalars) == 1 and len(args) - optional == 1:
        return scalars[0], optional
    if isinstance(field.default, (bool, int, float, str)):
        return type(field.default), optional
    return None, optional
