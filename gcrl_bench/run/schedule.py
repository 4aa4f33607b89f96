"""Many runs: in this process, `jobs` at a time in local processes, or as Ray tasks; the torch
threads each gets, and the plan's time estimate."""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, wait
from pathlib import Path

from gcrl_bench.baselines.buffer import EpisodeBuffer
from gcrl_bench.envs import task_spec
from gcrl_bench.run.executors import LocalExecutor, RayExecutor, ResultsUnreachable
from gcrl_bench.run.locks import RunBusy
from gcrl_bench.run.plugins import agent_class
from gcrl_bench.run.records import RecordError, RunFolder
from gcrl_bench.run.runner import Event, run_one
from gcrl_bench.run.specs import RunSpec
from gcrl_bench.run.trainer import played_test_episodes


def run_many(
    specs: list[RunSpec],
    root: Path,
    jobs: int,
    report: Callable[[Event], None],
    backend: str = "local",
    address: str | None = None,
    cpus_per_run: int | None = None,
) -> list[dict | BaseException | None]:
    """Runs every spec: in this process (local, jobs == 1), `jobs` at a time in local processes,
    or as Ray tasks. A run that fails is returned as its exception, one that another process is
    training as None; the others go on.
    """
    overlap = any(spec.overlap for spec in specs)
    jobs = max(1, min(jobs, len(specs)))  # the whole plan, finished runs too: a resume keeps it
    threads = torch_threads_per_run(jobs, backend, cpus_per_run, overlap)
    if backend == "local" and jobs <= 1:
        return _run_here(specs, root, report, threads)

    if backend == "local":
        executor = LocalExecutor(root, jobs, threads)
    else:
        local_cpus = jobs * (threads + overlap)
        executor = RayExecutor(root.resolve(), address, threads, local_cpus, overlap)
    outcomes: dict[Future, dict | BaseException | None] = {}
    try:
        futures = {executor.submit(spec): spec for spec in specs}
        show = _once_started(report)
        while len(outcomes) < len(futures):
            pending = [future for future in futures if future not in outcomes]
            finished, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for event in executor.events():  # a run's events are all in before its outcome
                show(event)
            for future in finished:
                outcomes[future] = _outcome(futures[future], future, report)
    except BaseException:  # an interruption: stop every run; the finished epochs are on disk
        executor.close(cancel=True)
        raise
    executor.close(cancel=False)
    return [outcomes[future] for future in futures]


def torch_threads_per_run(
    jobs: int, backend: str = "local", cpus_per_run: int | None = None, overlap: bool = False
) -> int:
    """Torch threads of each run: --cpus-per-run, else the cores shared out between the jobs
    (with Ray, 1: a cluster's nodes differ). A run with --overlap has one more process, its
    collector, on one thread, so its learner leaves that core to it."""
    if cpus_per_run:
        return cpus_per_run
    if backend == "ray":
        return 1
    return max(1, (os.cpu_count() or 1) // jobs - overlap)


def _run_here(
    specs: list[RunSpec], root: Path, report: Callable[[Event], None], threads: int
) -> list[dict | BaseException | None]:
    from gcrl_bench.baselines.threads import set_torch_threads  # imports torch

    set_torch_threads(threads)
    results: list[dict | BaseException | None] = []
    for spec in specs:
        try:
            results.append(run_one(spec, root, report))
        except RunBusy as busy:
            _report_busy(spec, busy, report)
            results.append(None)
        except Exception as error:
            report({"kind": "error", "run": spec.describe(), "error": str(error)})
            results.append(error)
    return results


def _once_started(report: Callable[[Event], None]) -> Callable[[Event], None]:
    """`report`, less the second start of a run: a retried Ray task starts its run again."""
    started: set[str] = set()

    def show(event: Event) -> None:
        if event["kind"] == "start":
            if event["run"] in started:
                return
            started.add(event["run"])
        report(event)

    return show


def _cause(error: BaseException | None) -> BaseException | None:
    # Ray wraps a task's exception, with its traceback in the message; the cause is the error
    return getattr(error, "cause", None) or error


def _outcome(
    spec: RunSpec, future: Future, report: Callable[[Event], None]
) -> dict | BaseException | None:
    error = _cause(future.exception())
    if error is None:
        return future.result()
    if isinstance(error, ResultsUnreachable):  # so would every run be: stop the command
        raise error
    if isinstance(error, RunBusy):
        _report_busy(spec, error, report)
        return None
    report({"kind": "error", "run": spec.describe(), "error": str(error)})
    return error


def _report_busy(spec: RunSpec, busy: RunBusy, report: Callable[[Event], None]) -> None:
    report({"kind": "busy", "run": spec.describe(), "message": str(busy)})


# Rough costs of one run on 1 core while a second run shares the machine, for the plan's time
# estimate: env steps per second while collecting (policy calls included), and seconds per HER
# gradient step at batch 1024. Fetch and Sawyer are fitted to the quick track's runs on a 2-core
# AMD EPYC (AVX2), Hand and the grid to the study's protocol on a 2-core Xeon with AMX;
# `python benchmarks/estimate_check.py` sets the estimate beside the runs made.
_STEPS_PER_SECOND = {"fetch": 650, "hand": 600, "sawyer": 820, "grid": 6000}
_UPDATE_SECONDS = {"fetch": 0.036, "hand": 0.04, "sawyer": 0.036, "grid": 0.12}


def replay_bytes(spec: RunSpec) -> int:
    """The memory the run's replay buffer takes once full (0 for an agent without one)."""
    capacity = getattr(spec.resolved.config, "buffer_size", None)
    if not isinstance(capacity, int):
        return 0
    task = task_spec(spec.task)
    dims = (task.horizon, task.obs_dim, task.goal_dim, task.action_dim)
    return EpisodeBuffer.nbytes(*dims, capacity)


def epochs_done(spec: RunSpec, root: Path) -> int:
    """How many of the run's epochs a resume starts after: those on disk, where a checkpoint (or
    the run's end) keeps them."""
    folder = RunFolder(root, spec.task, spec.label, spec.seed)
    if not (folder.checkpoint.exists() or folder.is_finished()):
        return 0  # without its checkpoint a run starts again
    try:
        folder.read_json_config()
        return len(folder.read_epochs())
    except RecordError:  # the run itself will report it
        return 0


def estimate_seconds(spec: RunSpec, done: int = 0) -> float:
    """A rough estimate of the wall time of the run's epochs after `done`, on one core while a
    second run shares the machine: its env steps (random, training and test episodes) and its
    gradient steps at the rates above."""
    budget, config = spec.resolved.budget, spec.resolved.config
    task = task_spec(spec.task)
    remaining = max(0, budget.epochs - done)
    random_episodes = getattr(config, "random_episodes", 0) if done == 0 else 0
    random_steps, _ = budget.counts_after(0, task, random_episodes)
    test_played = played_test_episodes(budget.test_episodes)
    steps_per_epoch = (budget.cycles(task) * budget.episodes_per_cycle + test_played) * task.horizon
    env_seconds = (random_steps + remaining * steps_per_epoch) / _STEPS_PER_SECOND[task.family]
    base, per_step = agent_class(spec.agent).update_cost
    step_seconds = _UPDATE_SECONDS[task.family] * (
        base + per_step * (getattr(config, "n_steps", 1) - 1)
    )
    updates = remaining * budget.cycles(task) * budget.batches_per_cycle
    return env_seconds + updates * step_seconds
