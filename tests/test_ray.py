"""The Ray backend: the same records as local processes, a lost worker's run retried from its
checkpoint, a results folder a worker cannot write refused, a clear message without Ray."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from concurrent.futures import Future
from pathlib import Path

import pytest
import torch

from gcrl_bench.cli.main import main
from gcrl_bench.run import executors
from gcrl_bench.run.checkpoints import decode
from gcrl_bench.run.locks import holder
from gcrl_bench.run.records import RunFolder, open_results
from gcrl_bench.run.runner import run_one
from gcrl_bench.run.schedule import _outcome
from gcrl_bench.run.specs import RunSpec

try:
    import ray  # noqa: F401

    RAY = True
except ImportError:
    RAY = False
needs_ray = pytest.mark.skipif(not RAY, reason="ray is not installed (the 'ray' extra)")

SMOKE = ["run", "--budget", "smoke", "--no-report", "--cpus-per-run", "1"]
# waits end as soon as what they wait for happens; Ray runs its workers at niceness 15, so
# beside other work on a 2-core machine a run's first epoch took over two minutes
PATIENCE_S = 600


@pytest.fixture(autouse=True)
def _keep_torch_threads():  # --cpus-per-run sets them for the whole process
    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


def _without_wall_time(value):
    if isinstance(value, dict):
        return {k: _without_wall_time(v) for k, v in value.items() if k != "wall_time"}
    if isinstance(value, list):
        return [_without_wall_time(v) for v in value]
    return value


def _as_comparable(value: object) -> object:
    """A checkpoint's state with its arrays and tensors as lists, so that == compares them."""
    if isinstance(value, dict):
        return {key: _as_comparable(v) for key, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_comparable(v) for v in value]
    return value.tolist() if hasattr(value, "tolist") else value


def _records(root: Path) -> dict[str, object]:
    """Every file of every run, wall times aside (TensorBoard's event files: how many)."""
    found: dict[str, object] = {}
    for path in sorted((root / "runs").rglob("*")):
        name = str(path.relative_to(root))
        if path.is_dir():
            continue
        if path.parent.name == "tensorboard":  # named by time, host and pid: count them
            name = str(path.parent.relative_to(root))
            found[name] = found.get(name, 0) + 1
        elif path.suffix == ".json":
            found[name] = _without_wall_time(json.loads(path.read_text()))
        elif path.suffix == ".csv":
            rows = [line.split(",") for line in path.read_text().splitlines()]
            wall = rows[0].index("wall_time")
            found[name] = [row[:wall] + row[wall + 1 :] for row in rows]
        elif path.suffix == ".npz":  # a checkpoint: its state as it loads, less its wall times
            found[name] = _without_wall_time(_as_comparable(decode(path)))
        else:
            found[name] = path.read_bytes()
    return found


