"""Replay verification: re-run a submission's runs for their first epochs and compare the records.

Two checks:
- exact: a run is deterministic per seed for given library versions, torch thread count and CPU
  kernels, so an honest submission's epoch records come back identical, wall times aside. A
  mismatch means the records were not made by this agent's code with this config and seed, or
  the replay ran other library versions than the run.
- tolerance, for other kernels, whose float results can differ in their last bits, which training
  amplifies: each epoch's success rate and mean biases must lie within `success_tolerance` and
  `bias_tolerance` of the submitted ones, and its counters must be equal. It catches numbers
  that no run of this agent, config and seed produced, not small edits.
A run that recorded this CPU gets the exact check; any other gets the exact check where its
records come back identical (other kernels often compute the same), else the tolerance check.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from statistics import NormalDist
from typing import Any, Literal

from gcrl_bench.envs import task_spec
from gcrl_bench.run.budgets import get_budget
from gcrl_bench.run.executors import WorkerPool, post
from gcrl_bench.run.plugins import agent_class, agent_source, build_config, recorded_n
from gcrl_bench.run.records import (
    MACHINE_FIELDS,
    describe_cpu,
    differing_fields,
    loaded_code,
    versions,
)
from gcrl_bench.run.trainer import Trainer

Check = Literal["exact", "tolerance"]
Mode = Literal["exact", "tolerance", "auto"]  # auto: exact if identical, else tolerance
CHECKS = {
    "exact": "identical records",
    "tolerance": "success and biases within tolerances",
}
FAMILY_LEVEL = 0.05  # an honest run fails the tolerance check's success test this rarely
BIAS_RELATIVE, BIAS_ABSOLUTE = 0.25, 0.05  # of the submitted bias; of the task's 1 / (1 - gamma)


@dataclass(frozen=True)
class Replay:
    task: str
    seed: int
    epochs: int  # replayed: all that were asked for, or (exact) up to the first that differs
    differences: tuple[str, ...]  # "epoch 2 success_rate: submitted 0.9, replayed 0.8"
    check: Check = "exact"
    records: tuple[dict, ...] = ()  # the epochs replayed, as a submission holds them

    @property
    def matches(self) -> bool:
        return not self.differences


def mode_for(run: dict, here: dict[str, str]) -> Mode:
    """Exact where the run recorded this CPU (model and kernels); elsewhere exact if its records
    come back identical, else within tolerances."""
    return "exact" if run.get("cpu") == here else "auto"


def success_tolerance(submitted: float, replayed: float, episodes: int, epochs: int) -> float:
    """The largest |submitted - replayed| test success rate that the test episodes' sampling
    explains: a two-sample binomial interval of `episodes` episodes each, two-sided at level
    FAMILY_LEVEL / `epochs` (Bonferroni over the epochs compared), around the pooled rate with
    one success and one failure added (so that it is never 0 or 1), plus one episode."""
    z = NormalDist().inv_cdf(1 - FAMILY_LEVEL / (2 * epochs))
    pooled = (episodes * (submitted + replayed) + 1) / (2 * episodes + 2)
    return z * math.sqrt(2 * pooled * (1 - pooled) / episodes) + 1 / episodes


def bias_tolerance(submitted: float, gamma: float, success_shift: float = 0.0) -> float:
    """How far a replay's mean ISB or TSB may lie from the submitted one: BIAS_RELATIVE of it,
    and at least BIAS_ABSOLUTE of the largest return, 1 / (1 - gamma) (2.5 at T = 50), plus
    `success_shift`, what the difference in success rates moves the mean by."""
    return max(BIAS_RELATIVE * abs(submitted), BIAS_ABSOLUTE / (1 - gamma)) + success_shift


def success_shift(key: str, theirs: dict, ours: dict) -> float:
    """How far the mean bias `key` moves when the share of successful test episodes moves from
    the submitted run's to the replay's: the mean is s b_success + (1 - s) b_failure, so
    |delta s| |b_failure - b_success|, the split means taken from the submitted epoch where it
    has both, else from the replay's (0 where neither has both)."""
    for record in (theirs, ours):
        bias = record.get("bias") or {}
        success, failure = bias.get(f"{key}_success"), bias.get(f"{key}_failure")
        if success is not None and failure is not None:
            moved = abs(theirs["success_rate"] - ours["success_rate"])
            return moved * abs(failure - success)
    return 0.0


