"""Leaderboard submissions: bundle a results folder into one file, and check such a file.

A submission is one JSON file (schema: leaderboard/submission.schema.json): metadata about the
agent and one entry per finished run (task, seed, final success, ISB, TSB, the success curve,
budget, n, config, versions). `validate` checks the schema with jsonschema and then what a
schema cannot say: the paper budget, every suite task with at least the study seeds, one run per
(task, seed), and runs that agree with themselves. Every problem comes back at once, each with
its path in the file (`runs[3].seed`).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcrl_bench.records import RecordError, RunFolder, read_json

FORMAT = 1
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "leaderboard" / "submission.schema.json"
STUDY_SEEDS = (111, 222, 333, 444, 555)  # gcrl_bench.runner.STUDY_SEEDS, without importing torch
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"  # as in the schema: the name is a file name
_SEED_DIR = re.compile(r"seed(-?\d+)")


class SubmissionError(ValueError):
    """A results folder that cannot be bundled, or a submission file that cannot be read."""


@dataclass(frozen=True)
class Problem:
    path: str  # where in the file, e.g. "runs[3].seed"; "(top level)" for the whole document
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}"


# -- bundling a results folder ---------------------------------------------------------------------
def labels(results: Path) -> dict[str, int]:
    """Agent label -> number of finished runs, in RESULTS/runs/<task>/<label>/seed<seed>."""
    found: dict[str, int] = {}
    for seed_dir in sorted((results / "runs").glob("*/*/seed*")):
        if _SEED_DIR.fullmatch(seed_dir.name) and (seed_dir / "final.json").exists():
            found[seed_dir.parent.name] = found.get(seed_dir.parent.name, 0) + 1
    return found


def choose_label(results: Path, label: str | None) -> str:
    """The label to bundle: the one given, or the only one the folder holds."""
    found = labels(results)
    listing = ", ".join(f"{name} ({count} runs)" for name, count in found.items())
    if not found:
        raise SubmissionError(
            f"{results} holds no finished run (RESULTS/runs/<task>/<agent>/seed<seed>/final.json); "
            "give the --out folder of a finished gcrl-bench run"
        )
    if label is None:
        if len(found) > 1:
            raise SubmissionError(
                f"{results} holds several agents: {listing}; choose one with --agent LABEL"
            )
        return next(iter(found))
    if label not in found:
        raise SubmissionError(
            f"{results} has no finished run of agent {label!r}; it holds {listing}"
        )
    return label


def run_entry(folder: RunFolder) -> dict[str, Any]:
    """One run as a submission holds it, from its config.json and final.json."""
    config, final = folder.read_json_config(), folder.read_final()
    bias = final.get("bias") or {}
    return {
        "task": config["task"],
        "seed": config["seed"],
        "success_rate": final["success_rate"],
        "isb": bias.get("isb"),
        "tsb": bias.get("tsb"),
        "bias": bias,
        "success_curve": final["success_curve"],
        "epochs": final["epochs"],
        "env_steps": final.get("env_steps", 0),
        "updates": final.get("updates", 0),
        "wall_time": final.get("wall_time", 0.0),
        "budget": config["budget"],
        "n_steps": config["config"].get("n_steps"),
        "config": config["config"],
        "versions": config.get("versions", {}),
    }


def bundle(
    results: Path,
    name: str,
    label: str | None = None,
    authors: Sequence[str] = (),
    link: str = "",
    description: str = "",
) -> tuple[dict[str, Any], list[str]]:
    """The submission of one agent's finished runs in `results`, and the unfinished runs left
    out."""
    results = Path(results)
    if not re.fullmatch(NAME_PATTERN, name):
        raise SubmissionError(
            f"name {name!r} cannot be a file name; use 1 to 64 letters, digits, '.', '_' or '-', "
            "starting with a letter or digit"
        )
    label = choose_label(results, label)
    runs, left_out, agent = [], [], None
    for seed_dir in sorted((results / "runs").glob(f"*/{glob_escape(label)}/seed*")):
        match = _SEED_DIR.fullmatch(seed_dir.name)
        if not match:
            continue
        folder = RunFolder(results, seed_dir.parent.parent.name, label, int(match.group(1)))
        if not folder.is_finished():
            left_out.append(f"{seed_dir.parent.parent.name} seed {match.group(1)} (unfinished)")
            continue
        runs.append(run_entry(folder))
        agent = agent or folder.read_json_config()["agent"]
    runs.sort(key=lambda r: (r["task"], r["seed"]))
    metadata = {"authors": list(authors), "link": link, "description": description}
    document = {
        "format": FORMAT, "name": name, "agent": agent, "label": label,
        **{key: value for key, value in metadata.items() if value},  # missing ones: validate says
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "runs": runs,
    }  # fmt: skip
    return document, left_out


def glob_escape(text: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", text)


# -- reading and checking a submission -------------------------------------------------------------
def read_submission(path: Path) -> Any:
    """The parsed file; strict JSON (NaN and Infinity are refused)."""

    def refuse(constant: str) -> None:
        raise ValueError(f"{constant} is not JSON; write null for a missing value")

    try:
        return json.loads(Path(path).read_text(), parse_constant=refuse)
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise SubmissionError(f"{path}: not a readable JSON file ({error})") from None


def load_schema(path: Path = SCHEMA_PATH) -> dict:
    try:
        return read_json(path)
    except RecordError as error:
        raise SubmissionError(
            f"the submission schema is missing or unreadable ({error}); run from a checkout of "
            "gcrl-bench, whose leaderboard/ folder holds submission.schema.json"
        ) from None


def json_path(parts: Sequence[str | int]) -> str:
    """["runs", 3, "seed"] -> "runs[3].seed"; [] -> "(top level)"."""
    text = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts).lstrip(".")
    return text or "(top level)"


def schema_problems(document: Any, schema: dict) -> list[Problem]:
    """Every way `document` breaks the schema, in the order of the document."""
    from jsonschema import Draft202012Validator

    errors = Draft202012Validator(schema).iter_errors(document)
    ordered = sorted(errors, key=lambda e: [(isinstance(p, str), p) for p in e.absolute_path])
    return [Problem(json_path(list(e.absolute_path)), e.message) for e in ordered]


def validate(document: Any, schema: dict | None = None) -> list[Problem]:
    """All problems of a submission: the schema's, then the leaderboard's rules. Empty: valid."""
    problems = schema_problems(document, load_schema() if schema is None else schema)
    if not isinstance(document, dict) or not isinstance(document.get("runs"), list):
        return problems
    runs = document["runs"]
    for i, run in enumerate(runs):
        if isinstance(run, dict):
            problems += budget_problems(i, run.get("budget")) + run_consistency(i, run)
    return sorted(problems + coverage_problems(runs), key=lambda p: _natural(p.path))


def _natural(path: str) -> list:
    """ "runs[10]" after "runs[9]"; the whole document first."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path)]


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def paper_budget() -> dict[str, Any]:
    from gcrl_bench.budgets import BUDGETS

    return dataclasses.asdict(BUDGETS["paper"])


