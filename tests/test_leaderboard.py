"""Leaderboard: tracks, submissions bundled and validated (each problem with its path), forged
submissions refused, replay verification, the built tables and page."""

import copy
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gcrl_bench.baselines.threads import cpu
from gcrl_bench.board import forensics, leaderboard, submission, validation
from gcrl_bench.board.verify import (
    agent_code_notes,
    bias_tolerance,
    code_notes,
    cpu_notes,
    digest,
    replay,
    settings_problems,
    success_shift,
    success_tolerance,
    verify,
    version_notes,
)
from gcrl_bench.cli.main import main
from gcrl_bench.envs import task_spec
from gcrl_bench.run.records import (
    MACHINE_FIELDS,
    PACKAGES,
    differing_fields,
    source_commit,
    write_json,
)
from gcrl_bench.run.tracks import TRACKS, run_score

PAPER, QUICK, SMOKE = TRACKS["paper"], TRACKS["quick"], TRACKS["smoke"]
VERSIONS = {name: "1.0" for name in PACKAGES}


# -- submissions made up, consistent with their track --------------------------------------------
def synthetic_run(
    track, task: str, seed: int, success: float, isb: float | None = 1.0, offset: float = 0.0
) -> dict:
    """A run entry whose counters, records and wall time are what `track` implies (the success
    numbers are made up): a linear success curve from 0 to `success`, losses that `offset` sets
    apart from another submission's."""
    budget, spec = track.resolved_budget(), task_spec(task)
    n = budget.test_episodes  # a success rate counts test episodes
    curve = [round(x * n) / n for x in np.linspace(0.0, success, budget.epochs)]
    records = []
    for epoch, rate in enumerate(curve, 1):
        steps, updates = budget.counts_after(epoch, spec, random_episodes=100)
        records.append(
            {
                "epoch": epoch,
                "success_rate": rate,
                "env_steps": steps,
                "updates": updates,
                "wall_time": steps / 500.0,
                "bias": {} if isb is None else synthetic_bias(isb, round(rate * n), n),
                # each run's losses its own
                "train": {"critic": 0.01 * seed + 0.001 * epoch + track.tasks.index(task) + offset},
            }
        )
    last = records[-1]
    return {
        "task": task,
        "seed": seed,
        "success_rate": curve[-1],
        "isb": last["bias"].get("isb"),
        "tsb": last["bias"].get("tsb"),
        "bias": last["bias"],
        "success_curve": curve,
        "epochs": budget.epochs,
        "env_steps": last["env_steps"],
        "updates": last["updates"],
        "wall_time": last["wall_time"],
        "budget": track.budget_record(),
        "n_steps": 3,
        "config": {"random_episodes": 100, "n_steps": 3},
        "versions": dict(VERSIONS),
        "torch_threads": 1,
        "epoch_records": records,
    }


def synthetic_bias(isb: float, successes: int, episodes: int) -> dict:
    """A bias summary of `episodes` test episodes, `successes` of them successful, where every
    episode has ISB `isb` and TSB `-isb`: each group's mean is the whole's, None for no episode."""
    summary = {}
    for metric, value in (("isb", isb), ("tsb", -isb)):
        for absolute, mean in (("", value), ("_abs", abs(value))):
            summary[metric + absolute] = mean
            summary[f"{metric}{absolute}_success"] = mean if successes else None
            summary[f"{metric}{absolute}_failure"] = mean if successes < episodes else None
    return summary


def synthetic_submission(name: str, success, track=PAPER, isb: float | None = 1.0) -> dict:
    """success(task index, seed index) -> final success; every task and seed of the track."""
    offset = sum(map(ord, name)) / 1e4  # each submission's runs their own losses
    runs = [
        synthetic_run(track, task, seed, success(t, s), isb, offset)
        for t, task in enumerate(track.tasks)
        for s, seed in enumerate(track.seeds)
    ]
    return {
        "format": submission.FORMAT,
        "track": track.name,
        "name": name,
        "agent": "pkg.mod:Agent",
        "label": "pkg.mod.Agent",
        "authors": ["A. Person"],
        "link": "https://example.org/paper",
        "description": "synthetic",
        "created": "2026-12-15T00:00:00+00:00",
        "runs": runs,
    }


@pytest.fixture
def valid():
    return synthetic_submission("good", lambda t, s: 0.1 * (t % 5) + 0.02 * s)


def assert_problems(document, *expected: tuple[str, ...]) -> None:
    """validate finds exactly these problems, in the file's order: each a path, then what its
    message must say (the bad value, what would be right, the fix), in whatever words."""
    found = validation.validate(document)
    assert [p.path for p in found] == [path for path, *_ in expected], [str(p) for p in found]
    for problem, (_, *says) in zip(found, expected, strict=True):
        assert all(part in problem.message for part in says), f"{problem} does not say {says}"


def says(document, path: str, *parts: str) -> bool:
    """Some problem of `document` at `path` says every one of `parts`."""
    problems = validation.validate(document)
    return any(p.path == path and all(part in p.message for part in parts) for p in problems)


def _index(document, task: str, seed: int) -> int:
    return next(i for i, r in enumerate(document["runs"]) if (r["task"], r["seed"]) == (task, seed))


# -- a real submission: smoke-track runs of the built-in HER ---------------------------------------
@pytest.fixture(scope="session")
def smoke_results(tmp_path_factory):
    root = tmp_path_factory.mktemp("smoke") / "results"
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--budget", "smoke"]
    assert main([*argv, "--seeds", "111,222", "--out", str(root), "--no-report"]) == 0
    return root


@pytest.fixture
def real(smoke_results, tmp_path):
    out = tmp_path / "her.json"
    meta = ["--authors", "gcrl-bench", "--link", "https://example.org", "--description", "HER"]
    argv = ["submit", str(smoke_results), "--name", "her", "--track", "smoke", *meta]
    assert main([*argv, "--out", str(out)]) == 0
    return out


# -- validation ------------------------------------------------------------------------------------
def test_a_complete_consistent_submission_is_valid(valid, tmp_path, capsys):
    assert validation.validate(valid) == []
    write_json(tmp_path / "good.json", valid)
    assert main(["leaderboard", "validate", str(tmp_path / "good.json")]) == 0
    assert "good.json: valid, good (pkg.mod.Agent), track paper: 40 runs on 8 tasks" in (
        capsys.readouterr().out
    )


def test_a_real_smoke_track_submission_validates_and_replays_identically(real, capsys):
    document = json.loads(real.read_text())
    assert validation.validate(document) == []
    assert document["runs"][0]["versions"]["torch"] and document["runs"][0]["epoch_records"]
    assert document["runs"][0]["cpu"] == cpu()
    assert document["runs"][0]["code"] == source_commit()  # the code the run ran
    replays = verify(document, epochs=2)
    assert [(r.task, r.seed, r.epochs, r.matches) for r in replays] == [
        ("FetchReach", 111, 2, True),
        ("FetchReach", 222, 2, True),
    ]


