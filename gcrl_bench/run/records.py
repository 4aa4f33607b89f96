"""Run records on disk: one folder per run, every file written atomically (write, then rename).

RESULTS/gcrl-bench.json                      the results format this folder was written with
RESULTS/runs/<task>/<agent>/seed<seed>/
    config.json        the resolved run: agent config, budget, seed, versions, code commit
    epochs.json        one record per finished epoch
    progress.csv       the same records as a flat CSV log
    tensorboard/       the same as TensorBoard scalars, where tensorboard is installed
    checkpoint.npz     everything needed to resume after the last epoch, or continue a
                       finished run with more epochs: data only (gcrl_bench.run.checkpoints)
    final.json         written last: the run is complete
    error.txt          why the run's last attempt failed, if it did (gone once it is retried)
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import math
import os
import re
import secrets
import stat
import subprocess
import time
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path
from typing import Any

from gcrl_bench.run.budgets import Budget
from gcrl_bench.run.checkpoints import CheckpointError, decode, encode

MARKER = "gcrl-bench.json"  # a results folder's format marker
MAX_RECORD_BYTES = 8 * 2**20  # a paper run's epochs.json is about 50 kB; a bigger one is not ours
QUOTE_CHARS = 80  # the most of a record's value a message quotes
ROOT_ORPHAN_AGE_S = 600.0  # a temp file beside the marker older than this is an orphan
FORMAT = 1  # bump when the layout or a record's fields change incompatibly
PACKAGES = (
    "gcrl-bench",
    "numpy",
    "torch",
    "gymnasium",
    "gymnasium-robotics",
    "mujoco",
    "metaworld",
    "minigrid",
    "rliable",
)


class RecordError(RuntimeError):
    """A record that is corrupt, partial, or was written by an incompatible version."""


def versions() -> dict[str, str]:
    """The versions of the package and the dependencies that shape results."""
    found = {}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


SOURCE_PATHS = ("gcrl_bench", "baselines", "envs", "pyproject.toml")  # the code behind a run
CHECKOUT = Path(__file__).resolve().parents[2]  # the git checkout, for an editable install


def source_commit(checkout: Path = CHECKOUT) -> dict[str, Any] | None:
    """The git commit of this gcrl-bench's code: {"commit", "modified"} where it runs from a git
    checkout (modified: its source differs from the commit) or was pip-installed from a git
    URL (modified: None, unknown); None for a release, which its version names."""
    if (checkout / ".git").exists():
        git = ["git", "-C", str(checkout)]
        try:
            head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True)
            changes = subprocess.run(  # edited, staged or new files, ignored ones aside
                [*git, "status", "--porcelain", "--", *SOURCE_PATHS], capture_output=True, text=True
            )
        except OSError:  # no git on this machine
            return None
        if head.returncode == 0 and changes.returncode == 0:
            return {"commit": head.stdout.strip(), "modified": bool(changes.stdout.strip())}
        return None
    try:
        direct_url = json.loads(metadata.distribution("gcrl-bench").read_text("direct_url.json"))
    except (metadata.PackageNotFoundError, TypeError, ValueError):  # TypeError: no such file
        return None
    commit = (direct_url.get("vcs_info") or {}).get("commit_id")
    return {"commit": commit, "modified": None} if isinstance(commit, str) else None


@functools.cache
def loaded_code() -> dict[str, Any] | None:
    """`source_commit()` as it was when this process first asked, early in a command: the code a
    process runs is what it imported, though its checkout may move on while its runs train."""
    return source_commit()


def describe_cpu(cpu: dict[str, str]) -> str:
    """A run's recorded `cpu` in words: "AMD EPYC (AVX2 kernels)"."""
    return f"{cpu['model']} ({cpu['kernels']} kernels)"


