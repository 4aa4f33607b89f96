"""Check that a leaderboard submission is well-formed: what the board's numbers need to mean
what it says they mean, and what a replay needs to run them.

`validate` checks the schema with jsonschema; then the track's tasks, seeds and budget; counters
(env steps, updates) that are what that budget makes a run do on the task, and success rates that
count its test episodes; summaries that are their epoch records'; the versions that shape results,
and one version of the packages defining the tasks across a task's runs; one config per task; a
built-in agent's name used for that agent's own code with its defaults only, and its settings in
their ranges under any name; an agent and a label that a run could have; texts the board can
show. Then board.forensics' few cheap checks of how the numbers came about. Whether the records
are true only a replay says (board.verify). Every problem comes back at once, each with its path
in the file (`runs[3].seed`).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import re
import struct
import unicodedata
from collections.abc import Iterator
from typing import Any

from gcrl_bench.board.forensics import forensic_problems
from gcrl_bench.board.problems import Problem, in_file_order, json_path
from gcrl_bench.board.problems import grouped as grouped  # where the CLI reads it
from gcrl_bench.board.submission import LINK_PATTERN, is_link, load_schema
from gcrl_bench.envs import TASKS
from gcrl_bench.run.bias import SUMMARY_KEYS
from gcrl_bench.run.plugins import (
    MODULE_CLASS,
    agent_class,
    builtin_agents,
    is_multi_step,
    recorded_n,
)
from gcrl_bench.run.records import PACKAGES, non_texts, quoted
from gcrl_bench.run.specs import RunSpec, resolved_config
from gcrl_bench.run.tracks import TRACKS, Track


def schema_problems(document: Any, schema: dict) -> list[Problem]:
    """Every way `document` breaks the schema, in the order of the document."""
    errors = _strict_validator(schema).iter_errors(document)
    ordered = sorted(errors, key=lambda e: [(isinstance(p, str), p) for p in e.absolute_path])
    return [Problem(json_path(list(e.absolute_path)), e.message) for e in ordered]


def _strict_validator(schema: dict):
    """The 2020-12 validator with "integer" meaning a JSON integer: the standard's also takes
    5.0, which no counter or seed of a run is, and which the checks below would skip."""
    from jsonschema import Draft202012Validator, validators  # heavy: only a validation loads it

    checker = Draft202012Validator.TYPE_CHECKER.redefine("integer", _is_json_integer)
    return validators.extend(Draft202012Validator, type_checker=checker)(schema)


def _is_json_integer(_checker: Any, value: Any) -> bool:
    return _is_int(value)


# -- checking a submission -------------------------------------------------------------------------
def validate(document: Any, schema: dict | None = None) -> list[Problem]:
    """All problems of a submission: the schema's, then the leaderboard's rules. Empty: valid."""
    problems = schema_problems(document, load_schema() if schema is None else schema)
    problems += non_text_problems(document)
    if not isinstance(document, dict) or not isinstance(document.get("runs"), list):
        return problems
    name = document.get("track")
    track = TRACKS.get(name) if isinstance(name, str) else None
    if track is None:
        if isinstance(document.get("track"), str):
            problems.append(
                Problem(
                    "track",
                    f"{document['track']!r} is not a track; the tracks are {', '.join(TRACKS)}",
                )
            )
        return in_file_order(problems)
    problems += created_problems(document.get("created")) + text_problems(document)
    runs = document["runs"]
    for i, run in enumerate(runs):
        if isinstance(run, dict):
            problems += budget_problems(i, run.get("budget"), track)
            problems += run_consistency(i, run, track)
    problems += coverage_problems(runs, track) + config_problems(runs)
    problems += task_version_problems(runs)
    problems += builtin_problems(document, track) + builtin_agent_problems(document)
    problems += agent_problems(document.get("agent")) + label_problems(document)
    problems += forensic_problems(runs)
    return in_file_order(problems)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_rate(value: Any) -> bool:
    return _is_number(value) and 0 <= value <= 1  # else the schema's problem


def text_problems(document: dict) -> list[Problem]:
    """The texts the board shows hold no control characters (a terminal's escapes, a bell); a
    description may hold line breaks and tabs."""
    texts = {key: document.get(key) for key in ("name", "label", "link", "description")}
    authors = document.get("authors")
    if isinstance(authors, list):
        texts.update({f"authors[{i}]": author for i, author in enumerate(authors)})
    problems = []
    link = document.get("link")
    if isinstance(link, str) and re.fullmatch(LINK_PATTERN, link) and not is_link(link):
        problems.append(Problem("link", f"{link!r} is no address a browser can open"))
    if isinstance(authors, list) and len(set(map(str, authors))) < len(authors):
        problems.append(Problem("authors", "names an author twice; give each once"))
    for path, text in texts.items():
        allowed = "\n\t" if path == "description" else ""
        if isinstance(text, str) and (bad := [c for c in text if _is_control(c, allowed)]):
            problems.append(
                Problem(path, f"holds the control character {bad[0]!r}; write plain text")
            )
    return problems


def non_text_problems(document: Any) -> list[Problem]:
    """Every key and string is Unicode text, which the board's pages can be written in."""
    problems = []
    for path, text in non_texts(document):
        bad = next(c for c in text if unicodedata.category(c) == "Cs")
        problems.append(
            Problem(
                path,
                f"{quoted(text)} holds {bad!r}, a lone surrogate: what Python makes of a byte that "
                "is not UTF-8, as a Latin-1 terminal sends for an accented letter; write the text "
                "in UTF-8",
            )
        )
    return problems


def _is_control(character: str, allowed: str) -> bool:
    return unicodedata.category(character) in ("Cc", "Cf") and character not in allowed


def created_problems(created: Any) -> list[Problem]:
    """`created` is the time `submit` wrote, as ISO 8601 with its UTC offset."""
    if not isinstance(created, str):
        return []  # the schema says so
    try:
        if datetime.datetime.fromisoformat(created).tzinfo is not None:
            return []
    except ValueError:
        pass
    return [
        Problem(
            "created",
            f"{created!r} is not an ISO 8601 time with its UTC offset, such as "
            "'2026-12-15T21:16:22+00:00' (what gcrl-bench submit writes)",
        )
    ]


def budget_problems(i: int, budget: Any, track: Track) -> list[Problem]:
    """A track compares runs at its own budget, unchanged."""
    wanted = track.budget_record()
    if not isinstance(budget, dict) or budget == wanted:
        return []
    if budget.get("name") != wanted["name"]:
        shown = ", ".join(f"{k} {v}" for k, v in wanted.items() if k != "name" and v is not None)
        return [
            Problem(
                f"runs[{i}].budget.name",
                f"{budget.get('name')!r}, but track {track.name} takes the {wanted['name']} "
                f"budget only ({shown}); rerun with {track.command()}",
            )
        ]
    return [
        Problem(
            f"runs[{i}].budget.{key}",
            f"{budget.get(key)!r}, but the {wanted['name']} budget has {wanted[key]!r} (changed "
            f"with --set?); rerun at the {wanted['name']} budget unchanged",
        )
        for key in wanted
        if budget.get(key) != wanted[key]
    ]


def run_consistency(i: int, run: dict, track: Track) -> list[Problem]:
    """A run's numbers agree with each other, with its epoch records, and with what the track's
    budget makes a run do on its task."""
    at = f"runs[{i}]"
    problems = []
    curve, epochs, records = run.get("success_curve"), run.get("epochs"), run.get("epoch_records")
    budget = track.resolved_budget()
    if _is_int(epochs) and epochs != budget.epochs:
        problems.append(
            Problem(
                f"{at}.epochs",
                f"{epochs}, but the {budget.name} budget has {budget.epochs} epochs; submit "
                "finished runs only",
            )
        )
    if isinstance(curve, list) and _is_int(epochs) and len(curve) != epochs:
        problems.append(
            Problem(
                f"{at}.success_curve",
                f"{len(curve)} values, but epochs is {epochs}; a run records one success rate per "
                "epoch",
            )
        )
    config = run.get("config")
    if isinstance(config, dict) and "n_steps" in config and run.get("n_steps") != config["n_steps"]:
        problems.append(
            Problem(
                f"{at}.n_steps",
                f"{run.get('n_steps')!r}, but the run's config has n_steps {config['n_steps']!r}",
            )
        )
    final = run.get("success_rate")
    if isinstance(curve, list) and curve and _is_number(final) and curve[-1] != final:
        problems.append(
            Problem(
                f"{at}.success_rate",
                f"{final}, but the success curve ends at {curve[-1]}; the final success is the "
                "last epoch's",
            )
        )
    bias = run.get("bias") if isinstance(run.get("bias"), dict) else {}
    for key in ("isb", "tsb"):
        if key in run and run[key] != bias.get(key):
            problems.append(
                Problem(
                    f"{at}.{key}",
                    f"{run[key]!r}, but bias.{key} is {bias.get(key)!r}; they are the same number",
                )
            )
    if isinstance(records, list) and all(isinstance(r, dict) for r in records):
        problems += _record_problems(at, run, records, track)
    problems += _earlier_setup_problems(at, run.get("earlier_setups"), epochs)
    problems += _version_problems(at, run.get("versions"))
    return problems


def _record_problems(at: str, run: dict, records: list[dict], track: Track) -> list[Problem]:
    """The epoch records against the run's summary and against the budget's counters."""
    problems = []
    if [r.get("epoch") for r in records] != list(range(1, len(records) + 1)):
        problems.append(Problem(f"{at}.epoch_records", "epochs are not numbered 1, 2, 3, ..."))
    if run.get("success_curve") != [r.get("success_rate") for r in records]:
        problems.append(
            Problem(
                f"{at}.success_curve",
                "differs from the epoch records' success rates",
            )
        )
    last = records[-1] if records else {}
    for key in ("env_steps", "updates", "wall_time", "bias"):
        if key in run and run[key] != last.get(key):
            ours, theirs = run[key], last.get(key)
            if isinstance(ours, dict) and isinstance(theirs, dict):  # name what differs
                message = "differs from the last epoch record's in " + ", ".join(
                    f"{k} ({_said(ours, k)} here, {_said(theirs, k)} there)"
                    for k in _changed(ours, theirs)
                )
            else:
                message = f"{ours!r}, but the last epoch record has {theirs!r}"
            problems.append(Problem(f"{at}.{key}", message))
    problems += _counter_problems(at, run, records, track)
    problems += _success_problems(at, records, track) + _bias_key_problems(at, records)
    return problems


def _earlier_setup_problems(at: str, setups: Any, epochs: Any) -> list[Problem]:
    """Each earlier setup stopped after no fewer epochs than the one before it (one resumed and
    stopped again within an epoch made none), and no later than the run's last."""
    if not (isinstance(setups, list) and _is_int(epochs)):
        return []
    done = [s.get("epochs") for s in setups if isinstance(s, dict)]
    if not all(_is_int(n) for n in done):
        return []  # the schema says what is wrong
    if any(b < a for a, b in zip(done, done[1:], strict=False)) or (done and done[-1] > epochs):
        return [
            Problem(
                f"{at}.earlier_setups",
                f"stopped after {', '.join(map(str, done))} epochs; an earlier setup stops after "
                f"no fewer epochs than the one before it, and by the run's last ({epochs})",
            )
        ]
    return []


def _said(mapping: dict, key: str) -> str:
    return repr(mapping[key]) if key in mapping else "missing"


def _success_problems(at: str, records: list[dict], track: Track) -> list[Problem]:
    """A success rate is a count of successful test episodes over the budget's test episodes, as
    the trainer writes it: k / n in float32 (the mean of a float32 array), or in float64."""
    episodes = track.resolved_budget().test_episodes
    for i, record in enumerate(records):
        rate = record.get("success_rate")
        if _is_rate(rate) and rate not in _rates(round(rate * episodes), episodes):
            return [
                Problem(
                    f"{at}.epoch_records[{i}].success_rate",
                    f"{rate!r} is no count of the {episodes} test episodes an epoch of the "
                    f"{track.budget} budget plays (k / {episodes})",
                )
            ]
    return []


def _bias_key_problems(at: str, records: list[dict]) -> list[Problem]:
    """An epoch's bias holds every summary the harness writes, or none (no Q function)."""
    for i, record in enumerate(records):
        bias = record.get("bias")
        missing = [k for k in SUMMARY_KEYS if k not in bias] if isinstance(bias, dict) else []
        if bias and missing:  # an empty bias: no Q function
            return [
                Problem(
                    f"{at}.epoch_records[{i}].bias",
                    f"lacks {', '.join(missing)}; an epoch's bias has all {len(SUMMARY_KEYS)} "
                    "(null where no test episode falls in the group), or none without a Q "
                    "function",
                )
            ]
    return []


def _rates(k: int, n: int) -> tuple[float, float]:
    """k / n in float64 and in float32: the two ways a success rate of k in n is written."""
    return k / n, struct.unpack("f", struct.pack("f", k / n))[0]


def _counter_problems(at: str, run: dict, records: list[dict], track: Track) -> list[Problem]:
    """Each epoch's env steps and updates, against what the track's budget makes a run do."""
    spec = next((t for t in TASKS if t.name == run.get("task")), None)
    config = run.get("config") if isinstance(run.get("config"), dict) else {}
    random_episodes = config.get("random_episodes")
    if spec is None:
        return []  # coverage_problems names the task
    if not _is_int(random_episodes):
        said = "missing" if random_episodes is None else f"{random_episodes!r}, not a whole number"
        return [Problem(f"{at}.config.random_episodes", f"{said}; every agent config has it")]
    budget = track.resolved_budget()
    for i, record in enumerate(records):
        epoch = record.get("epoch")
        if not _is_int(epoch):
            continue  # the schema says what is wrong
        steps, updates = budget.counts_after(epoch, spec, random_episodes)
        for key, wanted in (("env_steps", steps), ("updates", updates)):
            if record.get(key) != wanted:
                return [
                    Problem(
                        f"{at}.epoch_records[{i}].{key}",
                        f"{record.get(key)!r}, but after {epoch} epoch(s) of the {budget.name} "
                        f"budget on {spec.name} ({random_episodes} random episodes first) a run "
                        f"has made {wanted:,}",
                    )
                ]
    return []


def _version_problems(at: str, versions: Any) -> list[Problem]:
    """The versions that shape results, recorded so that a replay can use the same."""
    if not isinstance(versions, dict):
        return []
    missing = [name for name in PACKAGES if not _recorded(versions.get(name))]
    if not missing:
        return []
    return [
        Problem(
            f"{at}.versions",
            f"no version of {', '.join(missing)}; a run records every package that shapes its "
            "results (gcrl-bench run does)",
        )
    ]


def _recorded(version: Any) -> bool:
    return version not in (None, "", "not installed")


def _runs_by_key(runs: list) -> Iterator[tuple[int, str, int]]:
    for i, run in enumerate(runs):
        if isinstance(run, dict) and isinstance(run.get("task"), str) and _is_int(run.get("seed")):
            yield i, run["task"], run["seed"]


def coverage_problems(runs: list, track: Track) -> list[Problem]:
    """Every task of the track with exactly its seeds, and one run per (task, seed)."""
    tasks, problems = track.tasks, []
    wanted = ", ".join(map(str, track.seeds))
    seen: dict[tuple[str, int], int] = {}
    seeds: dict[str, set[int]] = {task: set() for task in tasks}
    for i, task, seed in _runs_by_key(runs):
        if task not in seeds:
            problems.append(
                Problem(
                    f"runs[{i}].task",
                    f"{task!r} is not a task of track {track.name}; its tasks are "
                    f"{', '.join(tasks)}",
                )
            )
        elif seed not in track.seeds:
            problems.append(
                Problem(
                    f"runs[{i}].seed",
                    f"{seed} is not a seed of track {track.name}; its seeds are {wanted}, exactly",
                )
            )
        elif (task, seed) in seen:
            problems.append(
                Problem(
                    f"runs[{i}]",
                    f"duplicates runs[{seen[task, seed]}] ({task}, seed {seed}); keep one run per "
                    "task and seed",
                )
            )
        else:
            seen[task, seed] = i
            seeds[task].add(seed)
    for task in tasks:
        missing = [s for s in track.seeds if s not in seeds[task]]
        if not seeds[task]:
            problems.append(
                Problem(
                    "runs",
                    f"no run on task {task}; track {track.name} needs seeds {wanted} on it",
                )
            )
        elif missing:
            problems.append(
                Problem(
                    "runs",
                    f"task {task} lacks seed(s) {', '.join(map(str, missing))} (it has "
                    f"{', '.join(map(str, sorted(seeds[task])))}); track {track.name} needs "
                    f"{wanted}",
                )
            )
    return problems


def config_problems(runs: list) -> list[Problem]:
    """A submission is one agent with one config: its runs on a task share their config (the
    defaults of some fields depend on the task), and all its runs their n and precision."""
    problems = []
    first_on: dict[str, int] = {}
    checked = [  # the schema says what is wrong with the others
        (i, run)
        for i, run in enumerate(runs)
        if isinstance(run, dict) and isinstance(run.get("config"), dict)
    ]
    first = checked[0][0] if checked else None
    for i, run in checked:
        j = first_on.setdefault(json.dumps(run.get("task")), i)
        if changed := _changed(runs[j]["config"], run["config"]):
            problems.append(
                Problem(
                    f"runs[{i}].config",
                    f"differs in {', '.join(changed)} from runs[{j}]'s, on the same task; a "
                    "submission's runs are one config's, so submit each config under a name of "
                    "its own",
                )
            )
        for key, missing in (("n_steps", None), ("precision", "fp32")):
            value, shared = run.get(key, missing), runs[first].get(key, missing)
            if value != shared:
                problems.append(
                    Problem(
                        f"runs[{i}].{key}",
                        f"{value!r}, but runs[{first}] has {shared!r}; a submission's runs "
                        f"share their {key}",
                    )
                )
    return problems


TASK_PACKAGES = ("gymnasium", "gymnasium-robotics", "mujoco", "metaworld", "minigrid")


def task_version_problems(runs: list) -> list[Problem]:
    """A task's runs were made, and resumed, at one version of the packages that define the
    tasks: at another a task can be another (its physics, its goals), so the seeds would not be
    runs of one task. Numpy and torch may differ; they change the last bits, not the task."""
    problems = []
    first_on: dict[str, tuple[str, dict]] = {}
    for i, run in enumerate(runs):
        if not isinstance(run, dict) or not isinstance(run.get("task"), str):
            continue
        setups = [(f"runs[{i}].versions", run.get("versions"))]
        earlier = run.get("earlier_setups")
        if isinstance(earlier, list):
            setups += [
                (f"runs[{i}].earlier_setups[{k}].versions", setup.get("versions"))
                for k, setup in enumerate(earlier)
                if isinstance(setup, dict) and "versions" in setup
            ]
        for at, versions in setups:
            if not isinstance(versions, dict):  # the schema's problem
                continue
            where, shared = first_on.setdefault(run["task"], (at, versions))
            problems += [
                Problem(
                    f"{at}.{name}",
                    f"{versions.get(name)!r}, but {where}.{name} is {shared.get(name)!r} on "
                    f"{run['task']}; a task's runs are made at one version of the packages that "
                    f"define the tasks ({', '.join(TASK_PACKAGES)}): rerun them at one",
                )
                for name in TASK_PACKAGES
                if _recorded(versions.get(name))
                and _recorded(shared.get(name))  # else a missing version, said once
                and versions[name] != shared[name]
            ]
    return problems


def _changed(a: dict, b: dict) -> list[str]:
    absent = object()  # a missing key differs from a value of None
    return sorted(key for key in set(a) | set(b) if a.get(key, absent) != b.get(key, absent))


def builtin_problems(document: dict, track: Track) -> list[Problem]:
    """A submission named like a built-in agent is that agent's own code with its defaults (n
    aside), in fp32, named and labelled as its runs are. A built-in run with other settings goes
    under a name of its own."""
    agent, name = document.get("agent"), document.get("name")
    claimed = claimed_builtin(name)
    if claimed is None:
        return []
    if agent != claimed:
        return [
            Problem(
                "name",
                f"{name!r} is the name of the built-in agent {claimed!r}; only its own code "
                f"(--agent {claimed}) may be submitted under it, and this submission ran "
                f"{agent!r}",
            )
        ]
    problems = []
    for i, run in enumerate(document["runs"]):
        if not isinstance(run, dict) or not isinstance(run.get("config"), dict):
            continue  # the schema says what is wrong
        config = run["config"]
        if run.get("task") not in track.tasks or not _is_int(run.get("seed")):
            continue  # coverage_problems says what is wrong
        steps = run.get("n_steps") if _is_int(run.get("n_steps")) else None
        try:
            spec = RunSpec(
                agent=agent,
                task=run["task"],
                seed=run["seed"],
                budget=track.budget,
                settings=recorded_n(agent_class(agent), steps),
            )
            expected = resolved_config(spec)
        except (ValueError, KeyError) as error:
            problems.append(Problem(f"runs[{i}].n_steps", str(error)))
            continue
        if changed := _changed(expected["config"], config):
            problems.append(
                Problem(
                    f"runs[{i}].config",
                    f"differs in {', '.join(changed)} from the defaults of the built-in {agent!r}; "
                    f"under the name {name!r} it runs its defaults, and with other settings it "
                    f"goes under a name of its own, such as {agent + '-tuned'!r}",
                )
            )
        precision = run.get("precision", "fp32")
        if precision != "fp32":
            problems.append(
                Problem(
                    f"runs[{i}].precision",
                    f"{precision!r}, but under the name {name!r} the built-in {agent!r} runs the "
                    f"study's fp32; a {precision} run goes under a name of its own, such as "
                    f"{f'{agent}-{precision}'!r}",
                )
            )
        if document.get("label") != expected["label"]:
            problems.append(
                Problem(
                    "label",
                    f"{document.get('label')!r}, but runs of the built-in {agent!r} are labelled "
                    f"{expected['label']!r}",
                )
            )
        if name != expected["label"]:  # `HER` beside `her` would be a second row of one agent
            problems.append(
                Problem(
                    "name",
                    f"{name!r} reads as the built-in {agent!r}, whose runs here are labelled "
                    f"{expected['label']!r}; submit them under that name, so the board has one "
                    "row for them",
                )
            )
    return _unique(problems)


def builtin_agent_problems(document: dict) -> list[Problem]:
    """Runs of a built-in agent, under any name, hold that agent's settings and its label."""
    name, label = document.get("agent"), document.get("label")
    agent = builtin_agents().get(name) if isinstance(name, str) else None
    if agent is None:  # a plug-in's settings are known where it is installed: verify checks them
        builtin = builtin_labelled(label) if isinstance(label, str) else None
        if builtin is None:
            return []
        return [
            Problem("label", f"{label!r} labels runs of the built-in {builtin}, not of {name!r}")
        ]
    fields = {f.name for f in dataclasses.fields(agent.Config)}
    problems = []
    for i, run in enumerate(document["runs"]):
        if not isinstance(run, dict) or not isinstance(run.get("config"), dict):
            continue  # the schema says what is wrong
        if unknown := sorted(set(run["config"]) - fields):
            problems.append(
                Problem(f"runs[{i}].config", f"{', '.join(unknown)}: no setting of {agent.name}")
            )
        if missing := sorted(fields - set(run["config"])):
            problems.append(
                Problem(f"runs[{i}].config", f"lacks {agent.name}'s {', '.join(missing)}")
            )
        if not (unknown or missing):  # the config's own checks, which a replay runs first
            try:
                agent.Config(**run["config"])
            except (TypeError, ValueError) as error:
                problems.append(Problem(f"runs[{i}].config", f"{agent.name} refuses it: {error}"))
        problems += _unmeasured(f"runs[{i}]", run.get("epoch_records"), agent.name)
        n = run["config"].get("n_steps")
        head = agent.name + (f"-n{n}" if is_multi_step(agent) else "")
        if isinstance(label, str) and label != head and not label.startswith(head + ","):
            problems.append(
                Problem(
                    "label", f"{label!r} is no label of {agent.name}'s runs, which begin {head!r}"
                )
            )
    return _unique(problems)


def agent_problems(agent: Any) -> list[Problem]:
    """`agent` is what `gcrl-bench run --agent` took: a built-in's name exactly, a plug-in's
    entry-point name, or package.module:Class."""
    if not isinstance(agent, str) or agent in builtin_agents():
        return []
    claimed = claimed_builtin(agent)
    if claimed is not None:
        return [Problem("agent", f"{agent!r} is no agent; the built-in is {claimed!r}")]
    if ":" in agent and not MODULE_CLASS.fullmatch(agent):
        return [Problem("agent", f"{agent!r} is not package.module:Class")]
    if ":" not in agent and not ENTRY_POINT_NAME.fullmatch(agent):
        return [
            Problem(
                "agent",
                f"{agent!r} is neither an entry-point name (letters, digits, '.', '_', '-') nor "
                "package.module:Class",
            )
        ]
    return []


ENTRY_POINT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def label_problems(document: dict) -> list[Problem]:
    """A label's run modes are its runs': a board takes serial, eager runs only (`submit` leaves
    out --overlap and --compile runs), and `precision=` names the runs' precision."""
    label, runs = document.get("label"), document.get("runs")
    if not isinstance(label, str):
        return []
    parts = label.split(",")[1:]
    problems = [
        Problem(
            "label",
            f"{label!r} names --{mode}, which a board does not take: its runs are serial and "
            "eager, so that a replay can repeat them",
        )
        for mode in ("overlap", "compile")
        if mode in parts
    ]
    precisions = {run.get("precision", "fp32") for run in runs if isinstance(run, dict)}
    said = next((p.partition("=")[2] for p in parts if p.startswith("precision=")), "fp32")
    if len(precisions) == 1 and said not in precisions:
        problems.append(
            Problem(
                "label",
                f"{label!r} says precision {said}, but the runs are {precisions.pop()}",
            )
        )
    return problems


def _unmeasured(at: str, records: Any, agent_name: str) -> list[Problem]:
    """A built-in agent's epoch records each hold its bias and its losses: every built-in has a
    Q function, and every track's budget updates it each cycle."""
    for k, record in enumerate(records if isinstance(records, list) else []):
        for key in ("bias", "train"):
            if isinstance(record, dict) and not record.get(key):
                return [
                    Problem(
                        f"{at}.epoch_records[{k}].{key}",
                        f"empty, but every epoch of {agent_name} records its bias and its losses",
                    )
                ]
    return []


def claimed_builtin(name: Any) -> str | None:
    """The built-in agent a board name reads as (`her`, `HER`, `br_mher-n3`, `her_`), if any."""
    if not isinstance(name, str):
        return None
    return builtin_labelled(re.sub(r"[-_.]+", "-", name).strip("-").lower())


def builtin_labelled(label: str) -> str | None:
    """The built-in agent whose runs' labels begin `label` (`her`, `mher-n3`), if any."""
    head = label.split(",")[0]
    return next(
        (b for b in builtin_agents() if re.fullmatch(re.escape(b) + r"(-n\d+)?", head)), None
    )


def _unique(problems: list[Problem]) -> list[Problem]:
    return list(dict.fromkeys(problems))
