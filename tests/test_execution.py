"""How a run executes: worker processes, --overlap (collection in a second process, one cycle
behind), --precision bf16 (autocast updates with fp32 outputs, targets, losses and optimizer
state) and --compile (the MLPs through torch.compile)."""

import copy
import dataclasses
import os
import time

import numpy as np
import pytest
import torch
from conftest import says
from torch._dynamo.utils import counters

from gcrl_bench.baselines.agents.her import HER
from gcrl_bench.baselines.compiled import compile_networks, compiler_missing
from gcrl_bench.baselines.networks import mlp
from gcrl_bench.baselines.precision import update_precision
from gcrl_bench.board.submission import SubmissionError, bundle
from gcrl_bench.cli.main import main
from gcrl_bench.envs import make, task_spec
from gcrl_bench.run.budgets import get_budget
from gcrl_bench.run.collect import collect
from gcrl_bench.run.executors import WorkerPool
from gcrl_bench.run.overlap import Collector, generator_from
from gcrl_bench.run.records import RunFolder, read_json
from gcrl_bench.run.runner import run_one
from gcrl_bench.run.schedule import torch_threads_per_run
from gcrl_bench.run.specs import RunSpec
from gcrl_bench.run.tracks import get_track
from gcrl_bench.run.trainer import Trainer

SMOKE_3_EPOCHS = (("epochs", "3"),)
needs_compiler = pytest.mark.skipif(
    compiler_missing() is not None, reason="TorchInductor needs a C++ compiler"
)


def _without_wall_time(records):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in records]


def test_a_worker_pool_ends_its_running_jobs_when_its_block_raises():
    began = time.monotonic()
    with pytest.raises(KeyboardInterrupt), WorkerPool(1) as pool:
        worker = pool.submit(os.getpid).result()
        pool.submit(time.sleep, 60)
        raise KeyboardInterrupt  # Ctrl-C while a replay runs
    assert time.monotonic() - began < 30  # not the job's minute
    with pytest.raises(ProcessLookupError):
        os.kill(worker, 0)


def test_overlapping_episodes_come_from_the_actor_one_cycle_behind():
    budget = dataclasses.replace(get_budget("smoke"), cycles_per_epoch=3)
    agent = HER(task_spec("FetchReach"), HER.Config(batch_size=32), seed=5)
    submitted, trained = [], []
    with Trainer(agent, budget, seed=5, overlap=True) as trainer:
        submit, train = trainer.collector.submit, agent.train

        def recording_submit(agent, env_rngs, explore_rng):
            submitted.append(copy.deepcopy((agent.behaviour_state(), env_rngs, explore_rng)))
            submit(agent, env_rngs, explore_rng)

        def recording_train(batches):
            losses = train(batches)
            trained.append(copy.deepcopy(agent.actor.state_dict()))
            return losses

        trainer.collector.submit, agent.train = recording_submit, recording_train
        trainer.run_epoch()
        assert not trainer.collector.pending  # nothing in flight at a checkpoint

    def same(a, b):
        return all(torch.equal(a[k], b[k]) for k in a)

    # cycle 1 waits for episodes of the untrained actor; the episodes of cycle 2 are collected
    # while cycle 1 trains, so they come from the same untrained actor, and those of cycle 3
    # from the actor after one cycle of training where the serial loop would use two
    assert len(submitted) == 3 and len(trained) == 3
    assert same(submitted[0][0]["actor"], submitted[1][0]["actor"])
    assert same(submitted[2][0]["actor"], trained[0])
    assert not same(submitted[2][0]["actor"], trained[1])

    # the last cycle's stored episodes are exactly what that actor collects in this process
    behaviour, env_rngs, explore_rng = submitted[2]
    copy_agent = HER(task_spec("FetchReach"), HER.Config(batch_size=32), seed=5)
    copy_agent.load_behaviour_state(behaviour, generator_from(explore_rng))
    envs = [make("FetchReach") for _ in env_rngs]
    for env, state in zip(envs, env_rngs, strict=True):
        env.unwrapped.np_random.bit_generator.state = state
    expected = collect(envs, copy_agent, "explore").episodes
    last = slice(agent.buffer.next_index - len(envs), agent.buffer.next_index)
    np.testing.assert_array_equal(agent.buffer.obs[last], expected.obs)
    np.testing.assert_array_equal(agent.buffer.actions[last], expected.actions)