def write_atomic(path: Path, data: bytes) -> None:
    """Writes a file so that readers see the old or the new content, never a part."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp, fd = _create_temp(path)
    except OSError as error:
        raise unwritable(path, error) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as error:
        tmp.unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise unwritable(path, error) from None
        raise


def unwritable(path: Path, error: OSError) -> OSError:
    """Why `path` cannot be written, in words: a folder in its place, a file where a folder
    above it should be, or the system's reason (rather than its errno and a temp file's name)."""
    if path.is_dir():
        why = "a folder is in its place; move the folder away or write elsewhere"
    elif (above := next((p for p in path.parents if p.exists()), None)) and not above.is_dir():
        why = f"{above} is a file, not a folder; move the file away or write elsewhere"
    else:
        why = f"{error.strerror or error}".lower()
    return OSError(f"cannot write {path}: {why}")


def _create_temp(path: Path) -> tuple[Path, int]:
    """A new file `.NAME.xxxxxxxx` beside `path`, open for writing."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}")
        try:
            # mode 0o666 as open() uses, so the umask gives the usual 0644 (mkstemp's is 0600)
            return tmp, os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue


def remove_orphans(folder: Path, names: tuple[str, ...], min_age_s: float = 0.0) -> None:
    """Deletes the temp files that a kill during write_atomic left beside these files, of those
    last written at least `min_age_s` ago."""
    pattern = re.compile("|".join(rf"\.{re.escape(name)}\.[a-z0-9_]{{8}}" for name in names))
    if not folder.is_dir():
        return
    for path in folder.iterdir():
        if pattern.fullmatch(path.name):
            try:
                if path.is_file() and time.time() - path.stat().st_mtime >= min_age_s:
                    path.unlink()
            except FileNotFoundError:  # its writer has just renamed it into place
                pass


MACHINE_FIELDS = ("wall_time",)  # the only field of an epoch record that depends on the machine


def differing_fields(
    a: dict, b: dict, ignored: tuple[str, ...] = (), at: str = ""
) -> list[tuple[str, Any, Any]]:
    """("budget.epochs", a's value, b's value) for every field, nested ones by their dotted
    path, where two records differ; keys in `ignored` are skipped at any depth."""
    found = []
    for key in sorted(set(a) | set(b)):
        if key in ignored:
            continue
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            found += differing_fields(x, y, ignored, f"{at}{key}.")
        elif x != y:
            found.append((f"{at}{key}", x, y))
    return found


def write_json(path: Path, value: Any) -> None:
    write_atomic(path, (json.dumps(value, indent=1, allow_nan=False) + "\n").encode())


RERUN = "delete the run's folder and rerun to recompute it"  # what mends a run's bad record


def loads_strict(text: str) -> Any:
    """JSON as gcrl-bench writes it, else a ValueError saying what is not: no NaN or Infinity, no
    number beyond a float's range (Python reads 1e400 as inf), no key twice in one object."""

    def refuse(constant: str) -> None:
        raise ValueError(f"{constant} is not JSON")

    def finite(number: str) -> float:
        if not math.isfinite(value := float(number)):
            raise ValueError(f"{number[:40]} is beyond a float's range")
        return value

    def unique_keys(pairs: list[tuple[str, Any]]) -> dict:
        keys = [key for key, _ in pairs]
        if twice := sorted({key for key in keys if keys.count(key) > 1}):
            raise ValueError(f"the key {twice[0]!r} is given twice in one object")
        return dict(pairs)

    return json.loads(
        text, parse_constant=refuse, parse_float=finite, object_pairs_hook=unique_keys
    )


def quoted(value: Any, limit: int = QUOTE_CHARS) -> str:
    """`repr(value)`, cut to `limit` characters with "...": a hand-edited record can hold a
    megabyte where a name goes, and a message should not print it whole."""
    return clipped(repr(value), limit)