def tolerance_differences(
    submitted: Sequence[dict], replayed: Sequence[dict], episodes: int, gamma: float
) -> tuple[str, ...]:
    """The epochs' values beyond the tolerance check's bounds: counters unequal, success rate or
    mean bias (ISB, TSB) too far from the submitted one."""
    found = []
    for epoch, (theirs, ours) in enumerate(zip(submitted, replayed, strict=True), 1):
        for key in ("env_steps", "updates"):
            if theirs.get(key) != ours.get(key):
                found.append(
                    f"epoch {epoch} {key}: submitted {theirs.get(key)!r}, replayed {ours[key]!r}"
                )
        a, b = theirs["success_rate"], ours["success_rate"]
        bound = success_tolerance(a, b, episodes, len(submitted))
        if abs(a - b) > bound:
            found.append(
                f"epoch {epoch} success_rate: submitted {a!r}, replayed {b!r}, more than "
                f"{bound:.3f} apart"
            )
        for key in ("isb", "tsb"):
            a, b = (theirs.get("bias") or {}).get(key), (ours.get("bias") or {}).get(key)
            if (a is None) != (b is None):
                found.append(f"epoch {epoch} bias.{key}: submitted {a!r}, replayed {b!r}")
            elif a is not None and abs(a - b) > (
                bound := bias_tolerance(a, gamma, success_shift(key, theirs, ours))
            ):
                found.append(
                    f"epoch {epoch} bias.{key}: submitted {a!r}, replayed {b!r}, more than "
                    f"{bound:.3g} apart"
                )
    return tuple(found)


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def select_runs(
    document: dict, seeds: Sequence[int] | None, tasks: Sequence[str] | None
) -> list[dict]:
    """The submission's runs of the given seeds and tasks (all when None); a seed or task it has
    no run of is a ValueError, as a typo would otherwise replay less than was asked."""
    for option, asked, key in (("--seeds", seeds, "seed"), ("--tasks", tasks, "task")):
        held = sorted({run[key] for run in document["runs"]})
        if lacking := [item for item in asked or () if item not in held]:
            raise ValueError(
                f"{option}: the submission has no run of {key} {', '.join(map(str, lacking))}; "
                f"its {key}s are {', '.join(map(str, held))}"
            )
    chosen = [
        run
        for run in document["runs"]
        if (seeds is None or run["seed"] in seeds) and (tasks is None or run["task"] in tasks)
    ]
    return chosen  # not empty: a valid submission has every seed on every task


def settings_problems(document: dict) -> list[str]:
    """A submission is one config of its agent: its runs' configs hold the agent's settings, no
    more and no fewer, and where its defaults depend on the task, the runs on each task differ
    from them (n aside) in the same settings, by the same values. The problems where they do not
    (runs tuned per task under one label: one line per way they differ)."""
    agent = agent_class(document["agent"])
    fields = {f.name for f in dataclasses.fields(agent.Config)}
    problems = []
    for i, run in enumerate(document["runs"]):
        if unknown := sorted(set(run["config"]) - fields):
            problems.append(f"runs[{i}].config: {', '.join(unknown)}: no setting of {agent.name}")
        if missing := sorted(fields - set(run["config"])):
            problems.append(f"runs[{i}].config: lacks {agent.name}'s {', '.join(missing)}")
    if problems:  # a replay would fail, or run a default the run may not have had
        return problems
    ways: dict[str, list[str]] = {}
    for run in document["runs"]:
        n_setting = dict(recorded_n(agent, run.get("n_steps")))
        default = build_config(agent, n_setting).for_task(task_spec(run["task"]))
        defaults = _as_json(dataclasses.asdict(default))
        changed = {k: v for k, v in run["config"].items() if defaults[k] != v}  # keys: above
        ways.setdefault(json.dumps(changed, sort_keys=True), []).append(
            f"{run['task']} seed {run['seed']}"
        )
    if len(ways) <= 1:
        return []
    for way, runs in ways.items():
        changed = ", ".join(f"{k}={json.dumps(v)}" for k, v in json.loads(way).items())
        shown = ", ".join(runs[:3]) + (", ..." if len(runs) > 3 else "")
        problems.append(
            f"{_count(runs)} ({shown}) differ from the agent's defaults on their task in "
            f"{changed or 'nothing'}"
        )
    return problems


