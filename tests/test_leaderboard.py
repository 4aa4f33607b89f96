"""Leaderboard: submissions bundled and validated (every problem with its path), the built tables."""

import copy
import dataclasses
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from gcrl_bench import submission
from gcrl_bench.budgets import BUDGETS
from gcrl_bench.cli import main
from gcrl_bench.envs import suites
from gcrl_bench.records import RunFolder, open_results, write_json

TASKS = suites()["suite"]
SEEDS = (111, 222, 333, 444, 555)
PAPER = dataclasses.asdict(BUDGETS["paper"])


def synthetic_run(task: str, seed: int, success: float, isb: float | None = 1.0) -> dict:
    """A run entry as `gcrl-bench submit` writes it, at the paper budget (numbers made up)."""
    curve = list(np.linspace(0.0, success, PAPER["epochs"]))
    bias = {} if isb is None else {"isb": isb, "isb_abs": abs(isb), "tsb": -isb, "tsb_abs": abs(isb)}
    return {
        "task": task, "seed": seed, "success_rate": curve[-1], "isb": bias.get("isb"),
        "tsb": bias.get("tsb"), "bias": bias, "success_curve": curve, "epochs": PAPER["epochs"],
        "env_steps": 1000, "updates": 100, "wall_time": 1.0, "budget": dict(PAPER), "n_steps": 3,
        "config": {"n_steps": 3}, "versions": {"gcrl-bench": "0.1.0"},
    }  # fmt: skip


def synthetic_submission(name: str, success, isb: float | None = 1.0) -> dict:
    """success(task index, seed index) -> final success; every suite task, the five study seeds."""
    runs = [
        synthetic_run(task, seed, success(t, s), isb)
        for t, task in enumerate(TASKS)
        for s, seed in enumerate(SEEDS)
    ]
    return {
        "format": 1, "name": name, "agent": "pkg.mod:Agent", "label": "pkg.mod.Agent",
        "authors": ["A. Person"], "link": "https://example.org/paper", "description": "synthetic",
        "created": "2025-01-01T00:00:00+00:00", "runs": runs,
    }  # fmt: skip


@pytest.fixture
def valid():
    return synthetic_submission("good", lambda t, s: 0.1 * (t % 5) + 0.02 * s)


def _messages(document) -> list[str]:
    return [str(p) for p in submission.validate(document)]


def _index(document, task: str, seed: int) -> int:
    return next(i for i, r in enumerate(document["runs"]) if (r["task"], r["seed"]) == (task, seed))


# -- validation ------------------------------------------------------------------------------------
def test_a_complete_paper_budget_submission_is_valid(valid, tmp_path, capsys):
    assert submission.validate(valid) == []
    write_json(tmp_path / "good.json", valid)
    assert main(["leaderboard", "validate", str(tmp_path / "good.json")]) == 0
    assert "good.json: valid, good (pkg.mod.Agent): 40 runs on 8 tasks" in capsys.readouterr().out


def test_a_missing_task_is_named(valid):
    valid["runs"] = [r for r in valid["runs"] if r["task"] != "FetchSlide"]
    assert _messages(valid) == [
        "runs: no run on task FetchSlide; every suite task needs seeds 111, 222, 333, 444, 555"
    ]


def test_a_missing_seed_is_named(valid):
    del valid["runs"][_index(valid, "HandReach", 555)]
    assert _messages(valid) == [
        "runs: task HandReach lacks study seed(s) 555 (it has 111, 222, 333, 444); every suite "
        "task needs at least 111, 222, 333, 444, 555"
    ]


def test_more_seeds_than_the_study_s_are_fine(valid):
    valid["runs"] += [synthetic_run(task, 666, 0.5) for task in TASKS]
    assert submission.validate(valid) == []


def test_a_wrong_budget_is_reported_per_run(valid):
    valid["runs"][3]["budget"] = dataclasses.asdict(BUDGETS["quick"])
    valid["runs"][4]["budget"]["test_episodes"] = 30  # the paper budget changed with --set
    messages = _messages(valid)
    assert messages[0].startswith(
        "runs[3].budget.name: 'quick', but the leaderboard takes the paper budget only (epochs 50, "
    )
    assert messages[0].endswith("rerun with gcrl-bench run --budget paper")
    assert messages[1] == "runs[3].epochs: 50, but its budget has 10 epochs; submit finished runs only"
    assert messages[2] == (
        "runs[4].budget.test_episodes: 30, but the paper budget has 120 (changed with --set?); "
        "rerun at the paper budget unchanged"
    )
    assert len(messages) == 3


def test_bad_types_are_reported_with_their_paths_all_at_once(valid):
    seed_run = _index(valid, "SawyerReachXYZ", 333)
    valid["runs"][seed_run]["seed"] = "333"
    valid["runs"][0]["success_rate"] = 1.5
    valid["runs"][1]["success_curve"][7] = "high"
    valid["runs"][2]["isb"] = "none"
    valid["authors"] = "me"
    del valid["link"]
    assert _messages(valid) == [
        "(top level): 'link' is a required property",
        "authors: 'me' is not of type 'array'",
        "runs: task SawyerReachXYZ lacks study seed(s) 333 (it has 111, 222, 444, 555); every "
        "suite task needs at least 111, 222, 333, 444, 555",
        "runs[0].success_rate: 1.5 is greater than the maximum of 1",
        "runs[0].success_rate: 1.5, but the success curve ends at 0.0; the final success is the last epoch's",
        "runs[1].success_curve[7]: 'high' is not of type 'number'",
        "runs[2].isb: 'none' is not of type 'number', 'null'",
        "runs[2].isb: 'none', but bias.isb is 1.0; they are the same number",
        f"runs[{seed_run}].seed: '333' is not of type 'integer'",
    ]