def clipped(text: str, limit: int = 3 * QUOTE_CHARS) -> str:
    """`text` cut to `limit` characters with "...", for a message that quotes another's."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_bytes(path: Path, limit: int | None = None) -> bytes:
    """The bytes of a regular file of at most `limit` bytes (MAX_RECORD_BYTES), else an OSError
    saying why. A pipe or a device in a record's place is refused before it is read: reading it
    could wait for ever, or never end."""
    limit = MAX_RECORD_BYTES if limit is None else limit
    # O_NONBLOCK: opening a pipe that no one writes returns at once, so fstat can refuse it
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as file:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError("not a regular file: a pipe, a device or a folder is in its place")
        data = file.read(limit + 1)  # the size a stat gives can change while it is read
    if len(data) > limit:
        raise OSError(f"over the {limit:,} bytes a record of gcrl-bench may have")
    return data


def non_texts(value: Any, at: str = "") -> Iterator[tuple[str, str]]:
    """(its path, such as "runs[3].label", and the string) of each key or string in `value` that
    is no Unicode text: one holding a lone surrogate such as '\\udce9', which Python makes of a
    byte that is not UTF-8 (a Latin-1 terminal's é, a file name's), and UTF-8 cannot write."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            yield at or "(top level)", value
    elif isinstance(value, (dict, list)):
        for key, item in value.items() if isinstance(value, dict) else enumerate(value):
            path = f"{at}[{key}]" if isinstance(key, int) else f"{at}.{key}".lstrip(".")
            if isinstance(key, str):
                yield from non_texts(key, path)
            yield from non_texts(item, path)


