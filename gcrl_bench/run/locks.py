"""One writer per run: an exclusive lock file in the run's folder, held for the whole run.

The lock is an OS lock (`filelock`), so the kernel releases it when its holder dies, however it
dies; a retried Ray task or a rerun after a kill takes it over without any clean-up.
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

LOCK = ".lock"
HOLDER = ".lock.holder"  # {"host", "pid"} of the holder, for the message of the one refused


class RunBusy(RuntimeError):
    """The run is being trained by another process; this one leaves it alone."""


def holder(folder: Path) -> dict | None:
    """Host and pid of the process holding (or that last held) the run's lock, if recorded."""
    try:
        return json.loads((folder / HOLDER).read_text())
    except (OSError, ValueError):
        return None


@contextmanager
def run_lock(folder: Path, run: str) -> Iterator[None]:
    """Holds the run folder's lock for the `with` block; RunBusy at once if another holds it."""
    folder.mkdir(parents=True, exist_ok=True)
    lock = FileLock(folder / LOCK, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise RunBusy(
            f"run {run} is being trained by another process ({_describe_holder(folder)}); skipped"
        ) from None
    try:
        side = folder / HOLDER
        temporary = side.with_name(f"{HOLDER}.{os.getpid()}")
        temporary.write_text(json.dumps({"host": socket.gethostname(), "pid": os.getpid()}))
        os.replace(temporary, side)  # a reader never sees half of it
        yield
    finally:
        (folder / HOLDER).unlink(missing_ok=True)
        lock.release()


def _describe_holder(folder: Path) -> str:
    # the holder writes its side file just after taking the lock: give it a moment
    for _ in range(10):
        found = holder(folder)
        if found is not None:
            return f"host {found.get('host')}, pid {found.get('pid')}"
        time.sleep(0.1)
    return "holder not recorded"
