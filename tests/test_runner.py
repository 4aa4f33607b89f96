"""Runs: records on disk, exact resume, skipping finished runs, surviving a kill or a signal."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import says

from gcrl_bench.baselines.agents.her import HER
from gcrl_bench.board.verify import resume_notes
from gcrl_bench.cli.main import main
from gcrl_bench.run.locks import run_lock
from gcrl_bench.run.records import (
    FORMAT,
    RecordError,
    RunFolder,
    open_results,
    read_json,
    write_json,
)
from gcrl_bench.run.runner import run_one
from gcrl_bench.run.schedule import epochs_done
from gcrl_bench.run.specs import RunSpec, parse_seeds

SMOKE_3_EPOCHS = (("epochs", "3"),)


def test_records_round_trip_and_corruption_is_reported(tmp_path):
    folder = RunFolder(tmp_path, "FetchReach", "her", 1)
    records = [{"epoch": 1, "success_rate": 0.5, "bias": {"isb": 1.0, "isb_success": None}}]
    folder.write_epochs(records)
    assert folder.read_epochs() == records
    assert folder.csv.read_text().splitlines() == [
        "epoch,success_rate,bias.isb,bias.isb_success",
        "1,0.5,1.0,",
    ]
    run = {"task": "FetchReach", "label": "her", "seed": 1, "config_digest": "d"}
    folder.save_checkpoint({"trainer": {"epoch": 1}, "records": records}, run)
    assert folder.load_checkpoint(run)["records"] == records

    folder.epochs.write_text('{"format": 1, "epochs": [{"epo')  # a partial write by hand
    with pytest.raises(RecordError, match="epochs.json: unreadable record"):
        folder.read_epochs()
    folder.checkpoint.write_bytes(folder.checkpoint.read_bytes()[:20])
    with pytest.raises(RecordError) as error:
        folder.load_checkpoint()
    says(str(error.value), str(folder.checkpoint), "unreadable checkpoint", "delete it")
    write_json(folder.final, {"success_rate": 1.0})
    with pytest.raises(RecordError) as error:
        folder.read_final()
    says(str(error.value), str(folder.final), "partial record", "epochs")
    with pytest.raises(ValueError):
        write_json(folder.final, {"isb": float("nan")})  # strict JSON only


def test_a_results_folder_of_another_format_is_refused(tmp_path):
    open_results(tmp_path)
    assert read_json(tmp_path / "gcrl-bench.json")["format"] == FORMAT
    write_json(tmp_path / "gcrl-bench.json", {"format": FORMAT + 1})
    with pytest.raises(RecordError) as error:
        open_results(tmp_path)
    says(str(error.value), f"format {FORMAT + 1}", f"handles format {FORMAT}", "another --out")


def test_seeds_are_a_count_of_study_seeds_or_a_list():
    assert parse_seeds("2") == [111, 222]
    assert parse_seeds("5") == [111, 222, 333, 444, 555]
    assert parse_seeds("1,2,7") == [1, 2, 7]
    assert parse_seeds("5,") == [5]  # a list of one seed, not a count
    with pytest.raises(ValueError, match="one seed with --seed 111"):
        parse_seeds("111")


def _without_wall_time(records):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in records]


@pytest.mark.parametrize("task", ["FetchReach", "GridEmpty25"])
def test_a_resumed_run_equals_an_uninterrupted_one(tmp_path, task, stop_run_after):
    spec = RunSpec(agent="her", task=task, seed=3, budget="smoke", settings=SMOKE_3_EPOCHS)
    straight = run_one(spec, tmp_path / "straight")
    stop_run_after(spec, tmp_path / "resumed", epoch=2)
    folder = RunFolder(tmp_path / "resumed", task, "her", 3)
    assert len(folder.read_epochs()) == 2 and not folder.is_finished()
    resumed = run_one(spec, tmp_path / "resumed")
    assert resumed["success_curve"] == straight["success_curve"]
    assert resumed["bias"] == straight["bias"]
    assert _without_wall_time(folder.read_epochs()) == _without_wall_time(
        RunFolder(tmp_path / "straight", task, "her", 3).read_epochs()
    )
    assert folder.checkpoint.exists()  # kept, so that a larger budget continues the run


def test_a_diverging_run_stops_before_its_checkpoint_and_resumes_from_its_last_good_epoch(
    tmp_path, monkeypatch
):
    spec = RunSpec(agent="her", task="FetchReach", seed=3, budget="smoke", settings=SMOKE_3_EPOCHS)
    straight = run_one(spec, tmp_path / "straight")
    train, calls = HER.train, []

    def diverging(self, batches):  # smoke: 2 cycles an epoch, so epoch 2 starts at call 3
        calls.append(batches)
        stats = train(self, batches)
        return {**stats, "critic_loss": math.nan} if len(calls) >= 3 else stats

    with monkeypatch.context() as patch:
        patch.setattr(HER, "train", diverging)
        with pytest.raises(FloatingPointError) as diverged:
            run_one(spec, tmp_path / "run")
    # the run, the epoch, the field and its value, and what is kept
    says(str(diverged.value), "her on FetchReach, seed 3", "epoch 2", "train.critic_loss = nan")
    says(str(diverged.value), "records stop at the epoch before")
    folder = RunFolder(tmp_path / "run", "FetchReach", "her", 3)
    assert [r["epoch"] for r in folder.read_epochs()] == [1]
    assert folder.load_checkpoint()["records"] == folder.read_epochs()
    says(folder.error.read_text(), "FloatingPointError", "her on FetchReach, seed 3", "diverged")
    resumed = run_one(spec, tmp_path / "run")  # the cause gone, it resumes after epoch 1
    assert resumed["success_curve"] == straight["success_curve"]


def test_the_plan_counts_the_epochs_a_resume_starts_after(tmp_path, stop_run_after):
    spec = RunSpec(agent="her", task="GridEmpty25", seed=3, budget="smoke", settings=SMOKE_3_EPOCHS)
    folder = RunFolder(tmp_path, "GridEmpty25", "her", 3)
    stop_run_after(spec, tmp_path, epoch=2)
    assert epochs_done(spec, tmp_path) == 2
    folder.checkpoint.unlink()  # without it the run starts again
    assert epochs_done(spec, tmp_path) == 0
    run_one(spec, tmp_path)
    assert epochs_done(spec, tmp_path) == 3 == len(folder.read_epochs())


def test_a_run_resumed_on_another_setup_keeps_the_earlier_one_with_its_epochs(
    tmp_path, stop_run_after, monkeypatch
):
    spec = RunSpec(agent="her", task="GridEmpty25", seed=3, budget="smoke", settings=SMOKE_3_EPOCHS)
    folder = RunFolder(tmp_path, "GridEmpty25", "her", 3)
    stop_run_after(spec, tmp_path, epoch=1)
    first = read_json(folder.config)
    stop_run_after(spec, tmp_path, epoch=2)  # the same setup: nothing to keep
    assert "earlier_setups" not in read_json(folder.config)
    other = {"commit": "f" * 40, "modified": False}
    monkeypatch.setattr("gcrl_bench.run.runner.loaded_code", lambda: other)
    run_one(spec, tmp_path)
    config = read_json(folder.config)
    assert config["code"] == other
    setup = ("versions", "code", "torch_threads", "cpu")
    assert config["earlier_setups"] == [{"epochs": 2, **{key: first[key] for key in setup}}]
    assert resume_notes([{"earlier_setups": config["earlier_setups"]}, {}]) == [
        "1 run resumed on another setup (versions, code, torch threads or CPU) than it began "
        "with (see its earlier_setups): a replay on one setup can mismatch however honest"
    ]


SUITE = [
    "run",
    "--agent",
    "her,mher",
    "--task",
    "FetchReach,GridEmpty25",
    "--seeds",
    "2",
    "--budget",
    "smoke",
    "--set",
    "epochs=4",
    "--no-report",
]


def _finals(root: Path) -> dict[Path, tuple[float, str]]:
    return {p: (p.stat().st_mtime_ns, p.read_text()) for p in root.glob("runs/*/*/*/final.json")}


def test_a_suite_completes_resumes_after_a_kill_and_skips_finished_runs(tmp_path, capsys):
    out = tmp_path / "results"
    command = [sys.executable, "-m", "gcrl_bench.cli.main", *SUITE, "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    interrupted = None
    while time.monotonic() < deadline and process.poll() is None:
        unfinished = [
            p.parent
            for p in out.glob("runs/*/*/*/epochs.json")
            if not (p.parent / "final.json").exists()
        ]
        if len(_finals(out)) >= 2 and unfinished:
            epochs = json.loads((unfinished[0] / "epochs.json").read_text())["epochs"]
            if 1 <= len(epochs) < 4:
                os.kill(process.pid, signal.SIGKILL)
                interrupted = (unfinished[0], epochs)
                break
        time.sleep(0.05)
    process.wait()
    assert interrupted is not None, "the suite finished before it could be killed mid-run"
    finished_before = _finals(out)
    on_disk = sum(
        len(json.loads(p.read_text())["epochs"]) for p in out.glob("runs/*/*/*/epochs.json")
    )

    capsys.readouterr()
    assert main([*SUITE, "--out", str(out), "--jobs", "2"]) == 0
    assert f"({on_disk} of 32 epochs done already)" in capsys.readouterr().out  # the plan knows
    finals = _finals(out)
    assert len(finals) == 8  # 2 agents x 2 tasks x 2 seeds
    for path, (mtime, text) in finished_before.items():
        assert finals[path] == (mtime, text), f"{path} was recomputed"
    run_path, epochs_before = interrupted
    epochs_after = json.loads((run_path / "epochs.json").read_text())["epochs"]
    assert len(epochs_after) == 4
    assert epochs_after[: len(epochs_before)] == epochs_before  # no finished epoch lost or redone

    started = time.monotonic()
    assert main([*SUITE, "--out", str(out)]) == 0  # everything is skipped
    assert _finals(out) == finals and time.monotonic() - started < 30
    says(capsys.readouterr().out, "under a minute", "32 of 32 epochs done already")


def test_bad_names_and_settings_are_clear_errors(capsys):
    assert main(["run", "--agent", "hre", "--task", "FetchReach"]) == 2
    assert "Did you mean 'her'?" in capsys.readouterr().err
    assert main(["run", "--agent", "her", "--task", "FetchRaech"]) == 2
    assert "Valid tasks and suites: FetchReach" in capsys.readouterr().err
    assert main(["run", "--agent", "her", "--task", "FetchReach", "--set", "lr=3"]) == 2
    error = capsys.readouterr().err
    assert "unknown setting 'lr'" in error and "actor_lr" in error


def test_epochs_go_to_tensorboard_where_it_is_installed(tmp_path):
    pytest.importorskip("tensorboard", reason="tensorboard is not installed: nothing to write")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run_one(RunSpec(agent="her", task="FetchReach", seed=3, budget="smoke"), tmp_path)
    events = EventAccumulator(str(RunFolder(tmp_path, "FetchReach", "her", 3).path / "tensorboard"))
    events.Reload()
    success = events.Scalars("success_rate")
    assert [s.step for s in success] == [300, 500]  # env steps after each smoke epoch
    assert "bias/isb" in events.Tags()["scalars"]


def _start_parallel_runs(out: Path, seeds: str = "3") -> subprocess.Popen:
    """Long grid runs (three by default), two at a time, in a process group of their own;
    returns once the first epoch is on disk."""
    command = [
        sys.executable,
        "-m",
        "gcrl_bench.cli.main",
        "run",
        "--agent",
        "her",
        "--task",
        "GridEmpty25",
        "--seeds",
        seeds,
        "--budget",
        "smoke",
        "--set",
        "epochs=50",
        "--jobs",
        "2",
        "--cpus-per-run",
        "1",
        "--no-report",
        "--out",
        str(out),
    ]
    # A shell's background job (`pytest &`) starts with SIGINT ignored, and a child inherits an
    # ignored signal: while starting it, handle SIGINT here, so that it starts as a terminal's
    # command does, taking Ctrl-C.
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        process = subprocess.Popen(
            command,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
    finally:
        signal.signal(signal.SIGINT, inherited)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(out.glob("runs/*/*/*/epochs.json")):
        time.sleep(0.05)
    return process


def _assert_group_ends(process: subprocess.Popen, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            os.killpg(process.pid, 0)  # anyone left in the group?
        except ProcessLookupError:
            return
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    pytest.fail(f"workers outlived the main process by {seconds} s")


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_parallel_suite_stopped_by_a_signal_to_its_process_group_exits_cleanly(tmp_path, stop):
    # Ctrl-C, `timeout` and cluster schedulers signal every process of the group: the workers,
    # the progress queue's server and the main process, with a run still waiting for a worker.
    out = tmp_path / "results"
    process = _start_parallel_runs(out)
    os.killpg(process.pid, stop)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    says(stderr, "interrupted", "rerun the same command")
    assert "Traceback" not in stderr
    assert list(out.glob("runs/*/*/*/epochs.json"))  # what finished is on disk


def test_the_workers_of_a_parallel_suite_end_when_its_main_process_is_killed(tmp_path):
    process = _start_parallel_runs(tmp_path / "results")
    process.kill()  # SIGKILL to the main process alone: its workers are orphaned
    process.wait()
    process.stderr.close()
    _assert_group_ends(process, 20)


@pytest.mark.parametrize("group", [False, True], ids=["main-process", "process-group"])
def test_sigterm_to_a_parallel_command_with_one_run_exits_within_10_s_resumable(tmp_path, group):
    # one run and two jobs: a worker never started, which once left the main process blocked
    out = tmp_path / "results"
    process = _start_parallel_runs(out, seeds="1")
    (os.killpg if group else os.kill)(process.pid, signal.SIGTERM)
    started = time.monotonic()
    _, stderr = process.communicate(timeout=30)
    assert time.monotonic() - started < 10, stderr
    assert process.returncode == 130, stderr
    says(stderr, "interrupted", "rerun the same command")
    _assert_group_ends(process, 5)  # its worker too
    folder = RunFolder(out, "GridEmpty25", "her", 111)
    epochs = folder.read_epochs()
    checkpoint = folder.load_checkpoint()
    assert epochs and checkpoint["records"][: len(epochs)] == epochs  # a resume starts there
    with run_lock(folder.path, "the rerun"):  # and nothing holds the run any more
        pass


def test_runs_record_the_code_their_process_began_with(tmp_path, monkeypatch):
    # a command trains for hours; a commit made meanwhile is not the code its process imported
    from gcrl_bench.run import records

    commits = iter(
        [{"commit": "a" * 40, "modified": False}, {"commit": "b" * 40, "modified": False}]
    )
    monkeypatch.setattr(records, "source_commit", lambda: next(commits))
    records.loaded_code.cache_clear()
    try:
        for seed in (3, 4):
            run_one(RunSpec(agent="her", task="GridEmpty25", seed=seed, budget="smoke"), tmp_path)
        recorded = [
            read_json(RunFolder(tmp_path, "GridEmpty25", "her", s).config)["code"] for s in (3, 4)
        ]
    finally:
        records.loaded_code.cache_clear()
    assert recorded == [{"commit": "a" * 40, "modified": False}] * 2


def test_the_estimate_counts_the_random_episodes_once_and_the_epochs_left():
    """Random episodes (MMHER's 500) are collected once, before the first epoch; a resumed run
    has only its remaining epochs left, each costing the same."""
    from gcrl_bench.run.schedule import _STEPS_PER_SECOND, estimate_seconds

    def spec(random_episodes):
        settings = (("random_episodes", str(random_episodes)),)
        return RunSpec(agent="her", task="FetchReach", seed=111, budget="quick", settings=settings)

    # 100 random episodes are collected as 9 rounds of 12 episodes of T = 50 steps
    random_seconds = estimate_seconds(spec(100)) - estimate_seconds(spec(0))
    assert random_seconds == pytest.approx(9 * 12 * 50 / _STEPS_PER_SECOND["fetch"])
    assert estimate_seconds(spec(100), done=1) == estimate_seconds(spec(0), done=1)
    one_epoch = estimate_seconds(spec(0), done=3) - estimate_seconds(spec(0), done=4)
    assert estimate_seconds(spec(0)) == pytest.approx(5 * one_epoch)  # the quick budget: 5 epochs
    assert estimate_seconds(spec(100), done=5) == 0


def test_the_estimate_prices_an_agent_s_update_by_its_target_and_window():
    from gcrl_bench.run.schedule import estimate_seconds

    def update_seconds(agent, steps):  # the same env steps: runs differ in their updates
        n = (("n_steps", str(steps)),) if steps is not None else ()
        settings = (("random_episodes", "0"), *n)
        spec = RunSpec(agent=agent, task="FetchReach", seed=111, budget="quick", settings=settings)
        return estimate_seconds(spec)

    assert update_seconds("mher", 3) == update_seconds("her", None)  # one bootstrap either way
    assert update_seconds("mher-lambda", 3) > update_seconds("mher", 3)  # one at every state
    assert update_seconds("mher-lambda", 10) > update_seconds("mher-lambda", 3)