def read_json(path: Path, required: tuple[str, ...] = (), advice: str = RERUN) -> Any:
    """A record gcrl-bench wrote: a regular file (`read_bytes`) of strict UTF-8, strict JSON
    (`loads_strict`) of text only (`non_texts`), holding at least the `required` keys, else a
    RecordError ending in `advice`."""
    try:
        value = loads_strict(read_bytes(path).decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:
        why = error.strerror if isinstance(error, OSError) and error.strerror else error
        raise RecordError(f"{path}: unreadable record ({clipped(str(why))}); {advice}") from None
    if found := next(non_texts(value), None):
        raise RecordError(
            f"{path}: {found[0]} holds {quoted(found[1])}, which is no text (a lone surrogate, "
            f"which UTF-8 cannot write); {advice}"
        )
    missing = [key for key in required if not isinstance(value, dict) or key not in value]
    if missing:
        raise RecordError(f"{path}: partial record, missing {', '.join(missing)}; {advice}")
    return value


def check_format(root: Path, advice: str) -> bool:
    """Whether `root` has a format marker; a marker of another format is a RecordError."""
    marker = root / MARKER
    if not marker.exists():
        return False
    restore = f'it marks a results folder: write {{"format": {FORMAT}}} into it again'
    found = read_json(marker, ("format",), restore)["format"]
    if found != FORMAT or isinstance(found, bool):
        raise RecordError(
            f"{root} holds results of format {found!r}, but this gcrl-bench handles format "
            f"{FORMAT}; {advice}"
        )
    return True


def open_results(root: Path) -> Path:
    """Creates or checks a results folder; refuses one written by an incompatible format."""
    if not check_format(root, "use another --out folder or the gcrl-bench version that wrote it"):
        write_json(root / MARKER, {"format": FORMAT, "written_by": versions()["gcrl-bench"]})
    # unlike a run's files, these have no lock: another command on this folder may be writing
    # one right now, so only a temp file untouched for minutes is an orphan
    remove_orphans(root, (MARKER, "report.md"), min_age_s=ROOT_ORPHAN_AGE_S)
    return root


_RUN_FILES = (
    "config.json",
    "epochs.json",
    "progress.csv",
    "checkpoint.npz",
    "final.json",
    "error.txt",
)


_SEED_DIR = re.compile(r"seed(-?\d+)")
# what a run's folder may hold: its files, their temp files, its lock (gcrl_bench.run.locks), an
# older run's pickled checkpoint, its TensorBoard log
_OWN_NAME = re.compile(
    "|".join(rf"\.?{re.escape(name)}(\.[a-z0-9_]{{8}})?" for name in _RUN_FILES)
    + r"|checkpoint\.pkl|tensorboard|\.lock(\.holder(\.\d+)?)?"
)


def run_folders(root: Path, label: str | None = None) -> list[tuple[str, str, int]]:
    """(task, agent label, seed) of every run folder under RESULTS/runs (of one label), sorted."""
    found = []
    for seed_dir in sorted((root / "runs").glob("*/*/seed*")):
        match = _SEED_DIR.fullmatch(seed_dir.name)
        if seed_dir.is_dir() and match and label in (None, seed_dir.parent.name):
            found.append((seed_dir.parent.parent.name, seed_dir.parent.name, int(match.group(1))))
    return found


# the fields of config.json a run is known by, and what each is
_CONFIG_KINDS = {
    "agent": (str, "a name"),
    "task": (str, "a name"),
    "seed": (int, "a whole number"),
    "budget": (dict, "a budget's fields"),
    "config": (dict, "the agent's settings"),
}


def stray_folders(root: Path) -> list[Path]:
    """What RESULTS/runs/TASK/AGENT/ holds besides run folders (seedN), which no command reads:
    a renamed run, or another tool's files."""
    return sorted(
        p for p in (root / "runs").glob("*/*/*") if not (p.is_dir() and _SEED_DIR.fullmatch(p.name))
    )


class RunFolder:
    """The files of one run."""

    def __init__(self, root: Path, task: str, agent_label: str, seed: int):
        self.root, self.task, self.label, self.seed = root, task, agent_label, seed
        self.path = root / "runs" / task / agent_label / f"seed{seed}"

    config = property(lambda self: self.path / "config.json")
    epochs = property(lambda self: self.path / "epochs.json")
    csv = property(lambda self: self.path / "progress.csv")
    checkpoint = property(lambda self: self.path / "checkpoint.npz")
    pickled_checkpoint = property(lambda self: self.path / "checkpoint.pkl")  # before 2026-12-24
    final = property(lambda self: self.path / "final.json")
    error = property(lambda self: self.path / "error.txt")

    def is_finished(self) -> bool:
        return self.final.exists()

    def has_records(self) -> bool:
        files = (self.epochs, self.checkpoint, self.pickled_checkpoint, self.final)
        return any(p.exists() for p in files)

    def remove_orphans(self) -> None:
        remove_orphans(self.path, _RUN_FILES)

    def check_own_folder(self) -> None:
        """A RecordError if a link puts the run's folder in a place that holds what no run
        writes: its files would go, and its orphans be deleted, among another's."""
        own = self.root.resolve() / "runs" / self.task / self.label / f"seed{self.seed}"
        if not self.path.is_dir() or self.path.resolve() == own:
            return
        foreign = sorted(p.name for p in self.path.iterdir() if not _OWN_NAME.fullmatch(p.name))
        if foreign:
            listed = ", ".join(quoted(name) for name in foreign[:3])
            raise RecordError(
                f"{self.path} leads through a link to {self.path.resolve()}, which holds {listed}"
                f"{', ...' if len(foreign) > 3 else ''}: no run's files; a run writes only into "
                "a folder of its own: point the link to an empty folder, or remove it"
            )

    def read_error(self) -> str | None:
        """The one line error.txt holds, if the run's last attempt failed."""
        try:
            return read_bytes(self.error).decode("utf-8").strip()
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as error:
            return f"{self.error}: unreadable ({error})"

    def read_json_config(self) -> dict:
        """config.json, checked against the folder it is in: a run moved or copied under another
        task, label or seed is corruption, not a second run."""
        config = read_json(self.config, tuple(_CONFIG_KINDS))
        for key, (kind, named) in _CONFIG_KINDS.items():
            if not isinstance(config[key], kind) or isinstance(config[key], bool):
                shown = quoted(config[key])
                raise RecordError(f"{self.config}: {key} is {shown}, not {named}; {RERUN}")
        try:
            Budget(**config["budget"])
        except (TypeError, ValueError) as error:
            raise RecordError(
                f"{self.config}: not a budget ({clipped(str(error))}); {RERUN}"
            ) from None
        label = config.get("label", self.label)  # the agent, n, then settings (RunSpec.label)
        agent = re.escape(config["agent"].replace(":", "."))
        if not (isinstance(label, str) and re.fullmatch(rf"{agent}(-n\d+)?(,.*)?", label)):
            raise RecordError(
                f"{self.config}: agent {quoted(config['agent'])} is no agent of the label "
                f"{quoted(label)}; {RERUN}"
            )
        folder = {"task": self.task, "label": self.label, "seed": self.seed}
        said = {key: config.get(key, value) for key, value in folder.items()}  # older: no label
        if wrong := [key for key in folder if said[key] != folder[key]]:
            shown = ", ".join(f"{key} {quoted(said[key])}" for key in wrong)
            raise RecordError(
                f"{self.config}: says {shown}, but the run's folder is {self.task}/{self.label}/"
                f"seed{self.seed}; it was moved or copied there, so {RERUN}"
            )
        return config

    def read_epochs(self) -> list[dict]:
        if not self.epochs.exists():
            return []
        record = read_json(self.epochs, ("epochs",))
        if record.get("format", FORMAT) != FORMAT:
            raise RecordError(
                f"{self.epochs}: records of format {quoted(record.get('format'))}, and this "
                f"gcrl-bench reads format {FORMAT}; use the gcrl-bench that wrote them, or {RERUN}"
            )
        epochs = record["epochs"]
        if not isinstance(epochs, list) or not all(isinstance(e, dict) for e in epochs):
            raise RecordError(f"{self.epochs}: epochs is not a list of records; {RERUN}")
        numbers = [e.get("epoch") for e in epochs]
        if numbers != list(range(1, len(epochs) + 1)) or any(isinstance(n, bool) for n in numbers):
            raise RecordError(
                f"{self.epochs}: epochs numbered {quoted(numbers)}, not 1, 2, 3, ...; {RERUN}"
            )
        return epochs

    def read_final(self) -> dict:
        """final.json, checked against epochs.json: a hand edit of either is corruption."""
        final = read_json(
            self.final, ("success_rate", "epochs", "env_steps", "updates", "success_curve")
        )
        if not self.epochs.exists():
            raise RecordError(f"{self.final}: its epochs.json is missing; {RERUN}")
        epochs = self.read_epochs()
        if final["epochs"] != len(epochs) or not epochs:
            raise RecordError(
                f"{self.final}: epochs says {quoted(final['epochs'])}, epochs.json holds "
                f"{len(epochs)}; "
                f"{RERUN}"
            )
        last = epochs[-1]
        expected = {
            "success_rate": last.get("success_rate"),
            "env_steps": last.get("env_steps"),
            "updates": last.get("updates"),
            "success_curve": [e.get("success_rate") for e in epochs],
            "bias": last.get("bias"),
        }
        for key, value in expected.items():
            if final.get(key) != value:
                raise RecordError(
                    f"{self.final}: {key} is {quoted(final.get(key))}, but epochs.json gives "
                    f"{quoted(value)}; one of the two was changed; {RERUN}"
                )
        check_numbers(self, final, epochs)
        return final

    def write_epochs(self, records: list[dict]) -> None:
        write_json(self.epochs, {"format": FORMAT, "epochs": records})
        write_atomic(self.csv, _as_csv(records).encode())

    def save_checkpoint(self, state: dict, run: dict) -> None:
        """Writes the trainer's state and the records so far, naming the `run` they belong to
        (`run_identity`)."""
        write_atomic(self.checkpoint, encode({"run": run, **state}))

    def load_checkpoint(self, run: dict | None = None) -> dict | None:
        """The checkpoint's {"trainer", "records"}, if there is one; a RecordError if it is
        unreadable or, where `run` is given, belongs to another run."""
        restart = "delete it to restart the run from its first epoch"
        if self.checkpoint.exists() and not self.checkpoint.is_file():  # np.load would wait
            raise RecordError(
                f"{self.checkpoint}: not a regular file: a pipe, a device or a folder is in its "
                f"place; {restart}"
            )
        if not self.checkpoint.exists():
            if self.pickled_checkpoint.exists():
                raise RecordError(
                    f"{self.pickled_checkpoint}: a checkpoint of an older gcrl-bench, a pickle, "
                    f"which this one never loads (loading a pickle can run any code); {restart}, "
                    "or resume it with the gcrl-bench that wrote it"
                )
            return None
        try:
            state = decode(self.checkpoint)
        except CheckpointError as error:
            raise RecordError(
                f"{self.checkpoint}: unreadable checkpoint ({error}); {restart}"
            ) from None
        if not isinstance(state, dict) or {"run", "trainer", "records"} - state.keys():
            raise RecordError(f"{self.checkpoint}: partial checkpoint; {restart}")
        if run is not None and state["run"] != run:
            theirs = state["run"] if isinstance(state["run"], dict) else {}
            raise RecordError(
                f"{self.checkpoint}: the checkpoint of another run ({_whose(theirs)}), not of "
                f"{_whose(run)}; it was copied there, so {restart}"
            )
        return state


def check_numbers(folder: RunFolder, final: dict, epochs: list[dict]) -> None:
    """The fields that the report, the board and a rerun's skip read are numbers (a success rate
    in [0, 1]), else a RecordError: `run` and `report` call a run bad alike."""

    def number(value) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool)

    rate = final.get("success_rate")
    if not number(rate) or not 0.0 <= rate <= 1.0:
        raise RecordError(
            f"{folder.final}: success_rate {quoted(rate)} is not a rate in [0, 1]; {RERUN}"
        )
    for key in ("env_steps", "wall_time"):
        if not number(final.get(key)):
            raise RecordError(
                f"{folder.final}: {key} {quoted(final.get(key))} is not a number; {RERUN}"
            )
    if not _are_numbers(final.get("bias")):
        raise RecordError(
            f"{folder.final}: bias {quoted(final.get('bias'))} is not a dict of numbers; {RERUN}"
        )
    for record in epochs:
        epoch = quoted(record.get("epoch"))
        if not all(number(record.get(key)) for key in ("success_rate", "env_steps")):
            raise RecordError(
                f"{folder.epochs}: epoch record {quoted(record)} lacks its numbers; {RERUN}"
            )
        if not 0.0 <= record["success_rate"] <= 1.0:
            raise RecordError(
                f"{folder.epochs}: epoch {epoch} has success_rate "
                f"{quoted(record['success_rate'])}, not a rate in [0, 1]; {RERUN}"
            )
        wall_time = record.get("wall_time")
        if not (number(wall_time) and wall_time > 0):
            raise RecordError(
                f"{folder.epochs}: epoch {epoch} has wall_time {quoted(wall_time)}, not a time "
                f"in seconds; {RERUN}"
            )
        for key in ("bias", "train"):
            if not _are_numbers(record.get(key)):
                raise RecordError(
                    f"{folder.epochs}: epoch {epoch} has {key} {quoted(record.get(key))}, not a "
                    f"dict of numbers; {RERUN}"
                )