def replay(
    agent: str,
    run: dict,
    epochs: int,
    on_epoch: Callable[[int], None] = lambda epoch: None,
    mode: Mode = "exact",
    prepare: Callable[[Any], None] = lambda agent: None,
) -> Replay:
    """Re-runs one submitted run, up to its first `epochs` epochs, with its recorded config, seed,
    budget, thread count and precision. The exact check compares each epoch's record as it ends
    with the submitted one, all but the wall time (on runs that recorded no code commit, the
    actor loss as they recorded it), and stops at the first epoch that differs: training
    amplifies a difference, so later epochs would only differ more. The tolerance check replays
    every epoch, then compares them (`tolerance_differences`); mode auto makes the exact check
    where every epoch came back identical, else the tolerance one. `on_epoch` hears of each
    epoch replayed; `prepare` gets the agent before its first epoch (a measurement's hook)."""
    import torch  # heavy: only a replay loads it

    cls = agent_class(agent)
    config = cls.Config(**run["config"])
    submitted = run["epoch_records"][:epochs]
    budget = dataclasses.replace(get_budget(run["budget"]["name"]), epochs=len(submitted))
    ignored, factor = MACHINE_FIELDS, None
    if "code" not in run:  # made before TD3's actor loss was the mean of its own steps
        factor = actor_loss_before_code(config, budget.batches_per_cycle)
        if factor is None:
            ignored = (*MACHINE_FIELDS, "actor_loss")
    threads = torch.get_num_threads()
    torch.set_num_threads(run.get("torch_threads") or 1)
    try:
        agent = cls(task_spec(run["task"]), config, seed=run["seed"])
        prepare(agent)
        precision = run.get("precision", "fp32")
        epoch, differences, replayed = 0, (), []
        with Trainer(agent, budget, run["seed"], precision=precision) as trainer:
            for epoch, record in enumerate(submitted, 1):
                got = _as_json(trainer.run_epoch().to_dict())
                if factor is not None and "actor_loss" in got.get("train", {}):
                    got["train"]["actor_loss"] *= factor
                replayed.append(got)
                differences += tuple(
                    f"epoch {epoch} {field}: submitted {a!r}, replayed {b!r}"
                    for field, a, b in differing_fields(record, got, ignored)
                )
                on_epoch(epoch)
                if differences and mode == "exact":
                    break
    finally:
        torch.set_num_threads(threads)
    records = tuple(replayed)
    if mode == "exact" or (mode == "auto" and not differences):
        return Replay(run["task"], run["seed"], epoch, differences, "exact", records)
    gamma = task_spec(run["task"]).gamma
    differences = tolerance_differences(submitted, replayed, budget.test_episodes, gamma)
    return Replay(run["task"], run["seed"], epoch, differences, "tolerance", records)


def _replay_posting(agent: str, run: dict, epochs: int, mode: Mode) -> Replay:
    """`replay` in a pool worker, which posts each epoch replayed to the driver."""
    return replay(agent, run, epochs, lambda epoch: post((run["task"], run["seed"], epoch)), mode)


def actor_loss_before_code(config: Any, batches_per_cycle: int) -> float | None:
    """Runs made before gcrl-bench recorded its code commit averaged each statistic over all of
    a cycle's steps, so TD3's actor loss, from every actor_delay-th step only, holds 1 /
    actor_delay of its mean. The factor that makes a replay's actor loss that, where it is
    exact (actor_delay a power of two dividing the cycle's steps); None elsewhere."""
    delay = getattr(config, "actor_delay", 1)  # checked by the config: a whole number >= 1
    exact = delay & (delay - 1) == 0 and batches_per_cycle % delay == 0
    return 1 / delay if exact else None


