"""Runs: plan them, run each as an independent job that checkpoints every epoch, resume them."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcrl_bench.baselines.agent import Agent
from gcrl_bench.budgets import FIELDS as BUDGET_FIELDS
from gcrl_bench.budgets import Budget, get_budget, with_settings
from gcrl_bench.envs import task_spec
from gcrl_bench.locks import RunBusy, run_lock
from gcrl_bench.plugins import agent_class, build_config, is_multi_step
from gcrl_bench.records import (
    MARKER,
    RecordError,
    RunFolder,
    differing_fields,
    flatten,
    source_commit,
    versions,
    write_atomic,
    write_json,
)
from gcrl_bench.tensorboard import TensorBoardLog

if TYPE_CHECKING:
    from gcrl_bench.trainer import Trainer  # imported where used: it imports torch

# {"kind": "start" | "epoch" | "done" | "skip" | "error" | "busy", "run": label, ...}
Event = dict[str, Any]


@dataclass(frozen=True)
class RunSpec:
    """One run: (agent, task, seed, budget, config)."""

    agent: str
    task: str
    seed: int
    budget: str = "quick"
    steps: int | None = None  # n of multi-step agents; None keeps the agent's default
    settings: tuple[tuple[str, str], ...] = field(default_factory=tuple)  # --set key=value
    overlap: bool = False  # collect the next cycle while training this one (see trainer.py)
    precision: str = "fp32"  # the updates' precision: fp32 or bf16 autocast
    compiled: bool = False  # the agent's MLPs through torch.compile

    @property
    def label(self) -> str:
        """The agent's name in records: its name, the window n of multi-step agents, and the
        agent settings --set changed from their defaults on the task (so a sweep over a setting
        keeps its runs apart), then `overlap`, `precision=bf16` and `compile` where a run uses them.
        Values are shown as parsed, so `0.5` and `.5` name the same run."""
        agent = agent_class(self.agent)
        config = self.resolve()[1]
        label = self.agent.replace(":", ".")
        if is_multi_step(agent):
            label += f"-n{config.n_steps}"
        default = build_config(agent, None, {}).for_task(task_spec(self.task))  # as resolved
        keys = sorted({k for k, _ in self.settings} - set(BUDGET_FIELDS) - {"n_steps"})
        changed = [k for k in keys if getattr(config, k) != getattr(default, k)]
        label += "".join(f",{k}={_label_text(k, getattr(config, k))}" for k in changed)
        return label + "".join(f",{key}" for key in self.execution())

    def execution(self) -> list[str]:
        """How the run executes where that is not the study's serial fp32 loop."""
        return (
            (["overlap"] if self.overlap else [])
            + ([f"precision={self.precision}"] if self.precision != "fp32" else [])
            + (["compile"] if self.compiled else [])
        )

    def resolve(self) -> tuple[Budget, Any]:
        """The budget and the agent config, with `--set` keys applied to whichever has them."""
        settings = dict(self.settings)
        budget = with_settings(
            get_budget(self.budget), {k: v for k, v in settings.items() if k in BUDGET_FIELDS}
        )
        agent_settings = {k: v for k, v in settings.items() if k not in BUDGET_FIELDS}
        agent = agent_class(self.agent)
        if self.overlap and agent.behaviour_state is Agent.behaviour_state:  # returns None
            raise ValueError(
                f"agent {self.agent!r} defines no behaviour_state, so no copy of it can collect "
                "in another process: run it without --overlap"
            )
        config = build_config(agent, self.steps, agent_settings)
        task = task_spec(self.task)
        n_steps = getattr(config, "n_steps", 1)
        if n_steps > task.horizon:  # every window would be cut at the episode's end
            raise ValueError(
                f"n = {n_steps} is longer than {task.name}'s episodes of {task.horizon} steps; "
                f"give --steps of at most {task.horizon}"
            )
        buffer_size = getattr(config, "buffer_size", task.horizon)
        if buffer_size < task.horizon:  # the replay keeps whole episodes
            raise ValueError(
                f"buffer_size = {buffer_size} transitions holds no whole episode of "
                f"{task.name}'s {task.horizon} steps; give --set buffer_size of at least "
                f"{task.horizon}"
            )
        config = config.for_task(task)  # task-dependent defaults, as recorded
        return budget, config

    def describe(self) -> str:
        return f"{self.label} on {self.task}, seed {self.seed}"