@pytest.mark.parametrize("task", ["FetchReach", "GridEmpty25"])
def test_an_overlapping_run_is_deterministic_and_resumes_exactly(tmp_path, task, stop_run_after):
    spec = RunSpec(
        agent="her", task=task, seed=3, budget="smoke", settings=SMOKE_3_EPOCHS, overlap=True
    )
    assert spec.label == "her,overlap"
    straight = run_one(spec, tmp_path / "straight")
    stop_run_after(spec, tmp_path / "resumed", epoch=2)
    resumed = run_one(spec, tmp_path / "resumed")
    assert resumed["success_curve"] == straight["success_curve"]
    folders = [
        RunFolder(tmp_path / name, task, "her,overlap", 3) for name in ("straight", "resumed")
    ]
    assert _without_wall_time(folders[0].read_epochs()) == _without_wall_time(
        folders[1].read_epochs()
    )
    assert read_json(folders[0].config)["overlap"] is True
    if task in get_track("smoke").tasks:  # the leaderboard's tracks take serial runs only
        with pytest.raises(SubmissionError) as refused:
            bundle(tmp_path / "straight", "mine", get_track("smoke"), "her,overlap")
        left_out = str(refused.value).rpartition("left out: ")[2]  # the run, and why
        says(left_out, f"{task} seed 3", "--overlap", "serially")

    serial = run_one(dataclasses.replace(spec, overlap=False), tmp_path / "straight")
    serial_records = RunFolder(tmp_path / "straight", task, "her", 3).read_epochs()
    assert "overlap" not in read_json(RunFolder(tmp_path / "straight", task, "her", 3).config)
    assert serial["env_steps"] == straight["env_steps"]  # the same budget, other episodes
    assert _without_wall_time(serial_records) != _without_wall_time(folders[0].read_epochs())


def test_an_overlapping_run_without_random_episodes_is_deterministic(tmp_path):
    settings = (("epochs", "1"), ("random_episodes", "0"))
    spec = RunSpec(
        agent="her", task="GridEmpty25", seed=3, budget="smoke", settings=settings, overlap=True
    )
    records = []
    for name in ("first", "second"):
        run_one(spec, tmp_path / name)
        folder = RunFolder(tmp_path / name, "GridEmpty25", spec.label, 3)
        records.append(_without_wall_time(folder.read_epochs()))
    assert records[0] == records[1]


def test_an_agent_without_a_behaviour_state_cannot_overlap():
    class Opaque(HER):
        def behaviour_state(self):
            return None

    agent = Opaque(task_spec("FetchReach"), HER.Config(), seed=0)
    with pytest.raises(ValueError) as error:
        Collector(agent, 2)
    says(str(error.value), "Opaque", "behaviour_state", "--overlap")


def test_a_collector_that_dies_is_a_clear_error_whether_it_was_collecting_or_not():
    agent = HER(task_spec("FetchReach"), HER.Config(), seed=0)
    collector = Collector(agent, 2)
    rng_state = np.random.default_rng(0).bit_generator.state
    env_rngs = [rng_state] * 2
    collector.submit(agent, env_rngs, rng_state)
    collector._process.kill()
    with pytest.raises(RuntimeError) as error:
        collector.result()
    says(str(error.value), "--overlap collector", "stopped", "exit code -9")
    with pytest.raises(RuntimeError, match="collector process stopped"):
        collector.submit(agent, env_rngs, rng_state)
    collector.close()


def test_bf16_runs_hidden_products_in_bf16_and_output_layers_in_fp32():
    torch.manual_seed(0)
    net = mlp(6, 16, 2, 1)
    x = torch.randn(8, 6)
    hidden_dtypes = []
    net[0].register_forward_hook(lambda module, args, out: hidden_dtypes.append(out.dtype))
    reference = torch.nn.Sequential(*net)(x)  # the plain layers, outside autocast
    assert torch.equal(net(x), reference)  # fp32: exactly the layers as they are
    with update_precision("bf16"):
        out = net(x)
    assert hidden_dtypes[-1] == torch.bfloat16 and out.dtype == torch.float32
    assert torch.allclose(out, reference, atol=0.05)
    with pytest.raises(ValueError) as error:
        update_precision("fp16")
    says(str(error.value), "precision", "'fp16'", "fp32, bf16")


def test_bf16_weight_casts_are_cached_until_an_optimizer_step_changes_the_weights():
    torch.manual_seed(0)
    net = mlp(6, 16, 2, 1)
    optim = torch.optim.Adam(net.parameters(), lr=0.1)
    x = torch.randn(8, 6)
    with update_precision("bf16"):
        before = net(x)
        net(x).sum().backward()
        optim.step()
        after = net(x)  # with the cache kept past the step, this would repeat `before`
    with update_precision("bf16"):
        fresh = net(x)
    assert not torch.equal(after, before)
    assert torch.equal(after, fresh)


def test_a_bf16_update_keeps_parameters_optimizer_state_and_losses_in_fp32():
    budget = get_budget("smoke")
    agent = HER(task_spec("FetchReach"), HER.Config(batch_size=64), seed=1)
    with Trainer(agent, budget, seed=1, precision="bf16") as trainer:
        record = trainer.run_epoch()
    assert all(np.isfinite(v) for v in record.train.values())
    for optim in (agent.critic_optim, agent.actor_optim):
        for state in optim.state.values():
            assert state["exp_avg"].dtype == torch.float32
    assert all(p.dtype == torch.float32 for p in agent.critic.parameters())
    values = agent.q_value(np.zeros((2, 10), np.float32), np.zeros((2, 3), np.float32))
    assert values.dtype == np.float32