def _as_json(value: Any) -> Any:
    return json.loads(json.dumps(value))  # as a submission holds it


def cpu_notes(runs: Sequence[dict], here: dict[str, str]) -> list[str]:
    """Why some of these runs may mismatch on this CPU however honestly they were made: torch's
    float results differ in their last bits between CPUs, and training amplifies that."""
    unrecorded = [run for run in runs if "cpu" not in run]
    elsewhere: dict[str, list[dict]] = {}
    for run in runs:
        if "cpu" in run and run["cpu"] != here:
            elsewhere.setdefault(describe_cpu(run["cpu"]), []).append(run)
    notes = [
        f"{_count(group)} ran on {where}, this replay runs on {describe_cpu(here)}: each is "
        "replayed for all its epochs, then checked exactly if they come back identical, else "
        "within tolerances"
        for where, group in elsewhere.items()
    ]
    if unrecorded:
        notes.append(
            f"{_count(unrecorded)} recorded no CPU (made before gcrl-bench recorded it): each is "
            "checked exactly if its records come back identical, else within tolerances"
        )
    return notes


def version_notes(runs: Sequence[dict], here: dict[str, str]) -> list[str]:
    """The packages this replay runs at other versions than the runs recorded: a mismatch can
    come from any of them however honest the runs."""
    recorded: dict[str, set[str]] = {}
    for run in runs:
        for name, version in (run.get("versions") or {}).items():
            if name in here and version != here[name]:
                recorded.setdefault(name, set()).add(version)
    return [
        f"the runs recorded {name} {', '.join(sorted(found))}, this replay runs {here[name]}: "
        "they can mismatch however honest; replay them with the versions they recorded"
        for name, found in recorded.items()
    ]


def resume_notes(runs: Sequence[dict]) -> list[str]:
    """The runs resumed on another setup than they began with: no one machine can replay them."""
    mixed = [run for run in runs if run.get("earlier_setups")]
    if not mixed:
        return []
    they, their = ("it", "its") if len(mixed) == 1 else ("they", "their")
    return [
        f"{_count(mixed)} resumed on another setup (versions, code, torch threads or CPU) than "
        f"{they} began with (see {their} earlier_setups): a replay on one setup can mismatch "
        "however honest"
    ]


def code_notes(runs: Sequence[dict], here: dict[str, Any] | None) -> list[str]:
    """The runs made by gcrl-bench code of another commit than this replay's, or from a checkout
    with changes: where the code changed in between, a mismatch need not mean a forgery."""
    others = _grouped(runs, "code", lambda c: c != here or c["modified"], _describe_code)
    this = _describe_code(here) if here else "a release without a commit"
    return [
        f"{_count(group)} ran gcrl-bench {where}, this replay runs {this}: where the code "
        "changed in between they can mismatch however honest"
        for where, group in others.items()
    ]


def agent_code_notes(runs: Sequence[dict], here: dict[str, Any] | None) -> list[str]:
    """The runs of a plug-in agent whose class or defining file differ from those this replay
    loads: where the agent's code changed in between, a mismatch need not mean a forgery."""

    def differs(code: dict) -> bool:
        return here is None or (code["agent"], code["sha256"]) != (here["agent"], here["sha256"])

    others = _grouped(runs, "agent_code", differs, _describe_agent_code)
    this = _describe_agent_code(here) if here else "a built-in agent"
    return [
        f"{_count(group)} ran {where}, this replay loads {this}: where the agent's code "
        "changed in between they can mismatch however honest"
        for where, group in others.items()
    ]


def _grouped(
    runs: Sequence[dict], field: str, differs: Callable[[dict], bool], describe: Callable
) -> dict[str, list[dict]]:
    """The runs whose recorded `field` differs from this replay's, by its description."""
    groups: dict[str, list[dict]] = {}
    for run in runs:
        if (value := run.get(field)) and differs(value):
            groups.setdefault(describe(value), []).append(run)
    return groups


def _describe_agent_code(code: dict[str, Any]) -> str:
    sha256 = f"SHA-256 {code['sha256'][:12]}" if code["sha256"] else "no source file"
    return f"{code['agent']} ({sha256})"