def _check_finite(record: dict, spec: RunSpec) -> None:
    """Stops a run whose epoch record holds NaN or an infinity (JSON has neither), before its
    checkpoint, so the run's files stay those of its last good epoch."""
    numbers = {path: v for path, v in flatten(record).items() if isinstance(v, float)}
    bad = [f"{path} = {v}" for path, v in numbers.items() if not math.isfinite(v)]
    if bad:
        raise FloatingPointError(
            f"{spec.describe()} diverged at epoch {record.get('epoch')}: {', '.join(bad)}; its "
            "records stop at the epoch before (a rerun, being deterministic, diverges again)"
        )


def _label_text(key: str, value: Any) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    if any(c in text for c in "/\\") or not text.isprintable():  # the label is a folder name
        raise ValueError(
            f"--set {key}={text!r}: the value names the run's folder, so it cannot hold a slash, "
            "a backslash or a control character"
        )
    return text


MAX_SEED = 2**32 - 1  # numpy and Gymnasium refuse negative seeds; 32 bits suit every seeder


def check_seed(seed: int, option: str = "--seed") -> int:
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{option} {seed}: a seed is a whole number from 0 to {MAX_SEED}")
    return seed


def parse_seeds(text: str) -> list[int]:
    """`3` means the first three study seeds (111, 222, 333); `1,2,7` means those seeds."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    bad = [p for p in parts if not (p.isascii() and p.isdigit())]
    if not parts or bad:
        raise ValueError(
            f"--seeds {text!r}: give a count of study seeds (such as 3) or a comma-separated "
            f"list of seeds (such as 111,222){f', not {bad[0]!r}' if bad else ''}"
        )
    if len(parts) == 1:
        count = int(parts[0])
        if not 1 <= count <= 50:  # `--seeds 111` is a seed, not 111 runs
            one = f", or one seed with --seed {count}" if count <= MAX_SEED else ""
            raise ValueError(
                f"--seeds {count} asks for {count} seeds; give a count from 1 to 50 or a list "
                f"such as 111,222{one}"
            )
        return [111 * (i + 1) for i in range(count)]
    seeds = [check_seed(int(p), "--seeds") for p in parts]
    if repeated := sorted({s for s in seeds if seeds.count(s) > 1}):
        raise ValueError(
            f"--seeds {text!r} names seed {', '.join(map(str, repeated))} more than once; a seed "
            "makes one run, so give each once"
        )
    return seeds


def resolved_config(spec: RunSpec) -> dict[str, Any]:
    budget, config = spec.resolve()
    resolved = {
        "agent": spec.agent,
        "label": spec.label,
        "task": spec.task,
        "seed": spec.seed,
        "budget": dataclasses.asdict(budget),
        "config": dataclasses.asdict(config),
    }
    # recorded only where they differ from the serial fp32 loop, so older records still match
    if spec.overlap:
        resolved["overlap"] = True
    if spec.precision != "fp32":
        resolved["precision"] = spec.precision
    if spec.compiled:
        resolved["compile"] = True
    return json.loads(json.dumps(resolved))  # as it reads back from config.json


def run_one(spec: RunSpec, root: Path, report: Callable[[Event], None] = lambda e: None) -> dict:
    """Runs (or resumes, or skips) one run and returns its final record; RunBusy, before any
    record is read or written, if another process holds the run's lock. A failure is also
    written to the run's error.txt, for the report; a retry removes it."""
    folder = RunFolder(root, spec.task, spec.label, spec.seed)
    with run_lock(folder.path, spec.describe()):
        folder.error.unlink(missing_ok=True)
        try:
            return _run_locked(spec, root, report)
        except Exception as error:
            _keep_error(folder, error)
            raise


def _keep_error(folder: RunFolder, error: Exception) -> None:
    message = " ".join(f"{type(error).__name__}: {error}".split())  # one line
    try:
        if folder.path.is_dir():  # a run whose folder was deleted must not recreate it
            write_atomic(folder.error, (message + "\n").encode())
    except OSError:  # an unwritable results folder: the command reports the error itself
        pass


