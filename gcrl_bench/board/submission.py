"""Leaderboard submissions: bundle a results folder into one file, and read such a file.

A submission is one JSON file (schema: gcrl_bench/submission.schema.json, shipped with the
package) for one track (gcrl_bench.run.tracks): metadata about the agent and one entry per finished
run (task, seed, final success, ISB, TSB, the success curve, every epoch's record, budget, n,
config, versions). gcrl_bench.board.validation checks one.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import re
import urllib.parse
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from gcrl_bench.run.records import CHECKOUT, RunFolder, loads_strict, run_folders
from gcrl_bench.run.tracks import Track

FORMAT = 2
MAX_BYTES = 8 * 2**20  # a paper-track submission is about 2 MB
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"  # as in the schema: the name is a file name
LINK_PATTERN = r"^https?://\S+$"  # as in the schema


class SubmissionError(ValueError):
    """A results folder that cannot be bundled, or a submission file that cannot be read."""


# -- bundling a results folder ---------------------------------------------------------------------
def checkout_board() -> Path | None:
    """The leaderboard folder of the checkout gcrl-bench runs from; None for an installed wheel."""
    board = CHECKOUT / "leaderboard"
    return board if (board / "submissions").is_dir() else None


def labels(results: Path) -> dict[str, int]:
    """Agent label -> number of finished runs, in RESULTS/runs/<task>/<label>/seed<seed>."""
    found: dict[str, int] = {}
    for task, label, seed in run_folders(results):
        if RunFolder(results, task, label, seed).is_finished():
            found[label] = found.get(label, 0) + 1
    return found


def choose_label(results: Path, label: str | None) -> str:
    """The label to bundle: the one given, or the only one the folder holds."""
    if not results.is_dir():
        raise SubmissionError(
            f"{results} is no folder; give the --out folder of a finished gcrl-bench run"
        )
    found = labels(results)
    listing = ", ".join(f"{name} ({count} runs)" for name, count in found.items())
    if not found:
        raise SubmissionError(
            f"{results} holds no finished run (RESULTS/runs/<task>/<agent>/seed<seed>/final.json); "
            "give the --out folder of a finished gcrl-bench run"
        )
    if label is None:
        if len(found) > 1:
            raise SubmissionError(
                f"{results} holds several agents: {listing}; choose one with --agent LABEL"
            )
        return next(iter(found))
    if label not in found:
        raise SubmissionError(
            f"{results} has no finished run of agent {label!r}; it holds {listing}"
        )
    return label


def run_entry(folder: RunFolder) -> dict[str, Any]:
    """One run as a submission holds it, from its config.json, epochs.json and final.json."""
    config, final = folder.read_json_config(), folder.read_final()
    bias = final.get("bias") or {}
    return {
        "task": config["task"],
        "seed": config["seed"],
        "success_rate": final["success_rate"],
        "isb": bias.get("isb"),
        "tsb": bias.get("tsb"),
        "bias": bias,
        "success_curve": final["success_curve"],
        "epochs": final["epochs"],
        "env_steps": final.get("env_steps", 0),
        "updates": final.get("updates", 0),
        "wall_time": final.get("wall_time", 0.0),
        "budget": config["budget"],
        "n_steps": config["config"].get("n_steps"),
        "config": config["config"],
        "versions": config.get("versions", {}),
        "torch_threads": config.get("torch_threads"),
        "precision": config.get("precision", "fp32"),
        **({"cpu": config["cpu"]} if "cpu" in config else {}),  # older runs did not record it
        **({"code": config["code"]} if "code" in config else {}),  # nor this
        **({"agent_code": config["agent_code"]} if "agent_code" in config else {}),  # plug-ins
        **({"earlier_setups": config["earlier_setups"]} if "earlier_setups" in config else {}),
        "epoch_records": folder.read_epochs(),
    }


def bundle(
    results: Path,
    name: str,
    track: Track,
    label: str | None = None,
    authors: Sequence[str] = (),
    link: str = "",
    description: str = "",
) -> tuple[dict[str, Any], list[str]]:
    """The submission of one agent's finished runs in `results` on `track`'s tasks and seeds,
    and the runs left out (unfinished, or on another task or seed)."""
    results = Path(results)
    if not re.fullmatch(NAME_PATTERN, name):
        raise SubmissionError(
            f"name {name!r} cannot be a file name; use 1 to 64 letters, digits, '.', '_' or '-', "
            "starting with a letter or digit"
        )
    if link and not is_link(link):
        raise SubmissionError(
            f"link {link!r} is not an http or https address; give the paper or the code, "
            "e.g. https://arxiv.org/abs/..."
        )
    label = choose_label(results, label)
    runs, left_out, agent = [], [], None
    for task, _, seed in run_folders(results, label):
        folder = RunFolder(results, task, label, seed)
        if task not in track.tasks:
            left_out.append(f"{task} seed {seed} (not a task of track {track.name})")
        elif not folder.is_finished():
            left_out.append(f"{task} seed {seed} (unfinished)")
        elif folder.read_json_config().get("overlap"):
            left_out.append(
                f"{task} seed {seed} (made with --overlap; the tracks collect serially)"
            )
        elif folder.read_json_config().get("compile"):
            left_out.append(
                f"{task} seed {seed} (made with --compile; a submission is replayed eager)"
            )
        elif seed not in track.seeds:
            left_out.append(f"{task} seed {seed} (not a seed of track {track.name})")
        else:
            runs.append(run_entry(folder))
            agent = agent or folder.read_json_config()["agent"]
    if not runs:
        raise SubmissionError(
            f"{results} holds no run of {label} that track {track.name} takes (its tasks "
            f"{', '.join(track.tasks)}, seeds {', '.join(map(str, track.seeds))}); left out: "
            f"{', '.join(left_out)}"
        )
    runs.sort(key=lambda r: (r["task"], r["seed"]))
    metadata = {"authors": list(authors), "link": link, "description": description}
    document = {
        "format": FORMAT,
        "track": track.name,
        "name": name,
        "agent": agent,
        "label": label,
        **{key: value for key, value in metadata.items() if value},  # missing ones: validate says
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "runs": runs,
    }
    return document, left_out


# -- reading a submission --------------------------------------------------------------------------
def read_submission(path: Path) -> Any:
    """The parsed file; strict JSON (NaN and Infinity are refused), at most MAX_BYTES."""
    return load_submission(path)[0]


def load_submission(path: Path) -> tuple[Any, str]:
    """The parsed file and the SHA-256 of the very bytes parsed (a verification vouches for
    those). Strict JSON, as records.loads_strict reads it."""
    path = Path(path)
    try:
        if path.exists() and not path.is_file():  # a folder, a device or a pipe: no JSON file
            raise SubmissionError(f"{path}: not a regular file; give a submission's .json file")
        with path.open("rb") as file:
            data = file.read(MAX_BYTES + 1)  # the size a stat gives can lie (/proc, links)
        if len(data) > MAX_BYTES:
            raise SubmissionError(
                f"{path}: over the {MAX_BYTES:,} bytes a submission may have; a submission "
                "holds one track's runs and their epoch records, nothing else"
            )
        document = loads_strict(data.decode())
        return document, hashlib.sha256(data).hexdigest()
    except RecursionError:
        raise SubmissionError(f"{path}: not a readable JSON file (nested too deeply)") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        if isinstance(error, SubmissionError):
            raise
        raise SubmissionError(f"{path}: not a readable JSON file ({error})") from None


def load_schema() -> dict:
    """The submission schema, shipped inside the package (it works from any install)."""
    text = resources.files("gcrl_bench.board").joinpath("submission.schema.json").read_text()
    return json.loads(text)


def is_link(text: str) -> bool:
    """An http(s) address with a host, as a browser would open it ('http://[::1' is none)."""
    if not re.fullmatch(LINK_PATTERN, text):
        return False
    try:
        return bool(urllib.parse.urlsplit(text).hostname)
    except ValueError:
        return False


def summary(document: dict) -> str:
    """One line about a valid submission."""
    runs = document["runs"]
    tasks = sorted({r["task"] for r in runs})
    plural = lambda n, noun: f"{n} {noun}" + ("" if n == 1 else "s")  # noqa: E731
    return (
        f"{document['name']} ({document['label']}), track {document['track']}: "
        f"{plural(len(runs), 'run')} on {plural(len(tasks), 'task')}"
    )