def _describe_code(code: dict[str, Any]) -> str:
    changes = {True: " with changes", False: "", None: ""}[code["modified"]]
    return f"commit {code['commit'][:12]}{changes}"


def _count(runs: Sequence[dict]) -> str:
    return "1 run" if len(runs) == 1 else f"{len(runs)} runs"


def verify(
    document: dict,
    epochs: int,
    seeds: Sequence[int] | None = None,
    tasks: Sequence[str] | None = None,
    report: Callable[[Replay], None] = lambda r: None,
    jobs: int = 1,
    on_epoch: Callable[[str, int, int], None] = lambda task, seed, epoch: None,
    mode: Callable[[dict], Mode] = lambda run: "exact",
) -> list[Replay]:
    """Replays the chosen runs of a valid submission, `jobs` at a time (each in a process of its
    own where more than one), each in the mode `mode(run)` names, and returns them in the file's
    order. `report` hears of each as it ends, `on_epoch(task, seed, epoch)` of each epoch
    replayed."""
    chosen, agent = select_runs(document, seeds, tasks), document["agent"]
    if jobs == 1:
        replays = []
        for run in chosen:
            on_run_epoch = partial(on_epoch, run["task"], run["seed"])
            replays.append(replay(agent, run, epochs, on_run_epoch, mode(run)))
            report(replays[-1])
        return replays

    with WorkerPool(min(jobs, len(chosen))) as workers:
        futures = [workers.submit(_replay_posting, agent, run, epochs, mode(run)) for run in chosen]
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            for event in workers.events():  # a job's events are sent before its result
                on_epoch(*event)
            for future in done:
                report(future.result())
    return [future.result() for future in futures]


def verification_record(sha256: str, document: dict, replays: Sequence[Replay]) -> dict:
    """What the board shows of a verification: which file (the SHA-256 of the bytes replayed),
    which runs, with which versions and code, on which CPU."""
    from gcrl_bench.baselines.threads import cpu  # imports torch

    plugin = agent_source(agent_class(document["agent"]))
    return {
        "submission": f"{document['track']}/{document['name']}.json",
        "sha256": sha256,
        "verified": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "versions": versions(),
        "code": loaded_code(),
        **({"agent_code": plugin} if plugin else {}),
        "cpu": cpu(),
        "runs": [
            {
                "task": r.task,
                "seed": r.seed,
                "epochs": r.epochs,
                "matches": r.matches,
                "check": r.check,
            }
            for r in replays
        ],
    }


SETUP = ("submission", "sha256", "versions", "code", "agent_code", "cpu")  # what one record vouches


def with_earlier_runs(record: dict, earlier: Any, document: dict) -> tuple[dict, int]:
    """The record of this replay, joined by the runs an earlier record replayed on the same setup
    (the same file, versions, code, agent code and CPU) that this one did not, or did for fewer
    epochs, so a submission can be verified a few seeds at a time; and how many runs it kept. An
    earlier record of another setup, or of a checkout with changes (which changes, it cannot say),
    or not one gcrl-bench wrote on a full match, is replaced."""
    runs = earlier.get("runs") if isinstance(earlier, dict) else None
    same = isinstance(runs, list) and all(earlier.get(key) == record.get(key) for key in SETUP)
    same = same and not (record["code"] or {}).get("modified")
    if not same or not all(isinstance(r, dict) and r.get("matches") is True for r in runs):
        return record, 0
    theirs_of = {(run.get("task"), run.get("seed")): run for run in runs}
    ours_of = {(run["task"], run["seed"]): run for run in record["runs"]}
    joined, kept = [], 0
    for key in [(run["task"], run["seed"]) for run in document["runs"]]:  # the file's order
        ours, theirs = ours_of.get(key), theirs_of.get(key)
        if theirs is not None and (ours is None or _epochs(ours) < _epochs(theirs)):
            joined.append(theirs)
            kept += 1
        elif ours is not None:
            joined.append(ours)
    return {**record, "runs": joined}, kept


def _epochs(run: dict) -> int:
    epochs = run.get("epochs")
    return epochs if isinstance(epochs, int) else 0
