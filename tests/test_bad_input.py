"""Bad input and damaged records: one-line errors (exit 2) with nothing written, one run per
value, corruption and vanished folders detected, one bad run not hiding the others."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcrl_bench.cli import common
from gcrl_bench.cli import main as cli
from gcrl_bench.cli.main import main
from gcrl_bench.report import document as report
from gcrl_bench.run import executors, records, schedule
from gcrl_bench.run.budgets import BUDGETS
from gcrl_bench.run.executors import LocalExecutor
from gcrl_bench.run.records import (
    MARKER,
    ROOT_ORPHAN_AGE_S,
    RecordError,
    RunFolder,
    open_results,
    versions,
    write_json,
)
from gcrl_bench.run.runner import run_one
from gcrl_bench.run.specs import RunSpec, resolved_config

PLUGINS = {
    "raises_agent": "raise RuntimeError('no GPU here')\n",
    "syntax_agent": "def broken(:\n",
    "exits_agent": "import sys\nsys.exit(3)\n",
    "strict_agent": """
from dataclasses import dataclass
from gcrl_bench.baselines.agent import Agent, AgentConfig

@dataclass
class StrictConfig(AgentConfig):
    rate: float = 0.5

    def __post_init__(self):
        if not 0.0 <= self.rate <= 1.0:
            raise ValueError(f"rate must be in [0, 1], got {self.rate}")

class Strict(Agent):  # refused at its config, before any of these is called
    name = "strict"
    Config = StrictConfig
    act = store = train = state_dict = load_state_dict = lambda self, *args: None