def budget_problems(i: int, budget: Any) -> list[Problem]:
    """The leaderboard compares runs at the paper budget only (Table 1 of the study)."""
    paper = paper_budget()
    if not isinstance(budget, dict) or budget == paper:
        return []
    if budget.get("name") != "paper":
        shown = ", ".join(f"{k} {v}" for k, v in paper.items() if k != "name" and v is not None)
        return [Problem(
            f"runs[{i}].budget.name",
            f"{budget.get('name')!r}, but the leaderboard takes the paper budget only ({shown}); "
            "rerun with gcrl-bench run --budget paper",
        )]  # fmt: skip
    return [
        Problem(
            f"runs[{i}].budget.{key}",
            f"{budget[key]!r}, but the paper budget has {paper[key]!r} (changed with --set?); "
            "rerun at the paper budget unchanged",
        )
        for key in paper
        if key in budget and budget[key] != paper[key]
    ]


def run_consistency(i: int, run: dict) -> list[Problem]:
    """A run's numbers agree with each other: one success rate per epoch, the final one last."""
    problems = []
    curve, epochs = run.get("success_curve"), run.get("epochs")
    budget = run.get("budget") if isinstance(run.get("budget"), dict) else {}
    if isinstance(curve, list) and _is_int(epochs) and len(curve) != epochs:
        problems.append(Problem(
            f"runs[{i}].success_curve",
            f"{len(curve)} values, but epochs is {epochs}; a run records one success rate per "
            "epoch",
        ))  # fmt: skip
    if _is_int(epochs) and _is_int(budget.get("epochs")) and epochs != budget["epochs"]:
        problems.append(Problem(
            f"runs[{i}].epochs",
            f"{epochs}, but its budget has {budget['epochs']} epochs; submit finished runs only",
        ))  # fmt: skip
    final = run.get("success_rate")
    if isinstance(curve, list) and curve and isinstance(final, (int, float)) and curve[-1] != final:
        problems.append(Problem(
            f"runs[{i}].success_rate",
            f"{final}, but the success curve ends at {curve[-1]}; the final success is the last "
            "epoch's",
        ))  # fmt: skip
    bias = run.get("bias") if isinstance(run.get("bias"), dict) else {}
    for key in ("isb", "tsb"):
        if key in run and run[key] != bias.get(key):
            problems.append(Problem(
                f"runs[{i}].{key}",
                f"{run[key]!r}, but bias.{key} is {bias.get(key)!r}; they are the same number",
            ))  # fmt: skip
    return problems