def test_replays_in_parallel_come_back_as_serial_ones_in_the_file_s_order(real, capsys):
    document = json.loads(real.read_text())
    document["runs"][0]["epoch_records"][0]["train"]["critic_loss"] *= 1.01  # seed 111 forged
    argv = ["leaderboard", "verify", str(real), "--epochs", "2"]
    assert main([*argv, "--jobs", "1"]) == 0
    serial = capsys.readouterr().out.splitlines()
    assert serial[-7:] == [
        "FetchReach seed 111: epoch 1 of 2 replayed",
        "FetchReach seed 111: epoch 2 of 2 replayed",
        "FetchReach seed 111: 2 epoch(s) match (exact check: identical records)",
        "FetchReach seed 222: epoch 1 of 2 replayed",
        "FetchReach seed 222: epoch 2 of 2 replayed",
        "FetchReach seed 222: 2 epoch(s) match (exact check: identical records)",
        "2 of 2 runs match (exact check)",
    ]
    write_json(real, document)
    assert main([*argv, "--jobs", "3"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert "replaying 2 run(s) of her (her) for 2 epoch(s) each, 2 at a time" in out
    mismatch = "FetchReach seed 111: MISMATCH in epoch 1, 1 value(s) differ (exact check)"
    assert f"{mismatch}; its replay stops there" in out
    assert "FetchReach seed 111: epoch 2 of 2 replayed" not in out  # it stopped at epoch 1
    seed_222 = [line for line in out if line.startswith("FetchReach seed 222")]
    assert seed_222 == [
        "FetchReach seed 222: epoch 1 of 2 replayed",
        "FetchReach seed 222: epoch 2 of 2 replayed",
        "FetchReach seed 222: 2 epoch(s) match (exact check: identical records)",
    ]
    assert out[-2] == "1 of 2 runs match (exact check)"
    replays = verify(document, epochs=2, jobs=2)
    assert [(r.seed, r.epochs, r.matches) for r in replays] == [(111, 1, False), (222, 2, True)]


def _record_seed_222(path: Path, board: Path) -> int:
    """`leaderboard verify --record` of seed 222's first epoch, into a new board folder."""
    (board / "submissions").mkdir(parents=True)
    argv = ["leaderboard", "verify", str(path), "--epochs", "1", "--seed", "222", "--record"]
    return main([*argv, "--dir", str(board)])


def test_a_tampered_epoch_is_a_mismatch_and_recording_is_refused(real, tmp_path, capsys):
    document = json.loads(real.read_text())
    record = document["runs"][1]["epoch_records"][0]
    record["train"]["critic_loss"] *= 1.01  # nothing else says what it was: only a replay can tell
    write_json(real, document)
    assert validation.validate(document) == []
    board = tmp_path / "board"
    assert _record_seed_222(real, board) == 1
    out = capsys.readouterr().out
    assert "FetchReach seed 222: MISMATCH in epoch 1" in out and "replay stops there" in out
    assert "epoch 1 train.critic_loss: submitted" in out and "0 of 1 runs match" in out
    assert not (board / "verified").exists()


def test_an_older_run_s_actor_loss_is_compared_as_it_was_averaged_then(real):
    document = json.loads(real.read_text())
    run = document["runs"][1]
    run["epoch_records"][0]["train"]["actor_loss"] /= 2  # as runs made before the fix hold it
    (replay,) = verify(document, epochs=1, seeds=[222])
    assert replay.differences[0].startswith("epoch 1 train.actor_loss: submitted")
    del run["code"]  # made before gcrl-bench recorded its commit, and fixed the mean
    (replay,) = verify(document, epochs=1, seeds=[222])
    assert replay.matches  # to the bit: halving is exact
    run["epoch_records"][0]["train"]["actor_loss"] = 123.0  # dropping `code` hides no forgery
    (replay,) = verify(document, epochs=1, seeds=[222])
    assert [d.split(",")[0] for d in replay.differences] == [
        "epoch 1 train.actor_loss: submitted 123.0"
    ]


def test_a_file_changed_while_it_is_replayed_is_not_recorded(real, tmp_path, capsys, monkeypatch):
    from gcrl_bench.board import verify as verify_module

    def verify_then_edit(document, *args, **kwargs):
        replays = verify(document, *args, **kwargs)
        edited = json.loads(real.read_text())
        edited["runs"][0]["success_rate"] = 1.0  # a number the replay never saw
        write_json(real, edited)
        return replays

    monkeypatch.setattr(verify_module, "verify", verify_then_edit)
    board = tmp_path / "board"
    assert _record_seed_222(real, board) == 1
    out = capsys.readouterr().out
    assert "1 of 1 runs match" in out
    assert f"{real} changed while it was replayed; not recorded: verify it again" in out
    assert not (board / "verified").exists()


def test_a_bf16_run_is_no_run_of_a_built_in_under_its_name(real):
    document = json.loads(real.read_text())
    for run in document["runs"]:
        run["precision"] = "bf16"
    assert_problems(
        document,
        ("label", "'her'", "precision fp32", "bf16"),
        *(
            (f"runs[{i}].precision", "'bf16'", "fp32", "a name of its own", "'her-bf16'")
            for i in range(len(document["runs"]))
        ),
    )


def test_runs_tuned_per_task_under_one_label_are_not_replayed(real, capsys, monkeypatch):
    from gcrl_bench.run.specs import RunSpec, resolved_config

    def run(task: str, seed: int, **changed) -> dict:
        config = resolved_config(RunSpec(agent="wgcsl", task=task, seed=seed))[
            "config"
        ]  # its task's defaults
        return {"task": task, "seed": seed, "n_steps": None, "config": {**config, **changed}}

    tuned = [run("FetchReach", 1), run("GridEmpty25", 1), run("GridEmpty25", 2)]
    assert settings_problems({"agent": "wgcsl", "runs": tuned}) == []  # baw_step is the task's
    tuned[1]["config"]["actor_lr"] = tuned[2]["config"]["actor_lr"] = 0.01
    assert settings_problems({"agent": "wgcsl", "runs": tuned}) == [
        "1 run (FetchReach seed 1) differ from the agent's defaults on their task in nothing",
        "2 runs (GridEmpty25 seed 1, GridEmpty25 seed 2) differ from the agent's defaults on "
        "their task in actor_lr=0.01",
    ]
    document = {"agent": "wgcsl", "runs": [{**tuned[0], "config": dict(tuned[0]["config"])}]}
    document["runs"][0]["config"]["zzz"] = 1
    del document["runs"][0]["config"]["tau"]
    assert settings_problems(document) == [  # a replay would fail, or run a default
        "runs[0].config: zzz: no setting of wgcsl",
        "runs[0].config: lacks wgcsl's tau",
    ]
    # the CLI says so before it replays (the smoke track has one task: validate says it there)
    monkeypatch.setattr("gcrl_bench.board.verify.settings_problems", lambda document: ["as above"])
    assert main(["leaderboard", "verify", str(real)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out == [
        f"{real}: its runs are no one config of her; not replayed:",
        "  as above",
        "a submission is one config of its agent: submit each under a name of its own",
    ]


def test_a_replay_on_another_cpu_checks_exactly_what_comes_back_identical(real, capsys):
    document = json.loads(real.read_text())
    document["runs"][1]["cpu"] = {"model": "Elsewhere 9000", "kernels": "AVX512"}
    write_json(real, document)
    argv = ["leaderboard", "verify", str(real), "--epochs", "2", "--seed", "222"]
    assert main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("note: 1 run ran on Elsewhere 9000 (AVX512 kernels), this replay")
    assert "checked exactly if they come back identical, else within tolerances" in out[1]
    assert out[-1] == "1 of 1 runs match (exact check)"  # its records did come back identical
    assert main([*argv, "--check", "tolerance"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "FetchReach seed 222: 2 epoch(s) match (tolerance check: success and biases" in out[-2]
    assert out[-1] == "1 of 1 runs match (tolerance check)"


def test_where_kernels_differ_a_loss_edit_passes_the_tolerance_check_and_says_so(real, capsys):
    document = json.loads(real.read_text())
    document["runs"][1]["cpu"] = {"model": "Elsewhere 9000", "kernels": "AVX512"}
    document["runs"][1]["epoch_records"][0]["train"]["critic_loss"] *= 1.01  # as drift would be
    write_json(real, document)
    assert main(["leaderboard", "verify", str(real), "--epochs", "2", "--seed", "222"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "1 of 1 runs match (tolerance check)"


def test_the_tolerance_check_refuses_numbers_no_replay_comes_near(real, capsys):
    document = json.loads(real.read_text())
    run = document["runs"][1]
    first = run["epoch_records"][0]
    first["success_rate"] = 1.0 - first["success_rate"]  # 2 test episodes: allowed
    first["bias"]["isb"] = first["bias"]["isb"] + 40.0  # far beyond 25% and 2.5
    run["epoch_records"][1]["env_steps"] += 100
    (replay,) = verify(document, epochs=2, seeds=[222], mode=lambda run: "tolerance")
    assert replay.check == "tolerance" and replay.epochs == 2 and not replay.matches
    assert [d.split(":")[0] for d in replay.differences] == [
        "epoch 1 bias.isb",
        "epoch 2 env_steps",
    ]
    quarter = 0.25 * first["bias"]["isb"]  # a quarter of the submitted bias, beyond 2.5
    assert f"more than {quarter:.3g} apart" in replay.differences[0]


def test_a_replay_hands_back_its_records_and_lets_a_measurement_touch_the_agent_first(real):
    import torch

    document = json.loads(real.read_text())
    run = document["runs"][1]
    untouched = replay(document["agent"], run, 2)
    assert untouched.matches and len(untouched.records) == 2
    for submitted, replayed in zip(run["epoch_records"], untouched.records, strict=True):
        assert list(differing_fields(submitted, replayed, MACHINE_FIELDS)) == []

    def nudge(agent):  # as benchmarks/cross_kernel.py emulates other kernels
        with torch.no_grad():
            for module in vars(agent).values():
                if isinstance(module, torch.nn.Module):
                    for parameter in module.parameters():
                        parameter.add_(1e-3)

    touched = replay(document["agent"], run, 2, mode="tolerance", prepare=nudge)
    assert touched.check == "tolerance" and len(touched.records) == 2
    assert list(differing_fields(run["epoch_records"][0], touched.records[0], MACHINE_FIELDS))


def test_success_tolerance_is_a_binomial_interval_over_the_epochs_compared():
    # 120 episodes at 0.5: sd of a difference sqrt(2 * 0.25 / 120) = 0.0645; z(0.05 / 2) = 1.96
    assert success_tolerance(0.5, 0.5, 120, 1) == pytest.approx(1.96 * 0.06455 + 1 / 120, 1e-3)
    # ten epochs: Bonferroni, z(0.0025) = 2.807
    assert success_tolerance(0.5, 0.5, 120, 10) == pytest.approx(2.807 * 0.06455 + 1 / 120, 1e-3)
    assert 0.02 < success_tolerance(1.0, 1.0, 120, 1) < 0.05  # never zero at a rate of 1
    assert success_tolerance(0.5, 0.5, 30, 1) > success_tolerance(0.5, 0.5, 120, 1)


def test_bias_tolerance_is_a_quarter_of_the_bias_and_at_least_a_twentieth_of_the_return():
    assert bias_tolerance(-80.0, 1 - 1 / 50) == pytest.approx(20.0)
    assert bias_tolerance(0.3, 1 - 1 / 50) == pytest.approx(2.5)
    assert bias_tolerance(0.3, 1 - 1 / 100) == pytest.approx(5.0)
    assert bias_tolerance(0.3, 1 - 1 / 50, success_shift=4.5) == pytest.approx(7.0)


def test_the_bias_bound_allows_what_a_change_in_success_moves_the_mean_by():
    # 27 of 30 successful at TSB -0.3, 3 failed at +45.9: mean 4.32; all 30 successful: -0.3
    theirs = {"success_rate": 0.9, "bias": {"tsb_success": -0.3, "tsb_failure": 45.9}}
    ours = {"success_rate": 1.0, "bias": {"tsb_success": -0.3, "tsb_failure": None}}
    assert success_shift("tsb", theirs, ours) == pytest.approx(0.1 * 46.2)
    assert success_shift("tsb", ours, theirs) == pytest.approx(0.1 * 46.2)  # the replay's splits
    assert success_shift("isb", theirs, ours) == 0.0  # no split of isb: nothing to allow


def test_verify_says_what_it_replays_and_names_what_it_cannot_find(real, capsys):
    argv = ["leaderboard", "verify", str(real), "--seed", "222"]
    assert main([*argv, "--epochs", "9"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == (
        "replaying 1 run(s) of her (her) for 2 epoch(s) each, all they have (--epochs 9)"
    )
    for extra, message in [  # a typo would otherwise replay less than was asked
        (
            ["--seeds", "111,999"],
            "--seeds: the submission has no run of seed 999; its seeds are 111, 222",
        ),
        (["--seeds", "3"], "no run of seed 333"),  # a count of the study's seeds, as run reads it
        (
            ["--tasks", "FetchPush,FetchReach"],
            "--tasks: the submission has no run of task FetchPush; its tasks are FetchReach",
        ),
    ]:
        assert main(["leaderboard", "verify", str(real), *extra]) == 2
        out, err = capsys.readouterr()
        assert out == "" and message in err


def test_verify_refuses_empty_filters_and_a_record_folder_with_no_board_before_replaying(
    real, tmp_path, capsys
):
    for extra, message in [
        (["--seeds", ","], ("--seeds ','", "give a count of study seeds", "111,222")),
        (
            ["--seeds", "111,111"],
            ("--seeds '111,111'", "seed 111 more than once", "give each once"),
        ),
        (["--seeds", "111"], ("--seeds 111 asks for 111 seeds", "--seed 111")),  # a count
        (["--tasks", ""], "--tasks '' names no task"),
        (["--record", "--dir", str(tmp_path)], f"--dir {tmp_path} is not a leaderboard folder"),
    ]:
        assert main(["leaderboard", "verify", str(real), *extra]) == 2
        out, err = capsys.readouterr()
        assert out == ""  # nothing replayed
        for part in (message,) if isinstance(message, str) else message:  # what it must convey
            assert part in err
    assert not (tmp_path / "verified").exists()


def test_cpu_notes_name_each_other_cpu_and_the_runs_that_recorded_none():
    here = {"model": "A", "kernels": "AVX2"}
    other = {"model": "B", "kernels": "AVX512"}
    assert cpu_notes([{"cpu": here}, {"cpu": dict(here)}], here) == []
    notes = cpu_notes([{"cpu": other}, {}, {"cpu": other}, {}, {"cpu": here}], here)
    assert len(notes) == 2
    assert notes[0].startswith("2 runs ran on B (AVX512 kernels), this replay runs on A (AVX2")
    assert notes[1].startswith("2 runs recorded no CPU")
    assert all("within tolerances" in note for note in notes)  # what the auto check then does


def test_version_notes_name_each_package_the_replay_runs_at_another_version():
    here = {"torch": "2.13.0+cpu", "numpy": "2.4.6"}
    assert version_notes([{"versions": dict(here)}, {}], here) == []
    runs = [{"versions": {"torch": "2.12.0", "numpy": "2.4.6"}}, {"versions": {"torch": "2.11.1"}}]
    assert version_notes(runs, here) == [
        "the runs recorded torch 2.11.1, 2.12.0, this replay runs 2.13.0+cpu: they can mismatch "
        "however honest; replay them with the versions they recorded"
    ]


def test_code_notes_name_runs_of_another_commit_or_of_a_changed_checkout():
    here = {"commit": "a" * 40, "modified": False}
    other = {"commit": "b" * 40, "modified": None}
    assert code_notes([{"code": dict(here)}, {"code": None}, {}], here) == []
    runs = [{"code": other}, {"code": {**here, "modified": True}}, {"code": other}]
    assert code_notes(runs, here) == [
        f"2 runs ran gcrl-bench commit {'b' * 12}, this replay runs commit {'a' * 12}: where "
        "the code changed in between they can mismatch however honest",
        f"1 run ran gcrl-bench commit {'a' * 12} with changes, this replay runs commit "
        f"{'a' * 12}: where the code changed in between they can mismatch however honest",
    ]
    assert code_notes([{"code": here}], None)[0].endswith(
        "this replay runs a release without a commit: where the code changed in between they "
        "can mismatch however honest"
    )


def test_agent_code_notes_name_plugin_runs_of_another_class_or_file():
    here = {"agent": "mine:Agent", "sha256": "a" * 64, "distribution": None}
    edited = {**here, "sha256": "b" * 64}
    assert agent_code_notes([{"agent_code": dict(here)}, {}], here) == []
    assert agent_code_notes([{"agent_code": edited}, {"agent_code": edited}], here) == [
        f"2 runs ran mine:Agent (SHA-256 {'b' * 12}), this replay loads mine:Agent (SHA-256 "
        f"{'a' * 12}): where the agent's code changed in between they can mismatch however "
        "honest"
    ]
    unfiled = {**here, "agent": "other:Agent", "sha256": None}
    assert agent_code_notes([{"agent_code": unfiled}], None) == [
        "1 run ran other:Agent (no source file), this replay loads a built-in agent: where the "
        "agent's code changed in between they can mismatch however honest"
    ]


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_source_commit_names_the_checkout_commit_and_whether_its_source_changed(tmp_path):
    def git(*args: str) -> str:
        command = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
        return subprocess.run([*command, *args], check=True, capture_output=True, text=True).stdout

    assert source_commit(tmp_path) is None  # not a checkout, and not this distribution's
    (tmp_path / "baselines").mkdir()
    (tmp_path / "baselines" / "td3.py").write_text("gamma = 0.98\n")
    (tmp_path / "README.md").write_text("a benchmark\n")
    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "first")
    head = git("rev-parse", "HEAD").strip()
    assert source_commit(tmp_path) == {"commit": head, "modified": False}
    (tmp_path / "README.md").write_text("docs only\n")  # not code a run depends on
    assert source_commit(tmp_path) == {"commit": head, "modified": False}
    (tmp_path / "baselines" / "new_agent.py").write_text("class New: ...\n")  # not committed
    assert source_commit(tmp_path) == {"commit": head, "modified": True}
    (tmp_path / "baselines" / "new_agent.py").unlink()
    (tmp_path / "baselines" / "td3.py").write_text("gamma = 0.99\n")
    assert source_commit(tmp_path) == {"commit": head, "modified": True}


def test_a_missing_task_is_named(valid):
    valid["runs"] = [r for r in valid["runs"] if r["task"] != "FetchSlide"]
    assert_problems(valid, ("runs", "FetchSlide", "track paper", "111, 222, 333, 444, 555"))


def test_a_missing_seed_is_named(valid):
    del valid["runs"][_index(valid, "HandReach", 555)]
    assert_problems(
        valid, ("runs", "HandReach", "555", "it has 111, 222, 333, 444", "111, 222, 333, 444, 555")
    )


def test_seeds_beyond_the_track_s_are_refused(valid):
    valid["runs"].append(synthetic_run(PAPER, "HandReach", 666, 0.9))
    assert_problems(valid, ("runs[40].seed", "666", "track paper", "111, 222, 333, 444, 555"))


def test_a_budget_other_than_the_track_s_is_refused(valid):
    valid["runs"][3]["budget"] = TRACKS["quick"].budget_record()
    valid["runs"][4]["budget"]["test_episodes"] = 30  # the paper budget changed with --set
    assert_problems(
        valid,
        ("runs[3].budget.name", "'quick'", "paper budget", "epochs 50", PAPER.command()),
        ("runs[4].budget.test_episodes", "30", "120", "--set", "paper budget unchanged"),
    )


def test_an_unknown_track_is_named(valid):
    valid["track"] = "lyte"
    assert_problems(valid, ("track", "'lyte'", "paper, lite, quick, smoke"))


# -- records against the budget and against each other ---------------------------------------------
def forge_smoke_counters_as_paper(document: dict) -> None:
    """50 paper epochs claimed, with the counters a smoke run makes."""
    run = document["runs"][0]
    for record in run["epoch_records"]:
        record["env_steps"], record["updates"] = 300, 4
    run["env_steps"], run["updates"] = 300, 4


def test_counters_that_the_budget_cannot_make_are_refused(valid):
    forge_smoke_counters_as_paper(valid)
    assert_problems(
        valid,
        (
            "runs[0].epoch_records[0].env_steps",
            "300",
            "paper budget",
            "FetchPickAndPlace",
            "35,400",
        ),
    )


def test_a_summary_that_disagrees_with_its_records_is_refused(valid):
    valid["runs"][0]["success_rate"] = 1.0
    valid["runs"][0]["success_curve"][-1] = 1.0
    valid["runs"][1]["success_curve"] = valid["runs"][1]["success_curve"][:-1]
    valid["runs"][1]["success_rate"] = 0.025
    valid["runs"][2]["env_steps"] += 1
    assert_problems(
        valid,
        ("runs[0].success_curve", "epoch records' success rates"),
        ("runs[1].success_curve", "49 values", "epochs is 50", "one success rate per epoch"),
        ("runs[1].success_curve", "epoch records' success rates"),
        ("runs[1].success_rate", "0.025", "0.016666666666666666", "last epoch's"),
        ("runs[2].env_steps", "1505401", "1505400"),
    )


def test_missing_versions_are_refused(valid):
    del valid["runs"][0]["versions"]["torch"]
    valid["runs"][1]["versions"]["mujoco"] = "not installed"
    assert_problems(
        valid,
        ("runs[0].versions", "torch", "gcrl-bench run"),
        ("runs[1].versions", "mujoco", "gcrl-bench run"),
    )


def test_a_task_s_runs_are_made_at_one_version_of_the_packages_defining_the_tasks(valid):
    fetch, other = _index(valid, "FetchSlide", 333), _index(valid, "HandReach", 222)
    first = _index(valid, "FetchSlide", 111)
    valid["runs"][fetch]["versions"]["mujoco"] = "3.2.7"
    valid["runs"][other]["earlier_setups"] = [{"epochs": 3, "versions": {"minigrid": "2.3.1"}}]
    for i, run in enumerate(valid["runs"]):
        run["versions"]["torch"] = f"2.{i}.0"  # torch and numpy change bits, not the task
    first_hand = _index(valid, "HandReach", 111)
    assert_problems(
        valid,
        (
            f"runs[{fetch}].versions.mujoco",
            "'3.2.7'",
            f"runs[{first}].versions.mujoco is '1.0'",
            "FetchSlide",
            "rerun them at one",
        ),
        (
            f"runs[{other}].earlier_setups[0].versions.minigrid",
            "'2.3.1'",
            f"runs[{first_hand}].versions.minigrid is '1.0'",
            "HandReach",
            "rerun them at one",
        ),
    )


def test_a_built_in_agent_s_name_is_for_its_own_code_only(real, valid):
    valid["name"] = "BR_MHER-n3"
    assert_problems(
        valid, ("name", "'BR_MHER-n3'", "'br-mher'", "--agent br-mher", "'pkg.mod:Agent'")
    )
    document = json.loads(real.read_text())
    document["runs"][1]["config"]["relabel_prob"] = 0.5
    document["label"] = "her-tuned"
    assert_problems(
        document,
        ("label", "'her-tuned'", "labelled 'her'"),
        ("label", "'her-tuned'", "begin 'her'"),
        ("runs[1].config", "relabel_prob", "runs[0]", "a name of its own"),
        ("runs[1].config", "relabel_prob", "defaults of the built-in 'her'", "'her-tuned'"),
    )


def test_runs_of_a_built_in_agent_hold_its_settings_and_label_under_any_name(real):
    document = json.loads(real.read_text())
    document["name"] = "mine"
    assert_problems(document)
    document["agent"] = "wgcsl"  # with her's config: a replay would fail
    assert says(document, "label", "'her'", "wgcsl", "begin 'wgcsl'")
    assert says(document, "runs[0].config", "lacks wgcsl's ")
    document = json.loads(real.read_text())
    document["name"], document["label"] = "mine", "mher-n3"
    document["runs"][0]["config"]["zzz"] = 1
    assert_problems(
        document,
        ("label", "'mher-n3'", "begin 'her'"),
        ("runs[0].config", "zzz", "no setting of her"),
        ("runs[1].config", "zzz", "runs[0]", "a name of its own"),
    )


def test_a_built_in_s_settings_under_a_name_of_its_own_are_in_its_ranges(real):
    # no replay could run relabel_prob 1.5, and "False" would replay as clip_target=True
    document = json.loads(real.read_text())
    document["name"] = "mine"
    document["runs"][0]["config"]["relabel_prob"] = 1.5
    document["runs"][1]["config"]["clip_target"] = "False"
    assert says(document, "runs[0].config", "relabel_prob = 1.5", "0 <= relabel_prob <= 1")
    assert says(document, "runs[1].config", "clip_target = 'False'", "true or false")


@pytest.mark.parametrize(
    ("agent", "message"),
    [
        ("HER", ("'HER' is no agent", "'her'")),
        ("her-n3", ("'her-n3' is no agent", "'her'")),
        ("my agent", ("'my agent'", "entry-point name", "package.module:Class")),
        ("pkg:mod:Agent", ("'pkg:mod:Agent'", "package.module:Class")),
    ],
)
def test_an_agent_that_no_run_could_have_named_is_refused(valid, agent, message):
    valid["agent"] = agent
    assert_problems(valid, ("agent", *message))


def test_a_label_names_the_runs_modes(real):
    # a board takes serial, eager runs, and the label says their precision
    document = json.loads(real.read_text())
    document["name"] = "mine"
    document["label"] = "her,overlap,compile"
    assert_problems(
        document,
        *(
            ("label", "'her,overlap,compile'", f"--{mode}", "serial and eager")
            for mode in ("overlap", "compile")
        ),
    )
    document["label"] = "her,precision=bf16"
    assert_problems(document, ("label", "'her,precision=bf16'", "bf16", "the runs are fp32"))


def test_earlier_setups_stop_in_order_within_the_run(valid):
    valid["runs"][0]["earlier_setups"] = [{"epochs": 3}, {"epochs": 3}, {"epochs": 7}]
    assert_problems(valid)  # a setup resumed and stopped within an epoch made none
    valid["runs"][0]["earlier_setups"] = [{"epochs": 7}, {"epochs": 3}]
    valid["runs"][1]["earlier_setups"] = [{"epochs": 99}]
    assert_problems(
        valid,
        ("runs[0].earlier_setups", "7, 3 epochs", "no fewer epochs than the one before it"),
        ("runs[1].earlier_setups", "99 epochs", "by the run's last (50)"),
    )


def test_a_built_in_s_records_hold_its_bias_and_losses(real):
    # the board's ISB and TSB read them, and every built-in has a Q function and updates it
    document = json.loads(real.read_text())
    document["runs"][1]["epoch_records"][0]["train"] = {}
    document["runs"][0]["epoch_records"][0]["bias"] = {}
    assert_problems(
        document,
        ("runs[0].epoch_records[0].bias", "empty", "every epoch of her"),
        ("runs[1].epoch_records[0].train", "empty", "every epoch of her"),
    )


def test_a_plug_in_cannot_take_a_built_in_s_label(valid):
    valid["label"] = "mher-n3"
    assert_problems(valid, ("label", "'mher-n3'", "built-in mher", "'pkg.mod:Agent'"))


def test_a_built_in_goes_under_its_own_label_so_the_board_has_one_row_of_it(real):
    document = json.loads(real.read_text())
    document["name"] = "HER"
    assert_problems(document, ("name", "'HER'", "labelled 'her'", "submit them under that name"))


def test_a_built_in_run_with_other_settings_goes_under_a_name_of_its_own(real):
    document = json.loads(real.read_text())
    for run in document["runs"]:
        run["config"]["relabel_prob"] = 0.5
    document["name"], document["label"] = "her-p05", "her,relabel_prob=0.5"
    assert_problems(document)
    assert "her" in leaderboard.pending_builtins([document])  # no submission named her yet
    document["name"] = "mher"
    assert_problems(document, ("name", "'mher'", "--agent mher", "ran 'her'"))


def test_an_epoch_record_holds_the_trainer_s_fields_only(valid):
    valid["runs"][2]["epoch_records"][0]["note"] = "replayed elsewhere"
    assert_problems(valid, ("runs[2].epoch_records[0]", "'note'", "not allowed"))


def test_fields_of_the_wrong_type_are_problems_not_tracebacks(real):
    document = json.loads(real.read_text())
    document["track"] = ["smoke"]
    assert says(document, "track", "['smoke']", "'string'")
    document = json.loads(real.read_text())  # named for the built-in her: its config is compared
    document["runs"][0]["config"] = 5
    del document["runs"][1]["seed"]
    assert says(document, "runs[0].config", "5", "'object'")
    assert says(document, "runs[1]", "'seed'", "required")
    document = json.loads(real.read_text())
    document["runs"][0]["n_steps"] = 5
    assert_problems(
        document,
        ("runs[0].n_steps", "5", "config has n_steps 1"),
        ("runs[1].n_steps", "1", "runs[0] has 5", "share their n_steps"),
    )


def test_a_success_rate_that_no_count_of_test_episodes_makes_is_refused(valid):
    run = valid["runs"][4]
    run["epoch_records"][7]["success_rate"] = run["success_curve"][7] = 0.987654
    assert_problems(
        valid, ("runs[4].epoch_records[7].success_rate", "0.987654", "120 test episodes", "k / 120")
    )


def test_success_rates_in_float32_as_the_trainer_writes_them_are_counts(valid):
    run = valid["runs"][0]
    rates = [float(np.float32(k / 120)) for k in range(36, 36 + len(run["epoch_records"]))]
    assert rates[0] == 0.30000001192092896  # 36 / 120 in float32: 3.6e-6 from 36 in 120
    for k, (record, rate) in enumerate(zip(run["epoch_records"], rates, strict=True), 36):
        record["success_rate"], record["bias"] = rate, synthetic_bias(1.0, k, 120)
    run["success_curve"], run["success_rate"] = rates, rates[-1]
    run["bias"] = run["epoch_records"][-1]["bias"]
    assert_problems(valid)
    run["epoch_records"][3]["success_rate"] = run["success_curve"][3] = 0.3000002
    assert_problems(
        valid,
        ("runs[0].epoch_records[3].success_rate", "0.3000002", "120 test episodes", "k / 120"),
    )


def test_a_submission_is_one_config_on_each_task_with_one_n_and_precision(valid):
    first, other = _index(valid, "SawyerReachXYZ", 111), _index(valid, "SawyerReachXYZ", 333)
    valid["runs"][other]["config"]["relabel_prob"] = 0.5  # a seed's run tuned apart
    valid["runs"][3]["n_steps"] = valid["runs"][3]["config"]["n_steps"] = 5
    valid["runs"][4]["precision"] = "bf16"
    assert_problems(
        valid,
        ("runs[3].config", "n_steps", "runs[0]", "a name of its own"),
        ("runs[3].n_steps", "5", "runs[0] has 3", "share their n_steps"),
        ("runs[4].precision", "'bf16'", "runs[0] has 'fp32'", "share their precision"),
        (f"runs[{other}].config", "relabel_prob", f"runs[{first}]", "a name of its own"),
    )


def test_absurd_numbers_and_blank_text_are_refused_by_the_schema(valid):
    valid["runs"][0]["isb"] = valid["runs"][0]["bias"]["isb"] = 1e308
    valid["authors"] = ["  "]
    valid["description"] = "\n"
    assert says(valid, "authors[0]", "'  '", "does not match")
    assert says(valid, "description", "'\\n'", "does not match")
    assert says(valid, "runs[0].isb", "1e+308", "maximum of 1000000.0")
    valid["runs"][1]["epoch_records"][0]["success_rate"] = 1e308  # counted, it would overflow
    valid["runs"][2]["torch_threads"] = 10**9  # a replay would ask torch for as many
    valid["runs"][3]["wall_time"] = 1e300
    assert says(valid, "runs[1].epoch_records[0].success_rate", "1e+308", "maximum of 1")
    assert says(valid, "runs[2].torch_threads", "1000000000", "maximum of 1024")
    assert says(valid, "runs[3].wall_time", "1e+300", "maximum of 100000000.0")


def test_a_link_no_browser_opens_and_an_author_named_twice_are_refused(valid):
    valid["link"], valid["authors"] = "http://[::1", ["A. Person", "A. Person"]
    assert_problems(
        valid,
        ("authors", "twice", "give each once"),
        ("link", "'http://[::1'", "no address a browser can open"),
    )


def test_texts_the_board_shows_hold_no_control_characters(valid):
    valid["description"] = "two lines\nand a\ttab"
    assert_problems(valid)
    valid["description"] = "red \x1b[31m"
    valid["authors"] = ["A. Person", "ring\x07", "mirror\u202e"]
    assert_problems(
        valid,
        ("authors[1]", "'\\x07'", "plain text"),
        ("authors[2]", "'\\u202e'", "plain text"),
        ("description", "'\\x1b'", "plain text"),
    )


@pytest.mark.parametrize("created", ["yesterday", "2026-13-01T00:00:00+00:00", "2026-12-15T10:00"])
def test_created_must_be_a_time_with_its_utc_offset(valid, created):
    valid["created"] = created
    assert_problems(
        valid, ("created", repr(created), "UTC offset", "'2026-12-15T21:16:22+00:00'", "submit")
    )


def test_a_file_over_the_size_cap_is_refused_unread(tmp_path, monkeypatch, capsys):
    path = tmp_path / "big.json"
    path.write_text(" " * 2000 + "{}")
    monkeypatch.setattr(submission, "MAX_BYTES", 1000)
    assert main(["leaderboard", "validate", str(path)]) == 1
    assert "big.json: over the 1,000 bytes a submission may have" in capsys.readouterr().out


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
def test_files_that_are_no_json_are_refused_without_a_traceback(tmp_path, capsys):
    (tmp_path / "zero.json").symlink_to("/dev/zero")  # endless, and its stat says 0 bytes
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp_path / "twice.json").write_text('{"name": "a", "name": "b"}')
    expected = {
        "zero.json": "not a regular file; give a submission's .json file",
        "deep.json": "not a readable JSON file (nested too deeply)",
        "twice.json": "not a readable JSON file (the key 'name' is given twice in one object)",
    }
    for name, message in expected.items():
        assert main(["leaderboard", "validate", str(tmp_path / name)]) == 1
        assert f"{name}: {message}" in capsys.readouterr().out


def test_bad_types_are_reported_with_their_paths_all_at_once(valid):
    seed_run = _index(valid, "SawyerReachXYZ", 333)
    valid["runs"][seed_run]["seed"] = "333"
    valid["runs"][0]["success_curve"][7] = "high"
    valid["authors"] = "me"
    del valid["link"]
    assert [p.path for p in validation.validate(valid)][:3] == ["(top level)", "authors", "runs"]
    assert says(valid, "(top level)", "'link'", "required")
    assert says(valid, "authors", "'me'", "'array'")
    assert says(valid, "runs", "SawyerReachXYZ", "333", "111, 222, 333, 444, 555")
    assert says(valid, "runs[0].success_curve[7]", "'high'", "'number'")
    assert says(valid, f"runs[{seed_run}].seed", "'333'", "'integer'")
    valid["runs"][seed_run]["seed"] = 333.0  # JSON Schema's own "integer" takes it
    assert says(valid, f"runs[{seed_run}].seed", "333.0", "'integer'")


def test_a_whole_float_is_no_counter(valid):
    # the counter checks skip a record whose epoch is no integer: the schema must refuse 1.0
    for record in valid["runs"][0]["epoch_records"]:
        record["epoch"] = float(record["epoch"])
        record["env_steps"], record["updates"] = 123, 7
    valid["runs"][1]["config"]["random_episodes"] = 100.0
    assert says(valid, "runs[0].epoch_records[0].epoch", "1.0", "'integer'")
    assert says(valid, "runs[1].config.random_episodes", "100.0", "whole number")
    for record in valid["runs"][0]["epoch_records"]:
        record["epoch"] = int(record["epoch"])
    assert says(valid, "runs[0].epoch_records[0].env_steps", "123", "after 1 epoch(s)")


def test_a_number_beyond_a_float_s_range_is_refused_as_it_is_read(valid, tmp_path, capsys):
    # read as inf, it would pass every check that skips what is no finite number
    path = tmp_path / "huge.json"
    path.write_text(json.dumps(valid).replace('"wall_time": ', '"wall_time": 1e400, "x": ', 1))
    assert main(["leaderboard", "validate", str(path)]) == 1
    assert "huge.json: not a readable JSON file (1e400 is beyond a float's range)" in (
        capsys.readouterr().out
    )


def test_a_bias_holds_the_twelve_numbers_the_harness_writes_or_none(valid):
    record = valid["runs"][0]["epoch_records"][2]
    record["bias"]["bonus"] = 1.0
    del record["bias"]["tsb_abs_failure"]
    assert says(valid, "runs[0].epoch_records[2].bias", "'bonus'", "is not one of")
    record["bias"].pop("bonus")
    assert_problems(
        valid, ("runs[0].epoch_records[2].bias", "lacks tsb_abs_failure", "all 12", "or none")
    )


def test_a_summary_s_bias_names_the_keys_that_differ_from_its_last_record(valid):
    valid["runs"][0]["bias"] = {**valid["runs"][0]["bias"], "tsb_abs": 9.0}
    assert_problems(valid, ("runs[0].bias", "last epoch record", "tsb_abs (9.0 here, 1.0 there)"))


def test_the_setup_of_a_run_and_of_its_earlier_setups_is_checked_field_by_field(valid):
    valid["runs"][0]["earlier_setups"] = [{"epochs": 2, "anything": 1, "versions": "x"}]
    valid["runs"][1]["versions"]["torch"] = "9" * 300
    valid["runs"][2]["epoch_records"][0]["train"]["q" * 100] = 1.0
    assert says(valid, "runs[0].earlier_setups[0]", "'anything'", "not allowed")
    assert says(valid, "runs[0].earlier_setups[0].versions", "'x'", "'object'")
    assert says(valid, "runs[1].versions.torch", "'999")
    assert says(valid, "runs[2].epoch_records[0].train", "'qqq")


def test_a_message_quoting_a_huge_field_stays_short_and_ends_with_what_is_wrong(valid):
    valid["runs"][0]["task"] = "T" * 200_000
    problems = validation.validate(valid)
    assert problems and all(len(str(p)) < 1000 for p in problems)
    assert any(p.message.endswith("its tasks are " + ", ".join(PAPER.tasks)) for p in problems)


def test_a_plugin_run_s_agent_code_is_checked_field_by_field(valid):
    for run in valid["runs"]:
        run["agent_code"] = {"agent": "pkg.mod:Agent", "sha256": "c" * 64, "distribution": None}
    assert_problems(valid)
    valid["runs"][1]["agent_code"]["sha256"] = "c" * 12
    del valid["runs"][2]["agent_code"]["distribution"]
    assert_problems(
        valid,
        ("runs[1].agent_code.sha256", f"'{'c' * 12}'", "[0-9a-f]{64}"),
        ("runs[2].agent_code", "'distribution'", "required"),
    )


def test_a_duplicated_run_is_reported(valid):
    duplicate = _index(valid, "FetchPickAndPlace", 333)
    valid["runs"].append(copy.deepcopy(valid["runs"][duplicate]))
    assert_problems(
        valid,
        (
            "runs[40]",
            f"runs[{duplicate}]",
            "FetchPickAndPlace, seed 333",
            "one run per task and seed",
        ),
    )


def test_one_mistake_on_every_run_is_one_line(valid, tmp_path, capsys):
    for run in valid["runs"]:
        run["versions"].pop("numpy")
    write_json(tmp_path / "v.json", valid)
    assert main(["leaderboard", "validate", str(tmp_path / "v.json")]) == 1
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and out[0] == f"{tmp_path / 'v.json'}: 40 problem(s)"
    assert out[1].startswith(
        "  runs[*].versions (40 times: runs[0].versions, runs[1].versions, runs[2].versions, ...): "
    )
    assert "numpy" in out[1]


def test_the_name_and_link_patterns_are_the_schema_s():
    schema = submission.load_schema()
    assert schema["properties"]["name"]["pattern"] == submission.NAME_PATTERN
    assert schema["properties"]["link"]["pattern"] == submission.LINK_PATTERN
    assert schema["properties"]["format"]["const"] == submission.FORMAT


def test_a_wheel_install_validates_a_submission(valid, tmp_path):
    repo = Path(__file__).resolve().parents[1]
    source = tmp_path / "source"  # setuptools builds in the tree: keep the checkout clean
    shutil.copytree(
        repo,
        source,
        ignore=shutil.ignore_patterns(".git", ".venv", "build", "results", "*.egg-info"),
    )
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(source),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = tmp_path.glob("gcrl_bench-*.whl")
    installed = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(installed)  # what pip puts in site-packages
    write_json(tmp_path / "good.json", valid)
    check = (
        "import sys, gcrl_bench.board.submission as s; print(s.__file__); "
        "from gcrl_bench.cli.main import main; "
        "sys.exit(main(['leaderboard', 'validate', 'good.json']))"
    )
    done = subprocess.run(
        [sys.executable, "-c", check],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(installed)},
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    assert done.stdout.startswith(str(installed))  # the wheel's code, not the checkout's
    assert "good.json: valid" in done.stdout


# -- forensics: the few cheap checks of how the numbers came about ---------------------------------
def test_one_run_s_records_under_two_seeds_are_refused(valid):
    source, target = _index(valid, "HandReach", 111), _index(valid, "HandReach", 444)
    valid["runs"][target] = {**copy.deepcopy(valid["runs"][source]), "seed": 444}
    assert_problems(
        valid,
        (f"runs[{target}].epoch_records", f"runs[{source}]", "HandReach seed 111", "own records"),
    )


def test_every_committed_run_measured_numbers_of_its_own():
    # what keeps the copy check from refusing honest runs, or passing them unchecked: each run of
    # the committed board measured fractions, and no two runs measured the same
    board = Path(__file__).parents[1] / "leaderboard" / "submissions"
    runs = [run for path in board.glob("*/*.json") for run in json.loads(path.read_text())["runs"]]
    measured = [forensics.measured(run) for run in runs]
    assert len(runs) >= 90 and None not in measured
    assert len(set(measured)) == len(runs)


def test_a_copy_is_refused_with_its_keys_reordered_or_under_another_task(valid):
    source, target = (
        _index(valid, "FetchPickAndPlace", 111),
        _index(valid, "FetchPickAndPlace", 444),
    )
    copied = {**copy.deepcopy(valid["runs"][source]), "seed": 444}
    copied["epoch_records"] = [dict(reversed(r.items())) for r in copied["epoch_records"]]
    valid["runs"][target] = copied
    assert_problems(
        valid,
        (f"runs[{target}].epoch_records", f"runs[{source}]", "FetchPickAndPlace seed 111"),
    )
    valid = synthetic_submission("good", lambda t, s: 0.1 * (t % 5) + 0.02 * s)
    source, target = _index(valid, "FetchPickAndPlace", 111), _index(valid, "FetchSlide", 111)
    valid["runs"][target] = {**copy.deepcopy(valid["runs"][source]), "task": "FetchSlide"}
    assert_problems(  # the two tasks' counters agree: only the copy check tells
        valid,
        (f"runs[{target}].epoch_records", f"runs[{source}]", "FetchPickAndPlace seed 111"),
    )


def test_runs_that_measured_no_fraction_are_no_copies_of_each_other(valid):
    for run in valid["runs"]:  # an agent without a Q function, whose losses are whole numbers
        for record in run["epoch_records"]:
            record["bias"], record["train"] = {}, {"critic": 0.0}
        run["bias"], run["isb"], run["tsb"] = {}, None, None
    assert_problems(valid)


def test_wall_times_that_do_not_grow_are_refused(valid):
    valid["runs"][0]["epoch_records"][5]["wall_time"] = 1.0
    assert_problems(
        valid,
        ("runs[0].epoch_records[5].wall_time", "1.0", "epoch 5's", "since the run began"),
    )


# -- submit ----------------------------------------------------------------------------------------
def test_submit_writes_nothing_invalid(smoke_results, tmp_path, capsys):
    out = tmp_path / "sub" / "her.json"
    meta = ["--authors", "me", "--link", "https://example.org", "--description", "d"]
    argv = ["submit", str(smoke_results), "--name", "her", "--out", str(out), *meta]
    assert main([*argv, "--track", "quick"]) == 1
    printed = capsys.readouterr().out
    assert "not written: the runs of her are not a valid submission to track quick" in printed
    assert "runs[*].budget.name (2 times: runs[0].budget.name, runs[1].budget.name): 'smoke'" in (
        printed
    )
    assert not out.exists() and not out.parent.exists()
    assert main([*argv, "--track", "lyte"]) == 2
    assert "unknown track 'lyte'" in capsys.readouterr().err


def test_submit_leaves_out_the_seeds_the_track_does_not_have(smoke_results, tmp_path, capsys):
    # a results folder may hold more seeds than the track's: submit bundles the track's only
    results = tmp_path / "results"
    shutil.copytree(smoke_results, results)
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--budget", "smoke"]
    assert main([*argv, "--seed", "333", "--out", str(results), "--no-report"]) == 0
    meta = ["--authors", "me", "--link", "https://example.org", "--description", "d"]
    out = tmp_path / "her.json"
    argv = ["submit", str(results), "--name", "her", "--track", "smoke", "--out", str(out)]
    assert main([*argv, *meta]) == 0
    assert "left out: FetchReach seed 333 (not a seed of track smoke)" in capsys.readouterr().out
    assert [run["seed"] for run in json.loads(out.read_text())["runs"]] == [111, 222]


def test_submit_of_no_run_the_track_takes_says_so_first(smoke_results, tmp_path, capsys):
    meta = ["--authors", "me", "--link", "https://example.org", "--description", "d"]
    argv = ["submit", str(smoke_results), "--name", "her", "--track", "paper"]
    assert main([*argv, "--out", str(tmp_path / "her.json"), *meta]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds no run of her that track paper takes (its tasks " in err
    assert "left out: FetchReach seed 111 (not a task of track paper), FetchReach seed 222" in err
    assert not (tmp_path / "her.json").exists()


def test_submit_of_a_missing_folder_says_it_is_missing_and_smoke_is_not_for_the_board(
    smoke_results, tmp_path, capsys
):
    meta = ["--authors", "me", "--link", "https://example.org", "--description", "d"]
    argv = ["submit", str(tmp_path / "nope"), "--name", "her", "--track", "smoke", *meta]
    assert main([*argv, "--out", str(tmp_path / "her.json")]) == 2
    assert f"{tmp_path / 'nope'} is no folder; give the --out folder" in capsys.readouterr().err
    argv[1] = str(smoke_results)
    assert main([*argv, "--out", str(tmp_path / "her.json")]) == 0
    assert (
        capsys.readouterr()
        .out.rstrip()
        .endswith(
            "track smoke is for trying the tools: the public board takes paper, lite and quick"
        )
    )


def test_submit_refuses_a_folder_or_an_existing_file_as_out(smoke_results, tmp_path, capsys):
    meta = ["--authors", "me", "--link", "https://example.org", "--description", "d"]
    argv = ["submit", str(smoke_results), "--name", "her", "--track", "smoke", *meta]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert f"--out {tmp_path} is a folder" in capsys.readouterr().err
    (tmp_path / "x.json").write_text("keep")
    assert main([*argv, "--out", str(tmp_path / "x.json")]) == 2
    assert "exists; pass --force to replace it" in capsys.readouterr().err
    assert (tmp_path / "x.json").read_text() == "keep"
    assert main([*argv, "--out", str(tmp_path / "x.json"), "--force"]) == 0
    os.mkfifo(tmp_path / "pipe")  # --force would rename the submission over it (or /dev/full)
    assert main([*argv, "--out", str(tmp_path / "pipe"), "--force"]) == 2
    assert "exists and is not a file" in capsys.readouterr().err
    assert stat.S_ISFIFO((tmp_path / "pipe").stat().st_mode)
    # with --force, a record of the runs being bundled would be replaced by the submission
    final = next(smoke_results.glob("runs/*/*/seed111/final.json"))
    before = final.read_bytes()
    assert main([*argv, "--out", str(final), "--force"]) == 2
    assert f"--out {final} is inside the results folder {smoke_results}" in capsys.readouterr().err
    assert final.read_bytes() == before


def test_submit_refuses_no_authors_or_a_blank_description(smoke_results, tmp_path, capsys):
    argv = ["submit", str(smoke_results), "--name", "her", "--track", "smoke"]
    argv += ["--link", "https://example.org", "--out", str(tmp_path / "her.json")]
    assert main([*argv, "--authors", " , ", "--description", "d"]) == 2
    assert "--authors ' , ' names nobody; give comma-separated names" in capsys.readouterr().err
    assert main([*argv, "--authors", "me", "--description", " "]) == 2
    assert "--description is blank; give a sentence or two" in capsys.readouterr().err
    assert not (tmp_path / "her.json").exists()


@pytest.mark.parametrize(
    "name, link, error",
    [
        ("a/b", "https://example.org", "name 'a/b' cannot be a file name; use 1 to 64 letters"),
        ("her", "ftp://example.org", "link 'ftp://example.org' is not an http or https address"),
        ("her", "https://", "link 'https://' is not an http or https address"),
    ],
)
def test_submit_refuses_a_bad_name_or_link(smoke_results, tmp_path, capsys, name, link, error):
    argv = ["submit", str(smoke_results), "--track", "smoke", "--authors", "me"]
    argv += ["--description", "d", "--out", str(tmp_path / "her.json")]
    assert main([*argv, "--name", name, "--link", link]) == 2
    assert error in capsys.readouterr().err
    assert not (tmp_path / "her.json").exists()


# -- build -----------------------------------------------------------------------------------------
def _mean_heavy(t: int, s: int) -> float:
    """Full success on three tasks, none on five: mean 0.375, but IQM 0.25 (the middle half)."""
    return 1.0 if t < 3 else 0.0


def _steady(t: int, s: int) -> float:
    """About 0.3 everywhere: mean and IQM 0.3."""
    return 0.28 + 0.01 * s


def _put(folder: Path, document: dict) -> Path:
    path = folder / "submissions" / document["track"] / f"{document['name']}.json"
    write_json(path, document)
    return path


@pytest.fixture
def board_folder(tmp_path):
    folder = tmp_path / "leaderboard"
    _put(folder, synthetic_submission("steady", _steady, isb=None))
    _put(folder, synthetic_submission("mean-heavy", _mean_heavy))
    _put(folder, synthetic_submission("fast", lambda t, s: 1.0, track=QUICK))
    return folder


def test_build_ranks_each_track_by_iqm_and_writes_the_tables_and_plots(board_folder):
    written = leaderboard.build(board_folder, reps=200)
    assert sorted(p.name for p in written) == [
        "README.md",
        "index.html",
        "paper-aggregates.png",
        "paper-profiles.png",
        "quick-aggregates.png",
        "quick-profiles.png",
    ]
    board = leaderboard.compute(leaderboard.load_entries(board_folder), reps=200)
    paper, quick, lite = board.tracks  # the tracks with submissions first
    assert not lite.rows and lite.track.name == "lite"
    assert [row.name for row in paper.rows] == ["steady", "mean-heavy"]  # the mean says otherwise
    steady, heavy = paper.rows
    assert steady.aggregates["IQM"].value == pytest.approx(0.30)
    assert (heavy.aggregates["IQM"].value, heavy.aggregates["Mean"].value) == pytest.approx(
        (0.25, 0.375)
    )
    assert heavy.aggregates["Optimality Gap"].value == pytest.approx(0.625)
    assert 0.28 <= steady.aggregates["IQM"].low < 0.30 < steady.aggregates["IQM"].high <= 0.32
    assert heavy.tasks["FetchPickAndPlace"].value == 1.0 and heavy.tasks["GridEmpty50"].value == 0.0
    assert (heavy.isb, heavy.tsb) == (1.0, -1.0) and np.isnan(steady.isb)  # no Q function
    # the quick track scores the mean over epochs: a linear climb to 1.00 over 5 epochs is 0.5
    assert [row.name for row in quick.rows] == ["fast"]
    assert quick.rows[0].tasks["FetchReach"].value == pytest.approx(0.5)
    assert run_score(QUICK, [0.0, 0.25, 0.5, 0.75, 1.0]) == 0.5

    readme = (board_folder / "README.md").read_text()
    # the tracks with submissions first, the explanation once, each track's own line short
    assert readme.index("## Track: paper") < readme.index("## Track: quick")
    assert readme.index("## Track: quick") < readme.index("## Track: lite")
    assert readme.count("stratified-bootstrap") == 1
    assert readme.count("Ranked by the IQM of") == 3
    assert all(len(line) < 400 for line in readme.splitlines() if "Ranked by the IQM" in line)
    rows = [line for line in readme.splitlines() if line.startswith(("| 1 ", "| 2 "))]
    assert rows[0].startswith("| 1 | [steady](https://example.org/paper) | 0.30 [")
    assert rows[1].startswith("| 2 | [mean-heavy](https://example.org/paper) | 0.25 [")
    assert "| 0.38 [" in rows[1] and "| 1.00 | -1.00 |" in rows[1] and "| n/a | n/a |" in rows[0]
    assert rows[2].startswith("| 1 | [fast](https://example.org/paper) | 0.50 ")
    assert "![paper aggregates](plots/paper-aggregates.png)" in readme
    paper_section = readme[readme.index("## Track: paper") : readme.index("## Track: quick")]
    assert "Pending, no submission yet: br-mher, her, is-mher, mher, " in paper_section
    page = (board_folder / "index.html").read_text()
    assert page.index('data-name="steady"') < page.index('data-name="mean-heavy"')
    assert '<img src="plots/quick-profiles.png"' in page
    assert "http" not in page.replace("https://example.org/paper", "")  # nothing from the network


def test_user_text_cannot_break_the_markdown(board_folder):
    evil = synthetic_submission("evil", _steady, track=QUICK)
    evil["authors"] = ["<img src=x onerror=alert(1)> | x"]
    evil["description"] = "a | b ](javascript:alert(1)) <script>"
    evil["link"] = "https://example.org/a)|b<c>"
    _put(board_folder, evil)
    leaderboard.build(board_folder, reps=10, draw=False)
    readme = (board_folder / "README.md").read_text()
    assert "<img" not in readme and "<script" not in readme
    row = next(line for line in readme.splitlines() if line.startswith("| evil "))
    assert row.count(" | ") == 5  # six cells: no | of the user's splits one
    assert "a \\| b \\]\\(javascript:alert\\(1\\)\\) &lt;script\\>" in row
    assert "[evil](https://example.org/a%29%7Cb%3Cc%3E)" in readme


def test_build_refuses_invalid_submissions_and_lists_every_problem(board_folder):
    broken = synthetic_submission("broken", _steady)
    broken["runs"][0]["budget"]["epochs"] = 10
    _put(board_folder, broken)
    renamed = _put(board_folder, synthetic_submission("other", _steady))
    renamed.rename(renamed.with_name("renamed.json"))
    write_json(board_folder / "submissions" / "loose.json", {})
    with pytest.raises(leaderboard.LeaderboardError) as error:
        leaderboard.build(board_folder, reps=10)
    message = str(error.value)
    assert "broken.json: runs[0].budget.epochs: 10, " in message
    assert "renamed.json: name: 'other', but the file is renamed.json" in message
    assert "loose.json: in no track's folder; move it to submissions/<track>/" in message
    assert not (board_folder / "README.md").exists()


def test_build_refuses_one_submission_s_runs_under_another_name(board_folder):
    _put(
        board_folder, {**synthetic_submission("steady", _steady, isb=None), "name": "steady-again"}
    )
    with pytest.raises(leaderboard.LeaderboardError) as error:
        leaderboard.build(board_folder, reps=10)
    message = str(error.value)
    assert "submissions/paper/steady-again.json and submissions/paper/steady.json" in message
    assert "40 run(s) (FetchPickAndPlace seed 111, FetchPickAndPlace seed 222, " in message
    assert "keep them in one" in message


def test_build_refuses_a_verification_of_no_submission(board_folder):
    write_json(board_folder / "verified" / "paper" / "ghost.json", {"sha256": "0" * 64})
    with pytest.raises(leaderboard.LeaderboardError) as error:
        leaderboard.build(board_folder, reps=10)
    assert (
        f"{board_folder / 'verified' / 'paper' / 'ghost.json'}: verifies no submission (there is "
        "no submissions/paper/ghost.json); delete it"
    ) in str(error.value)


def test_build_refuses_a_missing_folder(tmp_path, capsys):
    assert main(["leaderboard", "build", "--dir", str(tmp_path / "nope")]) == 2
    assert "is not a leaderboard folder (it has no submissions/ folder)" in capsys.readouterr().err
    assert not (tmp_path / "nope").exists()
    assert main(["leaderboard", "build", "--dir", str(tmp_path)]) == 2  # no submissions/ in it
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit) as exit_:
        main(["leaderboard", "build", "--dir", str(tmp_path), "--reps", "0"])
    assert exit_.value.code == 2


def test_an_empty_leaderboard_lists_every_built_in_as_pending(tmp_path):
    from gcrl_bench.run.plugins import builtin_agents

    (tmp_path / "submissions").mkdir()
    leaderboard.build(tmp_path)
    readme = (tmp_path / "README.md").read_text()
    assert readme.count("No submissions yet.") == 3  # paper, lite and quick
    assert f"no submission yet: {', '.join(builtin_agents())}." in readme
    assert "No submissions yet." in (tmp_path / "index.html").read_text()
    assert not (tmp_path / "plots").exists()


def _smoke_rows(board: Path) -> tuple:
    tracks = leaderboard.compute(leaderboard.load_entries(board), reps=10).tracks
    return next(tb for tb in tracks if tb.track.name == "smoke").rows


def _smoke_board(real: Path, tmp_path: Path) -> tuple[Path, Path]:
    """A board folder holding the real smoke submission: (the board, the submission's path)."""
    board = tmp_path / "board"
    path = board / "submissions" / "smoke" / "her.json"
    path.parent.mkdir(parents=True)
    shutil.copy(real, path)
    return board, path


def test_a_recorded_verification_marks_the_entry_until_the_file_changes(real, tmp_path, capsys):
    board, path = _smoke_board(real, tmp_path)
    argv = ["leaderboard", "verify", str(path), "--epochs", "1", "--record", "--dir", str(board)]
    assert main(argv) == 0
    assert "2 of 2 runs match" in capsys.readouterr().out
    (row,) = _smoke_rows(board)
    assert str(row.verified).startswith("2 of 2 runs x 1 of 2 epochs (torch ")
    code = source_commit()  # the checkout the tests run from, if it is one
    tail = f", gcrl-bench {code['commit'][:7]})" if code else ")"
    assert str(row.verified).endswith(f", {cpu()['kernels']} kernels{tail}")
    assert row.verified.coverage == "2/2 runs, 1/2 epochs"  # what the table shows
    assert row.verified.share == 0.5  # what the table sorts it by: "yes" 1, "no" 0
    document = json.loads(path.read_text())
    document["description"] = "changed after the replay"
    write_json(path, document)
    (row,) = _smoke_rows(board)
    assert row.verified is None


def test_the_board_says_where_a_replay_matched_within_tolerances_only(real, tmp_path, capsys):
    board, path = _smoke_board(real, tmp_path)
    argv = ["leaderboard", "verify", str(path), "--epochs", "2", "--record", "--dir", str(board)]
    assert main([*argv, "--check", "tolerance"]) == 0
    capsys.readouterr()
    (row,) = _smoke_rows(board)
    assert row.verified.coverage == "yes (within tolerances)"
    assert str(row.verified).endswith("; 2 of 2 checked within tolerances, not exactly)")


def test_a_submission_can_be_verified_a_few_seeds_at_a_time_on_one_setup(
    real, tmp_path, capsys, monkeypatch
):
    code = {"commit": "0123456789abcdef0123456789abcdef01234567", "modified": False}
    monkeypatch.setattr("gcrl_bench.board.verify.loaded_code", lambda: code)  # a clean checkout's
    board, path = _smoke_board(real, tmp_path)
    record_path = board / "verified" / "smoke" / "her.json"
    replay = ["leaderboard", "verify", str(path), "--record", "--dir", str(board)]

    def replayed() -> list[tuple[int, int]]:
        return [(run["seed"], run["epochs"]) for run in json.loads(record_path.read_text())["runs"]]

    assert main([*replay, "--seed", "222", "--epochs", "2"]) == 0
    assert replayed() == [(222, 2)]
    capsys.readouterr()
    assert main([*replay, "--seed", "111", "--epochs", "1"]) == 0
    assert capsys.readouterr().out.endswith(
        f"recorded: {record_path}, with 1 run(s) its earlier record replayed on this setup\n"
    )
    assert replayed() == [(111, 1), (222, 2)]  # in the file's order
    assert main([*replay, "--epochs", "1"]) == 0
    assert replayed() == [(111, 1), (222, 2)]  # a shorter replay keeps the longer one
    (row,) = _smoke_rows(board)
    assert row.verified.coverage == "2/2 runs, 1/2 epochs"  # the fewest epochs of any run
    assert main([*replay, "--seed", "111", "--epochs", "2"]) == 0
    (row,) = _smoke_rows(board)
    assert row.verified.coverage == "yes"  # every run to its last epoch, in three replays
    elsewhere = json.loads(record_path.read_text())
    elsewhere["cpu"] = {"model": "another CPU", "kernels": "AVX512"}
    write_json(record_path, elsewhere)
    assert main([*replay, "--seed", "222", "--epochs", "1"]) == 0
    assert replayed() == [(222, 1)]  # one record vouches for one setup: another's is replaced
    elsewhere = json.loads(record_path.read_text())
    elsewhere["runs"][0]["matches"] = False  # not what --record writes
    write_json(record_path, elsewhere)
    assert main([*replay, "--seed", "111", "--epochs", "1"]) == 0
    assert replayed() == [(111, 1)]
    code["modified"] = True  # a checkout with changes: which, the records cannot tell apart
    assert main([*replay, "--seed", "222", "--epochs", "1"]) == 0
    assert main([*replay, "--seed", "111", "--epochs", "1"]) == 0
    assert replayed() == [(111, 1)]


def test_a_verification_record_of_runs_or_epochs_the_submission_lacks_stops_the_build(
    real, tmp_path
):
    board, path = _smoke_board(real, tmp_path)
    forged = [
        {"task": "FetchReach", "seed": 111, "epochs": 2, "matches": True},
        {"task": "FetchReach", "seed": 111, "epochs": 2, "matches": True},
        {"task": "FetchReach", "seed": 999, "epochs": 2, "matches": True},
        {"task": "FetchReach", "seed": 222, "epochs": 5, "matches": "yes"},
        {"task": ["FetchReach"], "seed": 111, "epochs": 1, "matches": True},
    ]
    record = {"sha256": digest(path), "versions": {"torch": "2.13.0"}, "runs": forged}
    write_json(
        board / "verified" / "smoke" / "her.json", {**record, "submission": "quick/her.json"}
    )
    with pytest.raises(leaderboard.LeaderboardError) as error:
        leaderboard.load_entries(board)
    assert str(error.value).splitlines()[1:] == [
        "  runs[1]: FetchReach seed 111 is listed twice",
        "  runs[2]: FetchReach seed 999 is no run of the submission",
        "  runs[3].epochs: 5, but the run has epochs 1 to 2",
        "  runs[3].matches: 'yes', not true or false",
        "  runs[4]: task ['FetchReach'], seed 111 is no task and seed",
        "  submission: 'quick/her.json', not 'smoke/her.json'",
    ]
    write_json(board / "verified" / "smoke" / "her.json", {**record, "runs": [], "versions": "x"})
    with pytest.raises(leaderboard.LeaderboardError, match="versions 'x' names no package"):
        leaderboard.load_entries(board)


def test_the_committed_leaderboard_is_what_build_makes_of_the_committed_files(tmp_path):
    repo = Path(__file__).resolve().parents[1] / "leaderboard"
    for part in ("submissions", "verified"):
        if (repo / part).exists():
            shutil.copytree(repo / part, tmp_path / part)
    (tmp_path / "submissions").mkdir(exist_ok=True)
    leaderboard.build(tmp_path, draw=False)
    for name in ("README.md", "index.html"):
        assert (tmp_path / name).read_text() == (repo / name).read_text(), (
            f"leaderboard/{name} is stale: run gcrl-bench leaderboard build and commit it"
        )


# -- the page in a browser -------------------------------------------------------------------------
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SORT_CLICKS = """<script>
(function () {
  var orders = {};
  var table = document.getElementById("board-paper");
  function names() {
    return Array.prototype.map.call(table.querySelectorAll("tbody tr"),
                                    function (tr) { return tr.getAttribute("data-name"); });
  }
  function click(title) {
    Array.prototype.find.call(table.querySelectorAll("th button"),
                              function (b) { return b.textContent === title; }).click();
    return names();
  }
  orders.initial = names();
  orders.agent = click("agent");
  orders.agentAgain = click("agent");
  orders.iqm = click("IQM");
  orders.iqmAgain = click("IQM");
  orders.mean = click("Mean");
  orders.isb = click("ISB");
  orders.isbAgain = click("ISB");
  var pre = document.createElement("pre");
  pre.id = "orders";
  pre.textContent = JSON.stringify(orders);
  document.body.appendChild(pre);
})();
</script>"""


def _dump_dom(page: Path) -> str:
    """The page's DOM after its scripts ran, from headless Chromium."""
    with tempfile.TemporaryDirectory() as profile:
        flags = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={profile}",
            "--dump-dom",
        ]
        done = subprocess.run(
            [CHROMIUM, *flags, page.as_uri()],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "HOME": profile},
        )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _table_rows(dom: str, table_id: str) -> list[list[str]]:
    from html.parser import HTMLParser

    class Rows(HTMLParser):
        def __init__(self):
            super().__init__()
            self.rows, self.cell, self.in_table, self.in_body = [], None, False, False

        def handle_starttag(self, tag, attrs):
            if tag == "table":
                self.in_table = dict(attrs).get("id") == table_id
            elif tag == "tbody" and self.in_table:
                self.in_body = True
            elif tag == "tr" and self.in_body:
                self.rows.append([])
            elif tag == "td" and self.in_body:
                self.cell = ""

        def handle_endtag(self, tag):
            if tag == "td" and self.cell is not None:
                self.rows[-1].append(self.cell)
                self.cell = None
            elif tag in ("tbody", "table"):
                self.in_body = False

        def handle_data(self, data):
            if self.cell is not None:
                self.cell += data

    parser = Rows()
    parser.feed(dom)
    return parser.rows


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH: apt-get install chromium")
def test_the_page_shows_the_tables_and_sorts_by_their_headers_in_headless_chromium(board_folder):
    leaderboard.build(board_folder, reps=200, draw=False)
    page = board_folder / "index.html"
    dom = _dump_dom(page)
    rows = _table_rows(dom, "board-paper")
    assert [row[:2] for row in rows] == [["1", "steady"], ["2", "mean-heavy"]]
    assert rows[0][2].startswith("0.30 [") and rows[1][3].startswith("0.38 [")
    assert rows[1][6:8] == ["1.00", "-1.00"] and rows[0][6:8] == ["n/a", "n/a"]
    assert len(rows[0]) == 2 + 4 + 2 + len(PAPER.tasks) + 3
    assert [row[:2] for row in _table_rows(dom, "board-quick")] == [["1", "fast"]]

    clicked = board_folder / "clicked.html"
    clicked.write_text(page.read_text().replace("</body>", SORT_CLICKS + "</body>"))
    dom = _dump_dom(clicked)
    orders = json.loads(dom.split('<pre id="orders">')[1].split("</pre>")[0])
    assert orders == {
        "initial": ["steady", "mean-heavy"],
        "agent": ["mean-heavy", "steady"],  # text, A to Z first
        "agentAgain": ["steady", "mean-heavy"],
        "iqm": ["steady", "mean-heavy"],  # higher is better: best first
        "iqmAgain": ["mean-heavy", "steady"],
        "mean": ["mean-heavy", "steady"],
        "isb": ["mean-heavy", "steady"],  # steady has no ISB: n/a goes last
        "isbAgain": ["mean-heavy", "steady"],  # in either direction
    }


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH: apt-get install chromium")
def test_the_empty_page_loads_in_headless_chromium(tmp_path):
    (tmp_path / "submissions").mkdir()
    leaderboard.build(tmp_path)
    rows = _table_rows(_dump_dom(tmp_path / "index.html"), "board-paper")
    assert rows == [["No submissions yet."]]


def test_verify_runs_no_plug_in_code_without_trust_code(valid, tmp_path, capsys):
    path = tmp_path / "plugin.json"
    write_json(path, valid)  # agent pkg.mod:Agent, a plug-in
    assert main(["leaderboard", "verify", str(path), "--epochs", "1"]) == 1
    out = capsys.readouterr().out
    assert "'pkg.mod:Agent' is a plug-in" in out and "--trust-code" in out
    assert "pkg" not in sys.modules and "pkg.mod" not in sys.modules  # nothing was imported


# -- untrusted files stay data (issue 44) ---------------------------------------------------------
def test_a_lone_surrogate_is_refused_by_submit_and_validate_naming_the_field(
    smoke_results, valid, tmp_path, capsys
):
    # as `--description $'caf\xe9'` on a Latin-1 terminal gives it: no page could be written
    out = tmp_path / "her.json"
    argv = ["submit", str(smoke_results), "--name", "her", "--track", "smoke", "--out", str(out)]
    meta = ["--authors", "me", "--link", "https://example.org", "--description", "caf\udce9"]
    assert main([*argv, *meta]) == 1
    printed = capsys.readouterr().out
    assert "description: 'caf\\udce9' holds '\\udce9', a lone surrogate" in printed
    assert "write the text in UTF-8" in printed and not out.exists()
    write_json(out, {**valid, "description": "caf\udce9"})  # as JSON: "caf\udce9"
    assert main(["leaderboard", "validate", str(out)]) == 1
    assert "description: 'caf\\udce9' holds '\\udce9'" in capsys.readouterr().out


def test_build_names_the_file_it_could_not_write_and_keeps_the_page_it_had(board_folder):
    # a text the page cannot be written in is named with its file, not as a codec's position
    leaderboard.build(board_folder, reps=10, draw=False)
    pages = {name: (board_folder / name).read_bytes() for name in ("README.md", "index.html")}
    bad = _put(
        board_folder, {**synthetic_submission("cafe", _steady, QUICK), "description": "\udce9"}
    )
    with pytest.raises(leaderboard.LeaderboardError) as error:
        leaderboard.build(board_folder, reps=10, draw=False)
    assert f"{bad}: description: '\\udce9' holds '\\udce9', a lone surrogate" in str(error.value)
    bad.unlink()
    record = board_folder / "verified" / "quick" / "fast.json"
    write_json(record, {"sha256": "0" * 64, "runs": [], "versions": {"torch": "2\udce9"}})
    with pytest.raises(leaderboard.LeaderboardError, match=f"^{record}: versions.torch holds '2"):
        leaderboard.build(board_folder, reps=10, draw=False)
    assert {name: (board_folder / name).read_bytes() for name in pages} == pages


def test_build_writes_only_inside_its_folder_whole_files(board_folder, tmp_path):
    # a plots/ linked elsewhere would get the PNGs there, and a file written in place is lost
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "quick-aggregates.png").write_text("keep")
    (board_folder / "plots").symlink_to(outside)
    with pytest.raises(ValueError, match=f"^{board_folder / 'plots'} is a link to {outside}; bu"):
        leaderboard.build(board_folder, reps=10)
    assert [p.name for p in outside.iterdir()] == ["quick-aggregates.png"]
    assert (outside / "quick-aggregates.png").read_text() == "keep"
    assert not (board_folder / "README.md").exists()
    (board_folder / "plots").unlink()
    (board_folder / "plots").mkdir()
    os.link(outside / "quick-aggregates.png", board_folder / "plots" / "quick-aggregates.png")
    leaderboard.build(board_folder, reps=10)
    assert (outside / "quick-aggregates.png").read_text() == "keep"  # replaced, not written into
    assert (board_folder / "plots" / "quick-aggregates.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in board_folder.iterdir()) == [
        "README.md",
        "index.html",
        "plots",
        "submissions",
    ]  # no temp files left


def test_an_unverified_entry_is_self_reported_and_ranks_below_every_verified_one():
    # its numbers are its submitter's word, however high: a copy with noise added passes every
    # check but a replay
    from gcrl_bench.board.page import page

    def entry(name: str, success: float, verified) -> leaderboard.Entry:
        return leaderboard.Entry(synthetic_submission(name, lambda t, s: success, QUICK), verified)

    spot = leaderboard.Verification(2, 10, 5, 5, "torch 2.13.0")
    whole = leaderboard.Verification(10, 10, 5, 5, "torch 2.13.0")
    entries = [
        entry("best", 1.0, None),
        entry("worst", 0.1, spot),
        entry("middle", 0.5, whole),
        entry("low", 0.2, None),
    ]
    board = leaderboard.compute(entries, reps=10)
    quick = next(tb for tb in board.tracks if tb.track == QUICK)
    assert [(row.rank, row.name, row.verified_cell) for row in quick.rows] == [
        (1, "middle", "yes"),
        (2, "worst", "2/10 runs, 5/5 epochs"),  # a spot check is verified: above every guess
        (3, "best", "self-reported"),
        (4, "low", "self-reported"),
    ]
    readme = leaderboard.markdown(board)
    assert next(line for line in readme.splitlines() if line.startswith("| 3 |")).endswith(
        "| self-reported |"
    )
    assert "Self-reported: no replay has verified it; such an entry ranks below every" in readme
    assert ">self-reported</td>" in page(board)


def test_the_board_and_the_guide_say_a_replay_cannot_rule_out_a_picked_seed(board_folder):
    leaderboard.build(board_folder, reps=10, draw=False)
    guide = Path(__file__).resolve().parents[1] / "docs" / "writing-an-agent.md"
    for text in (
        (board_folder / "README.md").read_text(),
        (board_folder / "index.html").read_text(),
        " ".join(guide.read_text().split()),
    ):
        assert "cannot rule out a seed" in text and "picked from many tries" in text
