"""One run: train it as an independent job that checkpoints every epoch, or resume or skip it."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcrl_bench.envs import task_spec
from gcrl_bench.run.locks import run_lock
from gcrl_bench.run.plugins import agent_class, agent_source
from gcrl_bench.run.records import (
    MARKER,
    RecordError,
    RunFolder,
    differing_fields,
    flatten,
    loaded_code,
    quoted,
    run_identity,
    versions,
    write_atomic,
    write_json,
)
from gcrl_bench.run.specs import RunSpec, resolved_config
from gcrl_bench.run.tensorboard import TensorBoardLog
from gcrl_bench.run.trainer import Trainer  # imported where used: it imports torch

# {"kind": "start" | "epoch" | "done" | "skip" | "error" | "busy", "run": label, ...}
Event = dict[str, Any]


def run_one(spec: RunSpec, root: Path, report: Callable[[Event], None] = lambda e: None) -> dict:
    """Runs (or resumes, or skips) one run and returns its final record; RunBusy, before any
    record is read or written, if another process holds the run's lock. A failure is also
    written to the run's error.txt, for the report; a retry removes it."""
    folder = RunFolder(root, spec.task, spec.label, spec.seed)
    folder.check_own_folder()  # before the lock, which is a file in it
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
    from gcrl_bench.baselines.threads import cpu, torch_threads  # imports torch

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
        if final["epochs"] == wanted["budget"]["epochs"]:
            report({"kind": "skip", "run": spec.describe(), "final": final})
            return final
        _open_for_more_epochs(folder, final["epochs"], spec)
    setup = {
        "versions": versions(),
        "code": loaded_code(),
        "torch_threads": torch_threads(),
        "cpu": cpu(),
    }
    if plugin := agent_source(agent_class(spec.agent)):  # a built-in's code is gcrl-bench's
        setup["agent_code"] = plugin
    history = earlier.get("earlier_setups", [])
    write_json(
        folder.config, {**wanted, **setup, **({"earlier_setups": history} if history else {})}
    )

    agent = agent_class(spec.agent)(task_spec(spec.task), spec.resolved.config, seed=spec.seed)
    budget = spec.resolved.budget
    with Trainer(agent, budget, spec.seed, spec.overlap, spec.precision, spec.compiled) as trainer:
        return _train(trainer, folder, wanted, spec, marker, report, earlier)


def _open_for_more_epochs(folder: RunFolder, epochs: int, spec: RunSpec) -> None:
    """Makes a finished run unfinished again, to continue from its last checkpoint: its first
    epochs stay as they are, since nothing a run computes depends on its number of epochs."""
    if not folder.checkpoint.exists():
        raise RecordError(
            f"{spec.describe()} finished its {epochs} epochs without keeping its checkpoint, so "
            f"it cannot continue; delete {folder.path} to recompute it"
        )
    folder.final.unlink()  # before config.json names the new budget: a kill leaves a resumable run


# what fixes a run's numbers besides its config and seed
SETUP_FIELDS = ("versions", "code", "agent_code", "torch_threads", "cpu")


def _note_setup_change(folder: RunFolder, earlier: dict, epochs_done: int) -> None:
    """A run resumed on another setup than its last attempt's keeps that setup in its
    config.json, under earlier_setups with the epochs done by then: its records are no one
    setup's, and a replay on one can mismatch however honest."""
    config = folder.read_json_config()
    if epochs_done == 0 or all(earlier.get(key) == config.get(key) for key in SETUP_FIELDS):
        return
    before = {key: earlier[key] for key in SETUP_FIELDS if key in earlier}  # as recorded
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
    identity = run_identity(wanted)
    checkpoint = folder.load_checkpoint(identity)
    if checkpoint is not None:
        trainer.load_state_dict(checkpoint["trainer"])
        records = checkpoint["records"]
        folder.write_epochs(records)  # the checkpoint is the source of truth after a kill
        _note_setup_change(folder, earlier, len(records))
    report(
        {"kind": "start", "run": spec.describe(), "epochs": budget.epochs, "done": trainer.epoch}
    )
    tensorboard = TensorBoardLog(folder.path / "tensorboard")
    try:  # a stopped run closes its log too (its writer is a thread with a file open)
        while not trainer.done:
            record = trainer.run_epoch().to_dict()
            _check_finite(record, spec)
            records.append(record)
            _check_still_there(folder, wanted, spec, marker)
            folder.save_checkpoint({"trainer": trainer.state_dict(), "records": records}, identity)
            folder.write_epochs(records)
            tensorboard.write(record)
            report({"kind": "epoch", "run": spec.describe(), "record": record})
    finally:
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
    write_json(folder.final, final)  # the checkpoint stays: a later budget may add epochs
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
    """Why the run on disk is not `wanted` or its start: another configuration, or more epochs
    than asked (fewer are a run to continue)."""
    on_disk = folder.read_json_config()
    differences = [
        f"{field}: {quoted(a)} on disk, {quoted(b)} asked"
        for field, a, b in differing_fields({key: on_disk.get(key) for key in wanted}, wanted)
        if field != "budget.epochs"
    ]
    if not differences:
        done, asked = len(folder.read_epochs()), wanted["budget"]["epochs"]
        if done <= asked:
            return None
        return (
            f"{folder.path} holds {done} epochs of {spec.describe()}, more than the {asked} "
            "asked; a track that scores the first epochs reads them from the longer run, so ask "
            f"for {done} or more, or use another --out folder"
        )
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


def _check_finite(record: dict, spec: RunSpec) -> None:
    """Stops a run whose epoch record holds NaN or an infinity (JSON has neither), before its
    checkpoint, so the run's files stay those of its last good epoch."""
    bad = [
        f"{path} = {v}"
        for path, v in flatten(record).items()
        if isinstance(v, float) and not math.isfinite(v)
    ]
    if bad:
        raise FloatingPointError(
            f"{spec.describe()} diverged at epoch {record.get('epoch')}: {', '.join(bad)}; its "
            "records stop at the epoch before (a rerun, being deterministic, diverges again)"
        )