def suite_tasks() -> tuple[str, ...]:
    from gcrl_bench.envs import suites

    return tuple(suites()["suite"])


def _runs_by_key(runs: list) -> Iterator[tuple[int, str, int]]:
    for i, run in enumerate(runs):
        if isinstance(run, dict) and isinstance(run.get("task"), str) and _is_int(run.get("seed")):
            yield i, run["task"], run["seed"]


def coverage_problems(runs: list) -> list[Problem]:
    """Every suite task with at least the study seeds, no other task, one run per (task, seed)."""
    tasks, problems = suite_tasks(), []
    seen: dict[tuple[str, int], int] = {}
    seeds: dict[str, set[int]] = {task: set() for task in tasks}
    for i, task, seed in _runs_by_key(runs):
        if task not in seeds:
            problems.append(Problem(
                f"runs[{i}].task",
                f"{task!r} is not a task of the suite; the suite is {', '.join(tasks)}",
            ))  # fmt: skip
            continue
        if (task, seed) in seen:
            problems.append(Problem(
                f"runs[{i}]",
                f"duplicates runs[{seen[task, seed]}] ({task}, seed {seed}); keep one run per "
                "task and seed",
            ))  # fmt: skip
            continue
        seen[task, seed] = i
        seeds[task].add(seed)
    wanted = ", ".join(map(str, STUDY_SEEDS))
    for task in tasks:
        missing = [s for s in STUDY_SEEDS if s not in seeds[task]]
        if len(missing) == len(STUDY_SEEDS) and not seeds[task]:
            problems.append(
                Problem("runs", f"no run on task {task}; every suite task needs seeds {wanted}")
            )
        elif missing:
            problems.append(Problem(
                "runs",
                f"task {task} lacks study seed(s) {', '.join(map(str, missing))} (it has "
                f"{', '.join(map(str, sorted(seeds[task])))}); every suite task needs at least "
                f"{wanted}",
            ))  # fmt: skip
    return problems


def summary(document: dict) -> str:
    """One line about a valid submission."""
    runs = document["runs"]
    tasks = sorted({r["task"] for r in runs})
    return f"{document['name']} ({document['label']}): {len(runs)} runs on {len(tasks)} tasks"