""",
}


@pytest.fixture
def place(tmp_path, monkeypatch):
    """An empty working directory holding the plug-in modules above; sys.path is restored."""
    for name, text in PLUGINS.items():
        (tmp_path / f"{name}.py").write_text(text)
    monkeypatch.setattr(sys, "path", list(sys.path))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _snapshot(root: Path) -> dict[str, tuple[int, bytes]]:
    return {
        str(p.relative_to(root)): (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else b"")
        for p in root.rglob("*")
        if "__pycache__" not in p.parts
    }


def _cli(argv: list[str], capsys) -> tuple[int, str]:
    """main's exit status (argparse's too) and its stderr."""
    try:
        status = main(argv)
    except SystemExit as stop:  # argparse exits itself
        status = stop.code
    return status, capsys.readouterr().err


SMOKE = ["run", "--task", "GridEmpty25", "--budget", "smoke", "--no-report"]
BAD_RUNS = {
    "epochs 0": (["--set", "epochs=0"], "budget smoke: epochs=0 is out of range, give a whole"),
    "test episodes 0": (["--set", "test_episodes=0"], "test_episodes=0 is out of range"),
    "epochs not a number": (["--set", "epochs=2.5"], "--set epochs='2.5': epochs takes a whole"),
    "cycles none is fine, -1 not": (
        ["--set", "cycles_per_epoch=-1"],
        "cycles_per_epoch=-1 is out of range, give a whole number of at least 1 or none",
    ),
    "NaN": (["--set", "relabel_prob=nan"], "--set relabel_prob='nan': relabel_prob takes a finite"),
    "infinity": (["--set", "tau=inf"], "tau takes a finite number"),
    "NaN in an optional int": (["--set", "hidden_size=NaN"], "hidden_size takes a whole number"),
    "bad bool": (["--set", "clip_target=maybe"], "clip_target takes true or false"),
    "int given a fraction": (["--set", "batch_size=1.5"], "batch_size takes a whole number"),
    "no value": (
        ["--set", "epochs="],
        "--set takes key=value with both parts given, got 'epochs='",
    ),
    "no key": (["--set", "=3"], "both parts given, got '=3'"),
    "no equals": (["--set", "epochs"], "got 'epochs'"),
    "key twice": (["--set", "epochs=3", "--set", "epochs=4"], "--set epochs is given twice"),
    "unknown key": (["--set", "lr=3"], "unknown setting 'lr' for agent 'her'"),
    "budget field misspelt": (
        ["--set", "epoch=3"],
        "unknown setting 'epoch' for agent 'her'. Did you mean 'epochs'? Its settings: ",
    ),
    "a later agent's bad key": (
        ["--agent", "mher-lambda,her", "--set", "lam=0.5"],
        "unknown setting 'lam' for agent 'her'",
    ),
    "config refuses": (
        ["--agent", "strict_agent:Strict", "--set", "rate=5"],
        "agent 'strict' refuses the config rate=5.0: rate must be in [0, 1], got 5.0",
    ),
    "overlap without a behaviour state": (
        ["--agent", "strict_agent:Strict", "--overlap"],
        "agent 'strict_agent:Strict' defines no behaviour_state, so no copy of it can collect in "
        "another process: run it without --overlap",
    ),
    "jobs 0": (["--jobs", "0"], "argument --jobs: '0' is not a whole number of at least 1"),
    "jobs -1": (["--jobs", "-1"], "argument --jobs: '-1' is not a whole number"),
    "steps 0": (["--steps", "0"], "argument --steps: '0' is not a whole number of at least 1"),
    "steps past the episode": (
        ["--agent", "mher", "--steps", "76"],
        ("n = 76", "GridEmpty25's episodes of 75 steps", "--steps", "at most 75"),
    ),
    "n_steps past the episode": (
        ["--agent", "mher", "--set", "n_steps=80"],
        "n = 80 is longer than GridEmpty25's episodes",
    ),
    "buffer under one episode": (
        ["--set", "buffer_size=10"],
        "buffer_size = 10 transitions holds no whole episode of GridEmpty25's 75 steps; "
        "give --set buffer_size of at least 75",
    ),
    "seeds word": (["--seed", "x"], "argument --seed: invalid int value: 'x'"),
    "seed negative": (["--seed", "-1"], "--seed -1: a seed is a whole number from 0 to"),
    "seeds bad list": (["--seeds", "1,a"], "--seeds '1,a': give a count of study seeds"),
    "seeds empty": (["--seeds", " , "], "--seeds ' , ': give a count"),
    "seeds zero": (["--seeds", "0"], "--seeds 0 asks for 0 seeds"),
    "address empty": (["--address", ""], "--address is empty; give a Ray cluster's host:port"),
    "seeds repeated": (["--seeds", "111,222,111"], "names seed 111 more than once; a seed makes"),
    "seeds not ascii digits": (["--seeds", "\u0663"], "give a count of study seeds"),
    "seeds too many for one": (
        ["--seeds", "99999999999"],
        "asks for 99999999999 seeds; give a count from 1 to 50 or a list such as 111,222\n",
    ),
    "agent empty": (["--agent", ""], "--agent names nothing; give an agent"),
    "agent commas": (["--agent", ",,"], "--agent names nothing"),
    "task empty": (["--task", " "], "--task names nothing; give a task"),
    "plug-in raises": (
        ["--agent", "raises_agent:Agent"],
        "importing module 'raises_agent' failed: RuntimeError: no GPU here; fix that module",
    ),
    "plug-in syntax error": (
        ["--agent", "syntax_agent:Agent"],
        "importing module 'syntax_agent' failed: SyntaxError: ",
    ),
    "plug-in exits": (["--agent", "exits_agent:Agent"], "failed: SystemExit: 3"),
    "plug-in path form": (["--agent", "strict_agent:"], "is not package.module:Class"),
    "plug-in path colons": (["--agent", "a:b:c"], "'a:b:c' is not package.module:Class"),
    "budget": (["--budget", "huge"], "argument --budget: invalid choice: 'huge'"),
    "other digits": (["--set", "epochs=\u0663"], "--set epochs='\u0663': epochs takes a whole"),
    "digit groups": (["--set", "batch_size=1_0"], "--set batch_size='1_0': batch_size takes a"),
    "replay beyond memory": (
        ["--set", "buffer_size=1000000000000"],
        "(buffer_size = 1,000,000,000,000 transitions) would take",
    ),
    "a clip beyond float32": (
        ["--set", "norm_clip=1e308"],
        "norm_clip = 1e+308 is out of range; valid: 0 < norm_clip <= 1e+06",
    ),
    "a fraction beyond float32": (
        ["--agent", "wgcsl", "--set", "adv_clip=1e300"],
        "adv_clip = 1e+300 is out of range; valid: adv_clip > 0, at most 3.403e+38 in size",
    ),
    "n twice": (
        ["--agent", "mher", "--steps", "3", "--set", "n_steps=4"],
        ("--steps 3", "--set n_steps=4", "give one of them"),
    ),
}


@pytest.mark.parametrize("extra, message", BAD_RUNS.values(), ids=BAD_RUNS.keys())
def test_bad_run_input_is_one_line_exit_2_and_writes_nothing(place, capsys, extra, message):
    before = _snapshot(place)
    status, err = _cli([*SMOKE, "--out", str(place / "results"), *extra], capsys)
    assert status == 2
    assert err.startswith("gcrl-bench: error: ") and err.count("\n") == 1, err
    for part in (message,) if isinstance(message, str) else message:  # what it must convey
        assert part in err
    assert _snapshot(place) == before  # no results folder, no marker, no run folder


def test_a_run_made_with_another_budget_is_refused_before_any_run_starts(place, capsys):
    """A rerun with a changed budget cannot resume the run on disk: every such run is named,
    with the fields that differ, before the command trains anything. (More epochs alone
    continue it: tests/test_checkpoints.py.)"""
    root = open_results(place / "results")
    spec = RunSpec(agent="her", task="GridEmpty25", seed=222, budget="smoke")
    recorded = resolved_config(spec)
    recorded["budget"]["batches_per_cycle"] = 1
    write_json(RunFolder(root, "GridEmpty25", "her", 222).config, recorded)
    before = _snapshot(place)
    status, err = _cli([*SMOKE, "--seeds", "111,222", "--out", str(root)], capsys)
    assert status == 2
    assert err.startswith("gcrl-bench: error: 1 run cannot resume:\n")
    assert f"{root}/runs/GridEmpty25/her/seed222" in err
    assert "budget.batches_per_cycle: 1 on disk, 2 asked" in err  # the field and both values
    assert "use another --out folder, or delete that run" in err  # the fix
    assert _snapshot(place) == before  # seed 111 did not start either


def test_a_bad_out_is_one_line_exit_2_and_writes_nothing(place, capsys):
    (place / "a_file").write_text("keep me\n")
    (place / "notes").mkdir()
    (place / "notes" / "paper.tex").write_text("\\section{}\n")
    (place / "logs" / "runs" / "Dec21_host").mkdir(parents=True)  # a TensorBoard SummaryWriter's
    (place / "unmarked" / "runs" / "GridEmpty25" / "her" / "seed1").mkdir(parents=True)
    (place / "unmarked" / "report.md").write_text("")  # a results folder that lost its marker
    before = _snapshot(place)
    cases = {
        "unmarked": "--out unmarked: holds gcrl-bench runs, but not their marker gcrl-bench.json; "
        'if it is a results folder, write {"format": 1} into unmarked/gcrl-bench.json',
        "logs": "its runs/ holds Dec21_host, which are no tasks' runs (runs/TASK/AGENT/seedN)",
        "a_file": "--out a_file: a file, not a folder",
        "a_file/results": "is a file, so no folder can be made there",
        "notes": "a folder holding other files (paper.tex), not a results folder",
        "": "--out is empty; give the results folder",
        # not writable (as root, access() allows it and the mkdir fails)
        "/proc/gcrl-bench-results": "--out /proc/gcrl-bench-results: ",
    }
    for out, message in cases.items():
        status, err = _cli([*SMOKE, "--out", out], capsys)
        assert status == 2 and err.count("\n") == 1 and message in err, (out, err)
        assert _snapshot(place) == before
    assert "/proc is not writable" in err or "cannot make a results folder (cannot write " in err
    assert not Path("/proc/gcrl-bench-results").exists()


def test_report_of_no_results_folder_is_one_line_exit_2_and_writes_nothing(place, capsys):
    before = _snapshot(place)
    cases = {
        "missing": "missing does not exist; give the --out folder of a gcrl-bench run",
        "": "the results folder is empty; give the --out folder",
        "syntax_agent.py": "syntax_agent.py is not a results folder",
    }
    for folder, message in cases.items():
        status, err = _cli(["report", folder], capsys)
        assert status == 2 and err.count("\n") == 1 and message in err
    assert _snapshot(place) == before


def test_without_the_bench_extra_list_says_how_to_get_it_and_other_verbs_refuse(
    place, capsys, monkeypatch
):
    monkeypatch.setattr(
        common, "BENCH_MODULES", (*common.BENCH_MODULES, "gcrl_bench_absent_module")
    )
    missing = "needs the bench extra (gcrl_bench_absent_module missing); install it with pip "
    assert cli.main(["list"]) == 0
    listing = capsys.readouterr().out
    assert "GridEmpty50" in listing  # the tasks are listed all the same
    assert "\nagents: need the bench extra (gcrl_bench_absent_module missing); " in listing
    before = _snapshot(place)
    for argv in (SMOKE, ["report", "results"], ["leaderboard", "tracks"]):
        status, err = _cli(argv, capsys)
        assert status == 2 and err.count("\n") == 1, err
        assert err.startswith(f"gcrl-bench: error: gcrl-bench {argv[0]} ") and missing in err
    assert _snapshot(place) == before


def test_usage_errors_of_any_verb_are_one_line(capsys):
    for argv, message in [
        ([], "the following arguments are required: COMMAND"),
        (["report"], "the following arguments are required: results"),
        (["run", "--nope"], "unrecognized arguments: --nope; see gcrl-bench run --help"),
        (["report", "r", "--reps", "9"], "--reps 9; see gcrl-bench report --help"),
        (["leaderboard", "tracks", "x"], "x; see gcrl-bench leaderboard tracks --help"),
    ]:
        status, err = _cli(argv, capsys)
        assert status == 2 and err.count("\n") == 1 and err.startswith("gcrl-bench: error: ")
        assert message in err


# -- one value, one run ---------------------------------------------------------------------------
def test_a_setting_names_its_run_by_its_parsed_value():
    def spec(*settings: str, agent: str = "her") -> RunSpec:
        pairs = tuple(tuple(s.split("=")) for s in settings)
        return RunSpec(agent=agent, task="FetchReach", seed=111, budget="smoke", settings=pairs)  # type: ignore[arg-type]

    half = {spec(f"relabel_prob={text}").label for text in ("0.5", ".5", "5e-1", " 0.50")}
    assert half == {"her,relabel_prob=0.5"}
    assert resolved_config(spec("relabel_prob=.5")) == resolved_config(spec("relabel_prob=0.5"))
    # the default typed out is the default run: same label, same config.json
    for default in ("relabel_prob=0.8", "relabel_prob=.80", "clip_target=TRUE", "batch_size=1024"):
        assert spec(default).label == "her"
        assert resolved_config(spec(default)) == resolved_config(spec())
    assert spec("relabel_prob=1").label == "her,relabel_prob=1.0"
    assert spec("clip_target=0", "batch_size=256").label == "her,batch_size=256,clip_target=false"
    assert spec("epochs=3").label == "her"  # budget fields show in the report's budget column
    # no --set: today's labels
    assert spec(agent="mher").label == "mher-n3"
    assert spec("n_steps=5", agent="mher").label == "mher-n5"
    assert spec("n_steps=1").label == "her"
    with pytest.raises(ValueError, match="agent 'her' takes one step") as error:
        resolved_config(spec("n_steps=3"))
    assert "n_steps (--steps)" in str(error.value) and "multi-step agents" in str(error.value)


def test_steps_is_the_setting_n_steps_and_names_the_same_run():
    from gcrl_bench.cli.run import parse_settings

    assert parse_settings([], 5) == parse_settings(["n_steps=5"], None) == (("n_steps", "5"),)
    assert parse_settings(["epochs=2"], 5) == (("epochs", "2"), ("n_steps", "5"))

    def config(*argv: str) -> dict:
        settings = parse_settings(list(argv), None)
        return resolved_config(
            RunSpec(agent="mher", task="FetchReach", seed=111, budget="smoke", settings=settings)
        )

    by_steps = RunSpec(
        agent="mher", task="FetchReach", seed=111, budget="smoke", settings=parse_settings([], 5)
    )
    assert resolved_config(by_steps) == config("n_steps=5")  # one folder, one config.json
    assert by_steps.label == "mher-n5"


def test_a_run_without_settings_keeps_its_config_json():
    from gcrl_bench.baselines.agents.mher import MHER

    config = resolved_config(RunSpec(agent="mher", task="FetchReach", seed=111, budget="quick"))
    assert config == {
        "agent": "mher",
        "label": "mher-n3",
        "task": "FetchReach",
        "seed": 111,
        "budget": {
            "name": "quick",
            "epochs": 5,
            "cycles_per_epoch": 5,
            "episodes_per_cycle": 12,
            "batches_per_cycle": 40,
            "test_episodes": 30,
            "max_random_episodes": None,
        },
        "config": dataclasses.asdict(MHER.Config()),
    }


# -- records --------------------------------------------------------------------------------------
def _finished_run(root: Path) -> RunFolder:
    folder = RunFolder(root, "GridEmpty25", "her", 1)
    write_json(
        folder.config,
        {
            "agent": "her",
            "task": "GridEmpty25",
            "seed": 1,
            "budget": dataclasses.asdict(BUDGETS["smoke"]),
            "config": {},
        },
    )
    epochs = [
        {
            "epoch": e,
            "success_rate": 0.25 * e,
            "env_steps": 100 * e,
            "updates": 4 * e,
            "wall_time": 1.0 * e,
            "bias": {},
            "train": {},
        }
        for e in (1, 2)
    ]
    folder.write_epochs(epochs)
    final = {
        "success_rate": 0.5,
        "bias": {},
        "epochs": 2,
        "env_steps": 200,
        "updates": 8,
        "wall_time": 2.0,
        "success_curve": [0.25, 0.5],
    }
    write_json(folder.final, final)
    return folder


@pytest.mark.parametrize(
    "key, value, expected",
    [
        ("success_rate", 0.75, "success_rate is 0.75, but epochs.json gives 0.5"),
        ("success_curve", [0.5, 0.5], "success_curve is [0.5, 0.5], but epochs.json gives [0.25"),
        ("env_steps", 2000, "env_steps is 2000, but epochs.json gives 200"),
        ("updates", 9, "updates is 9, but epochs.json gives 8"),
        ("epochs", 3, "epochs says 3, epochs.json holds 2"),
        ("bias", None, "bias is None, but epochs.json gives {}"),  # ISB over fewer seeds shown
    ],
)
def test_a_final_record_disagreeing_with_the_epochs_is_corruption(tmp_path, key, value, expected):
    folder = _finished_run(tmp_path)
    assert folder.read_final()["success_rate"] == 0.5
    final = {**folder.read_final(), key: value}
    write_json(folder.final, final)
    with pytest.raises(RecordError, match=f"^{folder.final}: ") as error:
        folder.read_final()
    assert expected in str(error.value)


def test_report_lists_a_bad_run_and_reports_the_others(tmp_path, capsys, monkeypatch):
    fast = functools.partial(report.render_report, reps=100, draw=False)  # plots: test_report
    monkeypatch.setattr(report, "render_report", fast)
    open_results(tmp_path)
    bad = _finished_run(tmp_path)
    good = RunFolder(tmp_path, "GridEmpty25", "her", 2)
    shutil.copytree(bad.path, good.path)
    write_json(good.config, {**json.loads(good.config.read_text()), "seed": 2})
    write_json(bad.final, {**bad.read_final(), "success_rate": 1.0})  # a hand edit
    status = main(["report", str(tmp_path)])
    out = capsys.readouterr().out
    assert status == 1
    assert f"left out, bad records: GridEmpty25 her seed 1: {bad.final}: success_rate is 1.0" in out
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "report.md").stat().st_mode & 0o777 == 0o666 & ~umask  # not 0600
    text = (tmp_path / "report.md").read_text()
    assert "1 finished run (1 agent x 1 task), 0 unfinished, 1 with bad records" in text
    assert "| GridEmpty25 | her | 1 | 0.38 [n/a] | 0.50 [n/a] |" in text  # seed 2, scored
    assert f"| GridEmpty25 | her | 1 | {bad.final}: success_rate is 1.0" in text  # the bad one


def test_a_folder_where_a_file_goes_or_a_file_where_a_folder_goes_is_named(tmp_path):
    (tmp_path / "report.md").mkdir()
    with pytest.raises(OSError, match="^cannot write .*report.md: a folder is in its place; move"):
        write_json(tmp_path / "report.md", {})
    (tmp_path / "plots").write_text("")
    with pytest.raises(OSError, match=r"^cannot write .*plots/a.png: .*plots is a file, not a f"):
        write_json(tmp_path / "plots" / "a.png", {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plots", "report.md"]  # no temp file


def test_report_names_what_it_skips_under_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(report, "render_report", lambda results, **_: results.root / "report.md")
    open_results(tmp_path)
    renamed = _finished_run(tmp_path).path.rename(tmp_path / "runs" / "GridEmpty25" / "her" / "x")
    assert main(["report", str(tmp_path)]) == 0
    assert f"left out, not a run folder (runs/TASK/AGENT/seedN): {renamed}\n" in (
        capsys.readouterr().out
    )


@pytest.mark.parametrize(
    ("agent", "message"),
    [("her,mher", "check takes one agent, got 'her,mher'"), (" ", "the agent is empty; give one")],
)
def test_check_takes_one_agent(place, capsys, agent, message):
    status, err = _cli(["check", agent], capsys)
    assert status == 2 and message in err and err.count("\n") == 1


def test_a_run_moved_or_copied_under_another_seed_or_task_is_a_bad_record(tmp_path):
    run = _finished_run(tmp_path)
    for key, value in (("seed", 2), ("task", "FetchPush")):
        write_json(run.config, {**json.loads(run.config.read_text()), key: value})
        with pytest.raises(RecordError, match=rf"says {key} {value!r}, but the run's folder is "):
            run.read_json_config()
        write_json(run.config, {**json.loads(run.config.read_text()), key: getattr(run, key)})
    run.read_json_config()  # put back: good again


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("config", None, "config is None, not the agent's settings"),
        ("seed", "abc", "seed is 'abc', not a whole number"),
        ("agent", "mher-lambda", "agent 'mher-lambda' is no agent of the label 'her'"),
        ("budget", {"name": "smoke", "epochs": "two"}, "not a budget (Budget.__init__() missing"),
        (
            "budget",
            {**dataclasses.asdict(BUDGETS["smoke"]), "epochs": "two"},
            "not a budget (budget smoke: epochs='two' is out of range",
        ),
    ],
)
def test_a_config_json_of_the_wrong_shape_is_a_bad_record(tmp_path, key, value, message):
    run = _finished_run(tmp_path)
    write_json(run.config, {**json.loads(run.config.read_text()), key: value})
    with pytest.raises(RecordError, match=re.escape(f"{run.config}: {message}")):
        run.read_json_config()


def test_a_finished_run_without_its_epochs_json_is_a_bad_record(tmp_path):
    run = _finished_run(tmp_path)
    run.epochs.unlink()
    with pytest.raises(RecordError, match=r"final.json: its epochs.json is missing; delete"):
        run.read_final()


def test_epochs_out_of_order_are_a_bad_record(tmp_path):
    run = _finished_run(tmp_path)
    epochs = json.loads(run.epochs.read_text())
    epochs["epochs"][1]["epoch"] = 1
    write_json(run.epochs, epochs)
    with pytest.raises(RecordError, match=r"epochs numbered \[1, 1\], not 1, 2, 3, \.\.\."):
        run.read_epochs()


def test_a_run_of_no_known_task_is_a_bad_record_in_the_report(tmp_path):
    run = _finished_run(tmp_path)
    renamed = RunFolder(tmp_path, "GridEmpty25X", "her", 1)
    renamed.path.parent.parent.mkdir(parents=True)
    run.path.parent.parent.rename(renamed.path.parent.parent)
    write_json(renamed.config, {**json.loads(renamed.config.read_text()), "task": "GridEmpty25X"})
    (bad,) = report.load_results(tmp_path).bad
    assert bad.problem.startswith(f"{renamed.path}: 'GridEmpty25X' is no task of this gcrl-bench")


def test_records_of_another_format_are_refused_not_read_as_this_one(tmp_path):
    run = _finished_run(tmp_path)
    write_json(run.epochs, {**json.loads(run.epochs.read_text()), "format": 99})
    with pytest.raises(RecordError, match="records of format 99, and this gcrl-bench reads format"):
        run.read_epochs()


# small networks: the smoke budget still trains for seconds with the study's
SPEC = RunSpec(
    agent="her",
    task="FetchReach",
    seed=1,
    budget="smoke",
    settings=(("batch_size", "64"), ("hidden_size", "32")),
)


def _delete_after_first_epoch(path: Path):
    def on_event(event: dict) -> None:
        if event["kind"] == "epoch" and event["record"]["epoch"] == 1:
            shutil.rmtree(path) if path.is_dir() else path.unlink()

    return on_event


def test_a_run_whose_config_is_deleted_mid_run_stops(tmp_path):
    root = open_results(tmp_path / "results")
    folder = RunFolder(root, "FetchReach", SPEC.label, 1)
    folder.path.mkdir(parents=True)
    orphans = [folder.path / ".epochs.json.k3x9_q0a", root / f".{MARKER}.abcd1234"]
    being_written = root / f".{MARKER}.0123abcd"  # by another command on this folder
    kept = [folder.path / ".epochs.json.keep", folder.path / "notes.txt", being_written]
    for path in orphans + kept:
        path.write_text("{")
    minutes_ago = time.time() - ROOT_ORPHAN_AGE_S - 1
    os.utime(orphans[1], (minutes_ago, minutes_ago))
    open_results(root)
    assert not orphans[1].exists()  # the marker's orphan, at the next open
    assert being_written.exists()  # a fresh one may be another writer's: left alone
    lost = "config.json disappeared while her,.* on FetchReach, seed 1 was running"
    with pytest.raises(RecordError, match=lost):
        run_one(SPEC, root, _delete_after_first_epoch(folder.config))
    assert not orphans[0].exists() and all(path.exists() for path in kept)
    assert not folder.config.exists() and not folder.is_finished()
    assert len(folder.read_epochs()) == 1  # the second epoch was not written
    with pytest.raises(RecordError, match="holds records of .* but no config.json"):
        run_one(SPEC, root)  # and a rerun does not start it again under an unknown config


def test_a_run_whose_results_folder_is_deleted_mid_run_stops(tmp_path):
    root = open_results(tmp_path / "results")
    with pytest.raises(RecordError, match=f"{MARKER} disappeared while her,.* on FetchReach"):
        run_one(SPEC, root, _delete_after_first_epoch(root))
    assert not root.exists()  # not recreated


def test_records_are_written_with_the_usual_mode(tmp_path):
    umask = os.umask(0o022)
    try:
        _finished_run(tmp_path)
        modes = {p.name: p.stat().st_mode & 0o777 for p in tmp_path.rglob("*") if p.is_file()}
    finally:
        os.umask(umask)
    assert modes == dict.fromkeys(
        ["config.json", "epochs.json", "progress.csv", "final.json"], 0o644
    )


def test_steps_in_a_command_with_one_step_agents_goes_to_its_multi_step_ones(capsys):
    from gcrl_bench.cli.run import _settings_of_each

    settings = (("n_steps", "10"), ("epochs", "1"))
    each = _settings_of_each(["her", "mher", "wgcsl"], settings)
    assert each == {"her": (("epochs", "1"),), "mher": settings, "wgcsl": (("epochs", "1"),)}
    note = capsys.readouterr().out
    assert note.startswith("note: ") and "her, wgcsl" in note and "n_steps=10" in note
    assert "multi-step agents only" in note  # what it means for them
    assert _settings_of_each(["wgcsl"], settings) == {"wgcsl": (("epochs", "1"),)}
    assert "wgcsl" in capsys.readouterr().out


@pytest.mark.parametrize("n", [["--steps", "10"], ["--set", "n_steps=10"]])
def test_n_on_a_one_step_agent_alone_is_noted_and_it_runs_as_itself(tmp_path, capsys, n):
    out = tmp_path / "results"
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--budget", "smoke", "--seed", "1"]
    assert main([*argv, *n, "--set", "epochs=1", "--out", str(out), "--no-report"]) == 0
    note = capsys.readouterr().out
    assert "note: her has no n" in note and "multi-step agents only" in note
    assert (out / "runs" / "FetchReach" / "her" / "seed1" / "final.json").exists()


@pytest.mark.parametrize(
    "backend, noted",
    [
        ([], True),
        (["--backend", "ray"], True),  # a Ray instance of its own, on this machine
        (["--backend", "ray", "--address", "head:6379"], False),  # the cluster's cores
    ],
)
def test_more_threads_than_cores_is_noted_before_the_plan(
    tmp_path, capsys, monkeypatch, backend, noted
):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    # Ray itself is not what this checks: its executor is a local one here, with no cluster
    monkeypatch.setattr(executors, "require_ray", lambda: None)
    monkeypatch.setattr(executors, "check_reachable", lambda address: None)
    monkeypatch.setattr(
        schedule, "RayExecutor", lambda root, address, threads, *_: LocalExecutor(root, 1, threads)
    )
    out = tmp_path / "results"
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--budget", "smoke", "--seed", "1"]
    argv += ["--cpus-per-run", "3", "--set", "epochs=1", "--out", str(out), "--no-report"]
    assert main([*argv, *backend]) == 0
    printed = capsys.readouterr().out
    note = (
        "note: 1 run at a time with 3 torch threads each needs 3 cores, and this machine has 2; "
        "its threads will contend for them\nplan: "
    )
    assert printed.startswith(note) == noted
    assert printed.startswith("plan: ") == (not noted)


def test_a_reader_that_goes_away_ends_the_listing_quietly():
    # `gcrl-bench list | head -2`: the pipe closes before the listing is written
    process = subprocess.Popen(
        [sys.executable, "-m", "gcrl_bench.cli.main", "list"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    process.stdout.close()
    stderr = process.stderr.read().decode()
    assert process.wait() == 141, stderr
    assert stderr == ""


def test_a_ctrl_c_while_the_imports_load_is_held_until_they_are_in():
    reached_the_end = False
    with pytest.raises(KeyboardInterrupt):
        with cli._interrupts_held():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # the handler runs here: it must not raise
            reached_the_end = True
    assert reached_the_end
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_version_is_the_one_the_records_name(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"gcrl-bench {versions()['gcrl-bench']}\n"


# -- untrusted files stay data (issue 44) ---------------------------------------------------------
@contextlib.contextmanager
def _no_hang(seconds: int = 30):
    """Fails, rather than hangs, a command that waits on a pipe."""

    def hung(signum, frame):
        raise TimeoutError(f"still waiting after {seconds} s")

    before = signal.signal(signal.SIGALRM, hung)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, before)


def _fifo_in_place_of(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


@pytest.mark.parametrize("name", ["final.json", "epochs.json", "config.json", "error.txt"])
def test_a_pipe_in_place_of_a_run_s_record_is_a_bad_record_not_a_hang(tmp_path, name):
    run = _finished_run(tmp_path)
    if name == "error.txt":
        run.error.write_text("an error\n")
    _fifo_in_place_of(run.path / name)
    with _no_hang():
        results = report.load_results(tmp_path)
        if name == "error.txt":
            assert "not a regular file" in run.read_error()
            return
    (bad,) = results.bad
    assert bad.problem.startswith(f"{run.path / name}: unreadable record (not a regular file")


def test_a_pipe_in_place_of_the_marker_is_named_not_waited_on(tmp_path, capsys):
    open_results(tmp_path)
    _fifo_in_place_of(tmp_path / MARKER)
    with _no_hang():
        status, err = _cli(["report", str(tmp_path)], capsys)
        assert status == 2 and f"{tmp_path / MARKER}: unreadable record (not a regular f" in err
        status, err = _cli([*SMOKE, "--out", str(tmp_path)], capsys)
        assert status == 2 and f"{tmp_path / MARKER}: unreadable record (not a regular f" in err


def test_a_record_over_the_size_cap_is_refused_unread(tmp_path, monkeypatch):
    run = _finished_run(tmp_path)
    monkeypatch.setattr(records, "MAX_RECORD_BYTES", 100)
    with pytest.raises(RecordError, match=rf"^{run.final}: unreadable record \(over the 100 bytes"):
        run.read_final()


def test_a_record_holding_no_text_is_a_bad_record_naming_the_field(tmp_path):
    run = _finished_run(tmp_path)
    run.config.write_text(run.config.read_text().replace('"agent": "her"', '"agent": "h\\udce9"'))
    with pytest.raises(RecordError) as error:
        run.read_json_config()
    assert str(error.value).startswith(f"{run.config}: agent holds 'h\\udce9', which is no text")


GRID_SPEC = RunSpec(agent="her", task="GridEmpty25", seed=1, budget="smoke")


@pytest.fixture(scope="module")
def finished_grid_run(tmp_path_factory) -> Path:
    """A results folder with one finished smoke run of HER on GridEmpty25, seed 1."""
    root = open_results(tmp_path_factory.mktemp("grid") / "results")
    run_one(GRID_SPEC, root)
    return root


def _copy_of(root: Path, tmp_path: Path) -> tuple[Path, RunFolder]:
    copy = tmp_path / "results"
    shutil.copytree(root, copy)
    return copy, RunFolder(copy, "GridEmpty25", GRID_SPEC.label, 1)


def _run_argv(root: Path) -> list[str]:
    return [*SMOKE, "--agent", "her", "--seed", "1", "--out", str(root)]


def test_run_refuses_a_pipe_in_place_of_final_json_naming_it(finished_grid_run, tmp_path, capsys):
    root, run = _copy_of(finished_grid_run, tmp_path)
    _fifo_in_place_of(run.final)
    with _no_hang():
        assert main(_run_argv(root)) == 1
    assert f"{run.final}: unreadable record (not a regular file" in capsys.readouterr().err


def test_run_refuses_a_run_that_report_calls_bad_with_report_s_message(
    finished_grid_run, tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(report, "render_report", lambda results, **_: results.root / "report.md")
    root, run = _copy_of(finished_grid_run, tmp_path)
    epochs = run.read_epochs()
    epochs[-1]["success_rate"] = 7.0
    run.write_epochs(epochs)
    final = json.loads(run.final.read_text())
    write_json(run.final, {**final, "success_rate": 7.0, "success_curve": [0.0, 7.0]})
    assert main(["report", str(root)]) == 1
    said = f"{run.final}: success_rate 7.0 is not a rate in [0, 1]; delete the run's folder"
    assert said in capsys.readouterr().out
    assert main([*_run_argv(root), "--no-report"]) == 1
    assert said in capsys.readouterr().err
    assert said in run.read_error()


def test_a_run_folder_linked_into_a_foreign_folder_is_refused_not_written_into(tmp_path):
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("\\begin{document}")
    root = open_results(tmp_path / "results")
    run = RunFolder(root, "GridEmpty25", GRID_SPEC.label, 1)
    run.path.parent.mkdir(parents=True)
    run.path.symlink_to(foreign)
    with pytest.raises(RecordError) as error:
        run_one(GRID_SPEC, root)
    assert str(error.value).startswith(f"{run.path} leads through a link to {foreign}")
    assert "'thesis.tex'" in str(error.value) and "point the link to an empty folder" in str(
        error.value
    )
    assert [p.name for p in foreign.iterdir()] == ["thesis.tex"]
    empty = tmp_path / "scratch"
    empty.mkdir()
    run.path.unlink()
    run.path.symlink_to(empty)
    run.check_own_folder()  # a link to a folder of its own is fine


def test_a_huge_label_in_config_json_is_quoted_short(finished_grid_run, tmp_path, capsys):
    root, run = _copy_of(finished_grid_run, tmp_path)
    config = json.loads(run.config.read_text())
    write_json(run.config, {**config, "label": "her," + "x" * 2_000_000})
    assert main([*_run_argv(root), "--no-report"]) == 1
    err = capsys.readouterr().err
    line = next(line for line in err.splitlines() if str(run.config) in line)
    assert len(line) < 1000 and "'her,xxxx" in line and "...," in line
