"""One writer per run: a run held by another process is skipped with a message naming the holder,
and two commands on one results folder train each run exactly once."""

import os
import re
import socket
import subprocess
import sys

import pytest
import torch
from conftest import says

from gcrl_bench.cli.main import main
from gcrl_bench.run.locks import RunBusy, run_lock
from gcrl_bench.run.records import RunFolder

GRID = [
    "run",
    "--agent",
    "her",
    "--task",
    "GridEmpty25",
    "--seeds",
    "2",
    "--budget",
    "smoke",
    "--no-report",
    "--cpus-per-run",
    "1",
]


@pytest.fixture(autouse=True)
def _keep_torch_threads():  # --cpus-per-run sets them for the whole process
    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


def test_a_second_lock_on_a_run_is_refused_at_once_naming_the_holder(tmp_path):
    folder = tmp_path / "run"
    with run_lock(folder, "her on X, seed 1"):
        with pytest.raises(RunBusy) as busy:
            with run_lock(folder, "her on X, seed 1"):
                pytest.fail("two holders of one run")
    holder = (f"host {socket.gethostname()}", f"pid {os.getpid()}")
    says(str(busy.value), "her on X, seed 1", "another process", *holder, "skipped")
    with run_lock(folder, "her on X, seed 1"):  # released: the next one takes it
        pass


def test_a_command_skips_a_run_another_process_holds_and_trains_the_rest(tmp_path, capsys):
    out = tmp_path / "results"
    held = RunFolder(out, "GridEmpty25", "her", 111)
    with run_lock(held.path, "held by the test"):
        assert main([*GRID, "--out", str(out)]) == 0  # the suite goes on; nothing failed
    err = capsys.readouterr().err
    holder = (f"host {socket.gethostname()}", f"pid {os.getpid()}")
    says(err, "her on GridEmpty25, seed 111", "another process", *holder, "skipped")
    assert not held.config.exists()  # not a byte written in the held run
    assert RunFolder(out, "GridEmpty25", "her", 222).is_finished()


def test_two_commands_on_one_results_folder_train_each_run_exactly_once(tmp_path):
    out = tmp_path / "results"
    command = [sys.executable, "-m", "gcrl_bench.cli.main", *GRID, "--out", str(out)]
    first, second = (
        subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    )
    errors = {first.pid: first.communicate(timeout=120)[1]}
    errors[second.pid] = second.communicate(timeout=120)[1]
    assert first.returncode == second.returncode == 0, errors
    trained = {
        pid: set(re.findall(r"seed (\d+): success", err)) for pid, err in errors.items()
    }  # the display's line for a run that this command finished
    assert trained[first.pid].isdisjoint(trained[second.pid]), errors
    assert trained[first.pid] | trained[second.pid] == {"111", "222"}, errors
    for pid, err in errors.items():
        for holder in re.findall(r"another process \(host [^,]+, pid (\d+)\); skipped", err):
            assert int(holder) in errors and int(holder) != pid  # the other command, named
    for seed in (111, 222):
        epochs = RunFolder(out, "GridEmpty25", "her", seed).read_epochs()
        assert [e["epoch"] for e in epochs] == [1, 2]  # no epoch counted twice