def test_a_duplicated_run_is_reported(valid):
    duplicate = _index(valid, "FetchPickAndPlace", 333)
    valid["runs"].append(copy.deepcopy(valid["runs"][duplicate]))
    assert _messages(valid) == [
        f"runs[40]: duplicates runs[{duplicate}] (FetchPickAndPlace, seed 333); keep one run per "
        "task and seed"
    ]


def test_a_task_outside_the_suite_is_refused(valid):
    valid["runs"][5]["task"] = "FetchReach"
    messages = _messages(valid)
    assert messages[1].startswith("runs[5].task: 'FetchReach' is not a task of the suite; the suite is ")
    assert messages[0].startswith("runs: task FetchSlide lacks study seed(s) 111 (it has 222, ")


def test_validate_exits_non_zero_and_lists_every_problem_of_every_file(valid, tmp_path, capsys):
    write_json(tmp_path / "good.json", valid)
    broken = copy.deepcopy(valid)
    broken["format"] = 2
    broken["runs"][0]["seed"] = 1.5
    write_json(tmp_path / "broken.json", broken)
    (tmp_path / "nan.json").write_text('{"format": NaN}')
    files = [str(tmp_path / name) for name in ("good.json", "broken.json", "nan.json")]
    assert main(["leaderboard", "validate", *files]) == 1
    out = capsys.readouterr().out
    assert "good.json: valid" in out
    assert "broken.json: 3 problem(s)\n  format: 1 was expected\n" in out
    assert "  runs[0].seed: 1.5 is not of type 'integer'\n" in out
    assert "  runs: task FetchPickAndPlace lacks study seed(s) 111" in out
    assert "nan.json: not a readable JSON file (NaN is not JSON; write null for a missing value)" in out


def test_the_name_pattern_is_the_schema_s():
    schema = submission.load_schema()
    assert schema["properties"]["name"]["pattern"] == submission.NAME_PATTERN


# -- submit: bundling a results folder ---------------------------------------------------------------
def _write_run(root: Path, task: str, label: str, seed: int, budget: dict, success: float) -> None:
    """The files `gcrl-bench run` leaves for one finished run (numbers made up)."""
    folder = RunFolder(root, task, label, seed)
    epochs = [
        {"epoch": e + 1, "success_rate": success, "env_steps": 10 * (e + 1), "updates": 5 * (e + 1),
         "wall_time": 1.0 + e, "bias": {"isb": 0.5, "tsb": -0.5}, "train": {}}
        for e in range(budget["epochs"])
    ]  # fmt: skip
    config = {"agent": label.split("-n")[0], "label": label, "task": task, "seed": seed,
              "budget": budget, "config": {"n_steps": 3}, "versions": {"gcrl-bench": "0.1.0"}}  # fmt: skip
    write_json(folder.config, config)
    folder.write_epochs(epochs)
    final = {"success_rate": success, "bias": epochs[-1]["bias"], "epochs": len(epochs),
             "env_steps": epochs[-1]["env_steps"], "updates": epochs[-1]["updates"],
             "wall_time": epochs[-1]["wall_time"], "success_curve": [success] * len(epochs)}  # fmt: skip
    write_json(folder.final, final)


def test_submit_bundles_one_agent_of_a_results_folder_into_a_valid_file(tmp_path, capsys):
    root = open_results(tmp_path / "results")
    for task in TASKS:
        for seed in SEEDS:
            _write_run(root, task, "mher-n3", seed, PAPER, 0.25)
    _write_run(root, TASKS[0], "her", 111, PAPER, 0.5)
    out = tmp_path / "mine.json"
    base = ["submit", str(root), "--name", "mine", "--out", str(out)]
    assert main(base) == 2
    assert "holds several agents: her (1 runs), mher-n3 (40 runs); choose one with --agent LABEL" in (
        capsys.readouterr().err
    )
    meta = ["--authors", "A. Person, B. Person", "--link", "https://example.org", "--description", "x"]
    assert main([*base, "--agent", "mher-n3", *meta]) == 0
    assert f"{out}: valid" in capsys.readouterr().out
    document = json.loads(out.read_text())
    assert document["authors"] == ["A. Person", "B. Person"]
    assert (document["agent"], document["label"], len(document["runs"])) == ("mher", "mher-n3", 40)
    run = document["runs"][0]
    assert (run["task"], run["seed"], run["success_rate"], run["isb"], run["tsb"]) == (
        "FetchPickAndPlace", 111, 0.25, 0.5, -0.5,
    )  # fmt: skip
    assert run["budget"] == PAPER and run["n_steps"] == 3 and run["versions"] == {"gcrl-bench": "0.1.0"}


def test_submit_of_smoke_runs_writes_the_file_and_says_why_it_is_not_valid(tmp_path, capsys):
    root = open_results(tmp_path / "results")
    smoke = dataclasses.asdict(BUDGETS["smoke"])
    _write_run(root, "GridEmpty25", "her", 111, smoke, 0.0)
    out = tmp_path / "smoke.json"
    assert main(["submit", str(root), "--name", "smoke", "--out", str(out)]) == 1
    printed = capsys.readouterr().out
    assert out.exists()
    assert "is not (yet) a valid leaderboard submission" in printed
    assert "(top level): 'authors' is a required property" in printed
    assert "runs[0].budget.name: 'smoke', but the leaderboard takes the paper budget only" in printed
    assert main(["submit", str(root), "--name", "../escape", "--out", str(out)]) == 2