@needs_ray
def test_a_smoke_suite_on_ray_writes_the_records_local_processes_write(tmp_path):
    suite = [
        *SMOKE,
        "--agent",
        "her,mher",
        "--task",
        "FetchReach,GridEmpty25",
        "--seeds",
        "2",
        "--jobs",
        "2",
        "--set",
        "epochs=1",
    ]
    assert main([*suite, "--out", str(tmp_path / "local")]) == 0
    assert main([*suite, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    local, on_ray = _records(tmp_path / "local"), _records(tmp_path / "ray")
    assert len([name for name in local if name.endswith("final.json")]) == 8
    assert on_ray == local


@needs_ray
def test_a_run_whose_ray_worker_is_killed_is_retried_and_resumes_at_its_checkpoint(tmp_path):
    out = tmp_path / "results"
    command = [
        sys.executable,
        "-m",
        "gcrl_bench.cli.main",
        *SMOKE,
        "--agent",
        "her",
        "--task",
        "GridEmpty25",
        "--seed",
        "7",
        "--set",
        "epochs=4",
        "--backend",
        "ray",
        "--out",
        str(out),
    ]
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    folder = RunFolder(out, "GridEmpty25", "her", 7)
    killed = None
    deadline = time.monotonic() + PATIENCE_S
    while killed is None and time.monotonic() < deadline and driver.poll() is None:
        epochs = folder.read_epochs() if folder.epochs.exists() else []
        worker = holder(folder.path)
        if 1 <= len(epochs) < 4 and worker is not None:
            os.kill(worker["pid"], signal.SIGKILL)  # the Ray worker process training the run
            killed = (worker["pid"], epochs)
        time.sleep(0.05)
    _, stderr = driver.communicate(timeout=PATIENCE_S)
    assert killed is not None, f"the run was not caught mid-way: {stderr}"
    assert killed[0] != driver.pid
    assert driver.returncode == 0, stderr
    after = folder.read_epochs()
    assert after[: len(killed[1])] == killed[1]  # the finished epochs stand, none redone

    torch.set_num_threads(1)  # as the Ray task ran it
    spec = RunSpec(
        agent="her", task="GridEmpty25", seed=7, budget="smoke", settings=(("epochs", "4"),)
    )
    straight = run_one(spec, tmp_path / "straight")
    assert _without_wall_time(after) == _without_wall_time(
        RunFolder(tmp_path / "straight", "GridEmpty25", "her", 7).read_epochs()
    )
    assert _without_wall_time(folder.read_final()) == _without_wall_time(straight)


def test_a_results_folder_a_worker_cannot_reach_or_write_is_refused(tmp_path, monkeypatch):
    with pytest.raises(executors.ResultsUnreachable, match="does not exist on host .*shared"):
        executors.check_results_writable(tmp_path / "elsewhere")
    root = open_results(tmp_path / "results")
    executors.check_results_writable(root)

    def read_only(**_):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(executors.tempfile, "TemporaryFile", read_only)
    with pytest.raises(
        executors.ResultsUnreachable, match="not writable on host .*Permission"
    ) as e:
        executors.check_results_writable(root)

    failed = Future()  # the driver stops the command at the first such run
    failed.set_exception(e.value)
    with pytest.raises(executors.ResultsUnreachable, match="not writable"):
        _outcome(RunSpec(agent="her", task="FetchReach", seed=1), failed, lambda event: None)


def test_the_ray_backend_without_ray_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if not installed
    out = tmp_path / "results"
    assert main([*SMOKE, "--task", "FetchReach", "--backend", "ray", "--out", str(out)]) == 2
    assert 'pip install -e ".[bench,ray]"' in capsys.readouterr().err
    assert not out.exists()


@needs_ray
def test_an_address_where_no_cluster_listens_fails_in_seconds_and_says_so(tmp_path, capsys):
    with socket.socket() as probe:  # a port that was free a moment ago: nothing listens there
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    out = tmp_path / "results"
    for address, message in [
        (f"127.0.0.1:{port}", f"--address 127.0.0.1:{port}: no Ray cluster answers there"),
        ("headnode", "give the cluster's head as host:port, or 'auto'"),
    ]:
        start = time.monotonic()
        argv = [*SMOKE, "--task", "FetchReach", "--backend", "ray", "--address", address]
        assert main([*argv, "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
        assert time.monotonic() - start < 30  # Ray on its own retried such an address for minutes
    assert not out.exists()


@needs_ray
def test_sigterm_to_a_ray_driver_cancels_its_tasks_and_leaves_the_run_resumable(tmp_path):
    # ray.init installs SIGTERM and SIGINT handlers of its own; the command's must win
    out = tmp_path / "results"
    command = [
        sys.executable,
        "-m",
        "gcrl_bench.cli.main",
        *SMOKE,
        "--agent",
        "her",
        "--task",
        "GridEmpty25",
        "--seed",
        "7",
        "--set",
        "epochs=50",
        "--backend",
        "ray",
        "--out",
        str(out),
    ]
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    folder = RunFolder(out, "GridEmpty25", "her", 7)
    deadline = time.monotonic() + PATIENCE_S
    while time.monotonic() < deadline and not folder.epochs.exists():
        time.sleep(0.05)
    worker = holder(folder.path)
    assert worker is not None, f"no epoch within {PATIENCE_S} s"
    driver.send_signal(signal.SIGTERM)
    _, stderr = driver.communicate(timeout=30)
    assert driver.returncode == 130, stderr
    assert "interrupted; rerun the same command to resume" in stderr
    assert not _alive(worker["pid"])  # the cancelled task's worker is gone
    assert folder.load_checkpoint()["records"][:1] == folder.read_epochs()[:1]


def _alive(pid: int) -> bool:
    """Whether the process runs (a zombie, dead and not yet reaped, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except (FileNotFoundError, IndexError):
        return False
