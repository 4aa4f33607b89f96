"""Checkpoints are data: they round-trip a run's state, run no code when loaded, belong to one
run, and let a finished run continue to more epochs with its first epochs unchanged."""

import pickle

import numpy as np
import pytest
import torch
from conftest import says

from gcrl_bench.cli.main import main
from gcrl_bench.run.checkpoints import CheckpointError, decode, encode
from gcrl_bench.run.records import RecordError, RunFolder
from gcrl_bench.run.runner import run_one
from gcrl_bench.run.specs import RunSpec


def _without_wall_time(records):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in records]


def test_a_state_of_every_kind_the_agents_hold_round_trips(tmp_path):
    state = {
        "counts": [1, 2.5, None, True, "text", float("inf")],
        "tuple": (0.9, 0.999),
        "optimizer": {0: {"step": torch.tensor(3.0)}, 1: {"exp_avg": torch.ones(2, 3)}},
        "rng": np.random.default_rng(1).bit_generator.state,  # 128-bit integers
        "mt": np.random.MT19937(2).state,  # an array inside
        "buffer": np.arange(12, dtype=np.float32).reshape(3, 4),
        "scalar": np.float64(0.25),
        "bf16": torch.tensor([1.5, -2.0], dtype=torch.bfloat16),
        "$array": "a key that looks like a tag",
    }
    path = tmp_path / "c.npz"
    path.write_bytes(encode(state))
    back = decode(path)
    assert back["counts"] == state["counts"] and back["tuple"] == state["tuple"]
    assert back["rng"] == state["rng"] and back["$array"] == state["$array"]
    assert torch.equal(back["optimizer"][0]["step"], state["optimizer"][0]["step"])
    assert torch.equal(back["optimizer"][1]["exp_avg"], state["optimizer"][1]["exp_avg"])
    assert np.array_equal(back["mt"]["state"]["key"], state["mt"]["state"]["key"])
    assert back["buffer"].dtype == np.float32 and np.array_equal(back["buffer"], state["buffer"])
    assert back["scalar"] == 0.25 and isinstance(back["scalar"], np.float64)
    assert back["bf16"].dtype == torch.bfloat16 and torch.equal(back["bf16"], state["bf16"])


def test_a_state_that_is_not_data_is_refused_naming_where():
    with pytest.raises(CheckpointError, match=r"state.agent.cache is a set"):
        encode({"agent": {"cache": {1, 2}}})
    with pytest.raises(CheckpointError, match="array of Python objects"):
        encode({"x": np.array([object()])})


class _RunsCode:  # what a planted pickle would do on load
    def __reduce__(self):
        return (exec, ("open('RAN', 'w').close()",))


def test_a_planted_pickle_runs_no_code_on_resume(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = RunSpec(agent="her", task="FetchReach", seed=3, budget="smoke")
    folder = RunFolder(tmp_path / "out", "FetchReach", "her", 3)
    run_one(spec, tmp_path / "out")
    folder.final.unlink()
    payload = pickle.dumps({"trainer": _RunsCode(), "records": []})
    for planted in (folder.checkpoint, folder.pickled_checkpoint):  # under either name
        planted.write_bytes(payload)
        if planted == folder.pickled_checkpoint:
            folder.checkpoint.unlink()
        with pytest.raises(RecordError, match="delete it to restart the run") as refused:
            run_one(spec, tmp_path / "out")
        assert not (tmp_path / "RAN").exists()  # nothing ran
        assert "Error" not in str(refused.value).split(":")[0]  # a sentence, not a raw error
    assert "pickle" in str(refused.value) and "never loads" in str(refused.value)


def test_garbage_in_place_of_a_checkpoint_says_delete_it_to_restart(tmp_path):
    spec = RunSpec(agent="her", task="GridEmpty25", seed=3, budget="smoke")
    run_one(spec, tmp_path)
    folder = RunFolder(tmp_path, "GridEmpty25", "her", 3)
    folder.final.unlink()
    for garbage in (b"\x00garbage", encode({"no": "run"}), encode([1, 2])):
        folder.checkpoint.write_bytes(garbage)
        with pytest.raises(RecordError) as error:
            run_one(spec, tmp_path)
        says(str(error.value), str(folder.checkpoint), "checkpoint", "delete it to restart")


def test_a_checkpoint_copied_from_another_seed_is_refused_naming_whose_it_is(tmp_path):
    for seed in (111, 222):
        run_one(RunSpec(agent="her", task="GridEmpty25", seed=seed, budget="smoke"), tmp_path)
    source = RunFolder(tmp_path, "GridEmpty25", "her", 111)
    target = RunFolder(tmp_path, "GridEmpty25", "her", 222)
    target.final.unlink()
    target.checkpoint.write_bytes(source.checkpoint.read_bytes())
    with pytest.raises(RecordError) as error:
        run_one(RunSpec(agent="her", task="GridEmpty25", seed=222, budget="smoke"), tmp_path)
    says(str(error.value), "another run", "'her' on 'GridEmpty25', seed 111", "seed 222")
    says(str(error.value), "copied", "delete it to restart")


@pytest.mark.parametrize("agent", ["her", "wgcsl"])
def test_a_smoke_run_continued_to_3_epochs_equals_a_3_epoch_run(tmp_path, agent):
    two = RunSpec(agent=agent, task="FetchReach", seed=5, budget="smoke")
    three = RunSpec(
        agent=agent, task="FetchReach", seed=5, budget="smoke", settings=(("epochs", "3"),)
    )
    run_one(two, tmp_path / "grown")
    grown = run_one(three, tmp_path / "grown")
    straight = run_one(three, tmp_path / "straight")
    assert grown["epochs"] == 3 and grown["success_curve"] == straight["success_curve"]
    folder = RunFolder(tmp_path / "grown", "FetchReach", agent, 5)
    expected = RunFolder(tmp_path / "straight", "FetchReach", agent, 5).read_epochs()
    assert _without_wall_time(folder.read_epochs()) == _without_wall_time(expected)
    assert folder.read_json_config()["budget"]["epochs"] == 3


def test_a_run_asked_for_fewer_epochs_than_it_holds_is_refused(tmp_path, capsys):
    run_one(RunSpec(agent="her", task="FetchReach", seed=5, budget="smoke"), tmp_path)
    argv = ["run", "--agent", "her", "--task", "FetchReach", "--seed", "5", "--budget", "smoke"]
    assert main([*argv, "--set", "epochs=1", "--out", str(tmp_path), "--no-report"]) != 0
    err = capsys.readouterr().err
    assert "holds 2 epochs" in err and "more than the 1 asked" in err


def test_a_finished_run_without_its_checkpoint_cannot_continue(tmp_path):
    run_one(RunSpec(agent="her", task="FetchReach", seed=5, budget="smoke"), tmp_path)
    folder = RunFolder(tmp_path, "FetchReach", "her", 5)
    folder.checkpoint.unlink()
    more = RunSpec(
        agent="her", task="FetchReach", seed=5, budget="smoke", settings=(("epochs", "3"),)
    )
    with pytest.raises(RecordError) as error:
        run_one(more, tmp_path)
    says(str(error.value), "2 epochs", "without keeping its checkpoint", f"delete {folder.path}")
    assert folder.is_finished()  # left as it was