def _run_locked(spec: RunSpec, root: Path, report: Callable[[Event], None]) -> dict:
    from gcrl_bench.baselines.threads import cpu, torch_threads
    from gcrl_bench.trainer import Trainer  # imports the learner

    folder = RunFolder(root, spec.task, spec.label, spec.seed)
    wanted = resolved_config(spec)
    # a results folder opened with its marker must keep it: writing on would recreate it bare
    marker = root / MARKER if (root / MARKER).exists() else None
    folder.remove_orphans()  # temp files of writes a kill interrupted
    earlier: dict = {}
    if folder.config.exists():
        _check_config(folder, wanted, spec)
        earlier = folder.read_json_config()
    elif folder.has_records():
        raise RecordError(
            f"{folder.path} holds records of {spec.describe()} but no config.json, so its "
            "budget and config are unknown; delete that folder to recompute the run"
        )
    if folder.is_finished():
        final = folder.read_final()
        report({"kind": "skip", "run": spec.describe(), "final": final})
        return final
    setup = {
        "versions": versions(),
        "code": source_commit(),
        "torch_threads": torch_threads(),
        "cpu": cpu(),
    }
    history = earlier.get("earlier_setups", [])
    write_json(
        folder.config, {**wanted, **setup, **({"earlier_setups": history} if history else {})}
    )

    budget, config = spec.resolve()
    agent = agent_class(spec.agent)(task_spec(spec.task), config, seed=spec.seed)
    with Trainer(agent, budget, spec.seed, spec.overlap, spec.precision, spec.compiled) as trainer:
        return _train(trainer, folder, wanted, spec, marker, report, earlier)


# what fixes a run's numbers besides its config and seed
SETUP_FIELDS = ("versions", "code", "torch_threads", "cpu")


def _note_setup_change(folder: RunFolder, earlier: dict, epochs_done: int) -> None:
    """A run resumed on another setup than its last attempt's keeps that setup in its
    config.json, under earlier_setups with the epochs done by then: its records are no one
    setup's, and a replay on one can mismatch however honest."""
    config = folder.read_json_config()
    before = {key: earlier.get(key) for key in SETUP_FIELDS}
    if epochs_done == 0 or before == {key: config.get(key) for key in SETUP_FIELDS}:
        return
    history = [*config.get("earlier_setups", []), {"epochs": epochs_done, **before}]
    write_json(folder.config, {**config, "earlier_setups": history})


def _train(
    trainer: Trainer,
    folder: RunFolder,
    wanted: dict,
    spec: RunSpec,
    marker: Path | None,
    report: Callable[[Event], None],
    earlier: dict,
) -> dict:
    """Trains the run from its checkpoint, if any, to its last epoch, recording each epoch;
    `earlier` is the config.json of its last attempt, if any."""
    budget = trainer.budget
    records: list[dict] = []
    checkpoint = folder.load_checkpoint()
    if checkpoint is not None:
        trainer.load_state_dict(checkpoint["trainer"])
        records = checkpoint["records"]
        folder.write_epochs(records)  # the checkpoint is the source of truth after a kill
        _note_setup_change(folder, earlier, len(records))
    report(
        {"kind": "start", "run": spec.describe(), "epochs": budget.epochs, "done": trainer.epoch}
    )
    tensorboard = TensorBoardLog(folder.path / "tensorboard")
    while not trainer.done:
        record = trainer.run_epoch().to_dict()
        _check_finite(record, spec)
        records.append(record)
        _check_still_there(folder, wanted, spec, marker)
        folder.save_checkpoint({"trainer": trainer.state_dict(), "records": records})
        folder.write_epochs(records)
        tensorboard.write(record)
        report({"kind": "epoch", "run": spec.describe(), "record": record})
    tensorboard.close()
    final = {
        "success_rate": records[-1]["success_rate"],
        "bias": records[-1]["bias"],
        "epochs": len(records),
        "env_steps": records[-1]["env_steps"],
        "updates": records[-1]["updates"],
        "wall_time": records[-1]["wall_time"],
        "success_curve": [r["success_rate"] for r in records],
    }
    _check_still_there(folder, wanted, spec, marker)
    write_json(folder.final, final)
    folder.checkpoint.unlink(missing_ok=True)  # the replay is large; a finished run needs none
    report({"kind": "done", "run": spec.describe(), "final": final})
    return final