def test_each_run_gets_its_share_of_the_cores_less_one_for_an_overlapping_runs_collector(
    monkeypatch,
):
    monkeypatch.setattr("gcrl_bench.run.schedule.os.cpu_count", lambda: 16)
    assert torch_threads_per_run(jobs=2) == 8
    assert torch_threads_per_run(jobs=2, overlap=True) == 7
    assert torch_threads_per_run(jobs=16, overlap=True) == 1  # never below one thread
    assert torch_threads_per_run(jobs=2, cpus_per_run=3, overlap=True) == 3  # as asked
    assert torch_threads_per_run(jobs=2, backend="ray", overlap=True) == 1


def test_the_command_records_both_modes_and_plans_threads(tmp_path, capsys):
    out = tmp_path / "results"
    argv = ["run", "--task", "FetchReach", "--seed", "1", "--budget", "smoke", "--no-report"]
    assert main([*argv, "--precision", "bf16", "--jobs", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    threads = os.cpu_count() or 1  # one run: --jobs 2 leaves it every core, not half of them
    assert f"1 job at a time, {threads} torch thread{'s' if threads > 1 else ''} each" in printed
    config = read_json(RunFolder(out, "FetchReach", "her,precision=bf16", 1).config)
    assert config["precision"] == "bf16" and "overlap" not in config

    with pytest.raises(SystemExit) as parse_error:
        main([*argv, "--precision", "bf8", "--out", str(out)])
    assert parse_error.value.code == 2
    assert "invalid choice: 'bf8'" in capsys.readouterr().err


def test_compiling_an_agent_compiles_each_of_its_mlps_in_place():
    agent = HER(task_spec("FetchReach"), HER.Config(), seed=0)
    networks = ("actor", "critic", "actor_target", "critic_target")
    keys = {name: list(getattr(agent, name).state_dict()) for name in networks}
    assert compile_networks(agent) == 6  # the actor, the twin critics and their target copies
    assert {name: list(getattr(agent, name).state_dict()) for name in networks} == keys


@needs_compiler
def test_compiled_updates_compute_what_eager_updates_do():
    def trained(compiled: bool):
        agent = HER(task_spec("FetchReach"), HER.Config(batch_size=64, hidden_size=32), seed=2)
        with Trainer(agent, get_budget("smoke"), seed=2, compiled=compiled) as trainer:
            trainer.collect_random()
            trainer.agent.train(6)  # three actor steps
        return [p.detach() for net in (agent.actor, agent.critic) for p in net.parameters()]

    graphs = counters["stats"]["unique_graphs"]
    eager, compiled = trained(False), trained(True)
    assert counters["stats"]["unique_graphs"] > graphs  # it did run through the compiler
    close = [
        torch.allclose(a, b, rtol=1e-4, atol=1e-5) for a, b in zip(eager, compiled, strict=True)
    ]
    assert all(close)


@needs_compiler
def test_a_compiled_run_is_recorded_and_resumes_exactly(tmp_path, stop_run_after):
    settings = (*SMOKE_3_EPOCHS, ("batch_size", "64"), ("hidden_size", "32"))
    spec = RunSpec(
        agent="her", task="FetchReach", seed=3, budget="smoke", settings=settings, compiled=True
    )
    assert spec.label.endswith(",compile")
    straight = run_one(spec, tmp_path / "straight")
    stop_run_after(spec, tmp_path / "resumed", epoch=1)
    resumed = run_one(spec, tmp_path / "resumed")
    assert resumed["success_curve"] == straight["success_curve"]
    folders = [
        RunFolder(tmp_path / name, "FetchReach", spec.label, 3) for name in ("straight", "resumed")
    ]
    assert _without_wall_time(folders[0].read_epochs()) == _without_wall_time(
        folders[1].read_epochs()
    )
    assert read_json(folders[0].config)["compile"] is True
    with pytest.raises(SubmissionError) as refused:
        bundle(tmp_path / "straight", "mine", get_track("smoke"), spec.label)
    left_out = str(refused.value).rpartition("left out: ")[2]  # the run, and why
    says(left_out, "FetchReach seed 3", "--compile", "replayed eager")


def test_compile_without_a_cxx_compiler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CXX", "no-such-compiler-here")
    argv = ["run", "--task", "FetchReach", "--seed", "1", "--budget", "smoke", "--compile"]
    assert main([*argv, "--out", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gcrl-bench: error: ") and err.count("\n") == 1, err  # one line
    says(err, "--compile", "C++ compiler", "no-such-compiler-here", "not on PATH")
    says(err, "install g++", "CXX")  # the fix
    assert not (tmp_path / "results").exists()  # refused before anything was written