def _are_numbers(values) -> bool:
    """None, or {name: number or None}: a bias summary (None where no episode of that kind
    ran) or the mean losses of an epoch's updates."""
    return values is None or (
        isinstance(values, dict)
        and all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
            for v in values.values()
        )
    )


def run_identity(resolved: dict) -> dict:
    """What a checkpoint names of its run: task, label, seed and a digest of the resolved run
    (`specs.resolved_config`) less the budget's epochs, which a continuation raises."""
    budget = {k: v for k, v in resolved["budget"].items() if k != "epochs"}
    text = json.dumps({**resolved, "budget": budget}, sort_keys=True)
    return {
        "task": resolved["task"],
        "label": resolved["label"],
        "seed": resolved["seed"],
        "config_digest": hashlib.sha256(text.encode()).hexdigest(),
    }


def _whose(run: dict) -> str:
    digest = str(run.get("config_digest", "?"))[:12]
    label, task, seed = (quoted(run.get(key)) for key in ("label", "task", "seed"))
    return f"{label} on {task}, seed {seed}, config {digest}"


def flatten(record: dict, prefix: str = "") -> dict:
    """A nested record by dotted paths: {"bias": {"isb": 1.0}} gives {"bias.isb": 1.0}."""
    flat = {}
    for key, value in record.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _as_csv(records: list[dict]) -> str:
    rows = [flatten(record) for record in records]
    columns = list(dict.fromkeys(key for row in rows for key in row))
    out = io.StringIO()
    writer = csv.DictWriter(out, columns)
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()