def _check_config(folder: RunFolder, wanted: dict, spec: RunSpec) -> None:
    if problem := _config_conflict(folder, wanted, spec):
        raise RecordError(problem)


def config_conflict(spec: RunSpec, root: Path) -> str | None:
    """Why the run's folder under `root` cannot be resumed by `spec`: it holds the run made with
    another configuration. None if it holds none, or the same one (or records the run itself
    will report as corrupt)."""
    folder = RunFolder(root, spec.task, spec.label, spec.seed)
    if not folder.config.exists():
        return None
    try:
        return _config_conflict(folder, resolved_config(spec), spec)
    except RecordError:
        return None


def _config_conflict(folder: RunFolder, wanted: dict, spec: RunSpec) -> str | None:
    on_disk = folder.read_json_config()
    differences = [
        f"{field}: {a!r} on disk, {b!r} asked"
        for field, a, b in differing_fields({key: on_disk.get(key) for key in wanted}, wanted)
    ]
    if not differences:
        return None
    shown = "; ".join(differences[:3]) + ("; ..." if len(differences) > 3 else "")
    return (
        f"{folder.path} holds {spec.describe()} made with another configuration ({shown}); "
        "use another --out folder, or delete that run to recompute it"
    )


def _check_still_there(folder: RunFolder, wanted: dict, spec: RunSpec, marker: Path | None) -> None:
    """Stops a run whose records were deleted under it: writing on would recreate its folder
    without the config (or the results folder without its marker), and a rerun with another
    budget would then mix two budgets in one run."""
    if marker is not None and not marker.exists():
        raise RecordError(
            f"{marker} disappeared while {spec.describe()} was running; stopped the run rather "
            "than recreate the results folder; rerun the command to start again"
        )
    if not folder.config.exists():
        raise RecordError(
            f"{folder.config} disappeared while {spec.describe()} was running; stopped it rather "
            f"than write records without their config; delete {folder.path} and rerun to "
            "recompute it"
        )
    _check_config(folder, wanted, spec)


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
    from gcrl_bench.executors import LocalExecutor, RayExecutor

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
    from gcrl_bench.baselines.threads import set_torch_threads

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
    from gcrl_bench.executors import ResultsUnreachable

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
# estimate: env steps per second while collecting (policy calls included) and seconds per
# gradient step at batch 1024. Against the suite's paper-budget runs of HER, BR-MHER and WGCSL
# (benchmarks/README.md), the estimate is within 15% on the machine they ran on.
_STEPS_PER_SECOND = {"fetch": 700, "hand": 600, "sawyer": 700, "grid": 6000}
_UPDATE_SECONDS = {"fetch": 0.03, "hand": 0.04, "sawyer": 0.03, "grid": 0.12}


def epochs_done(spec: RunSpec, root: Path) -> int:
    """How many of the run's epochs are on disk already (a resume starts after them)."""
    try:
        return len(RunFolder(root, spec.task, spec.label, spec.seed).read_epochs())
    except RecordError:  # the run itself will report it
        return 0


def estimate_seconds(spec: RunSpec, done: int = 0) -> float:
    """A rough single-core-pair estimate of the wall time of the run's epochs after `done`."""
    budget, config = spec.resolve()
    task = task_spec(spec.task)
    episodes = budget.epochs * (
        budget.cycles(task) * budget.episodes_per_cycle + budget.test_episodes
    )
    env_seconds = episodes * task.horizon / _STEPS_PER_SECOND[task.family]
    n = getattr(config, "n_steps", 1)
    updates = budget.epochs * budget.cycles(task) * budget.batches_per_cycle
    total = env_seconds + updates * _UPDATE_SECONDS[task.family] * (1 + 0.25 * (n - 1))
    return total * max(0, budget.epochs - done) / budget.epochs
