"""Where runs execute: local processes (concurrent.futures) or Ray tasks, behind one interface.

An executor starts one job per run and hands back a `concurrent.futures.Future` for its final
record; the runs' events (start, epoch, done) come back to the driver through `events`.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
import tempfile
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from gcrl_bench.run.records import RecordError, loaded_code
from gcrl_bench.run.runner import Event, run_one
from gcrl_bench.run.specs import RunSpec

RAY_RETRIES = 2  # a run whose worker or node is lost starts again this often, from its checkpoint
INSTALL_RAY = 'pip install -e ".[bench,ray]"'


class Executor(ABC):
    """Runs specs elsewhere, one job per run."""

    @abstractmethod
    def submit(self, spec: RunSpec) -> Future: ...

    @abstractmethod
    def events(self) -> list[Event]:
        """The events the runs reported since the last call; never blocks."""

    @abstractmethod
    def close(self, cancel: bool) -> None:
        """Releases the workers; `cancel` stops the runs still going (their epochs stay on disk)."""


class WorkerPool:
    """`jobs` spawned processes that leave Ctrl-C to the driver and end with it, `threads` torch
    threads each (None: as torch starts). Their jobs send events with `post`, which `events`
    hands to the driver; leaving a `with` block on an exception (Ctrl-C) ends the jobs still
    running rather than waiting for them."""

    def __init__(self, jobs: int, threads: int | None = None):
        context = mp.get_context("spawn")  # torch is not fork-safe once its threads started
        # A SimpleQueue writes each event before the worker's result goes back: the driver never
        # sees a job finish before its last event.
        self._queue = context.SimpleQueue()
        self._pool = ProcessPoolExecutor(
            jobs, context, initializer=_start_worker, initargs=(self._queue, threads)
        )

    def submit(self, job: Callable, *args: Any) -> Future:
        return self._pool.submit(job, *args)

    def events(self) -> list:
        """The events the jobs posted since the last call; never blocks."""
        found = []
        while not self._queue.empty():
            found.append(self._queue.get())
        return found

    def close(self, cancel: bool) -> None:
        if cancel:  # the pool's own shutdown waits for running jobs: end their processes first
            if hasattr(self._pool, "terminate_workers"):  # Python 3.14
                self._pool.terminate_workers()
            else:
                for process in list(getattr(self._pool, "_processes", {}).values()):
                    process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=cancel)
        self._queue.close()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, kind: type | None, *_: object) -> None:
        self.close(cancel=kind is not None)


class LocalExecutor(Executor):
    """`jobs` spawned processes on this machine, `threads` torch threads each."""

    def __init__(self, root: Path, jobs: int, threads: int):
        self._workers = WorkerPool(jobs, threads)
        self._root = root

    def submit(self, spec: RunSpec) -> Future:
        return self._workers.submit(_run_local, spec, self._root)

    def events(self) -> list[Event]:
        return self._workers.events()

    def close(self, cancel: bool) -> None:
        self._workers.close(cancel)


_worker_queue = None  # a pool worker's channel to the driver, set when the worker starts


def post(event: Any) -> None:
    """Sends an event from a pool worker's job to the driver (WorkerPool.events)."""
    _worker_queue.put(event)


def _start_worker(queue, threads: int | None) -> None:
    """A pool worker: leaves Ctrl-C to the driver, and ends with it."""
    global _worker_queue

    # Ctrl-C reaches the whole process group; the driver ends the workers, and a worker's own
    # KeyboardInterrupt would only print a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _exit_with_parent()
    _worker_queue = queue
    if threads is not None:
        from gcrl_bench.baselines.threads import set_torch_threads  # imports torch

        set_torch_threads(threads)
    loaded_code()  # pinned as the worker imports the code (inherited where it forks)


def _run_local(spec: RunSpec, root: Path) -> dict:
    return run_one(spec, root, post)


def _exit_with_parent() -> None:
    """Ends this worker within a second of the driver's death (a SIGKILL): a worker left behind
    would go on training, and writing, a run that a rerun would then find locked."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)  # as abrupt as the kill that ended the parent: the last epoch on disk stands

    threading.Thread(target=watch, daemon=True).start()


class RayExecutor(Executor):
    """One Ray task per run, `threads` torch threads each, retried if its worker dies. A task
    asks for a CPU per thread, and one more with `overlap` for the run's collector process.

    Without an address it starts a Ray instance on this machine with `local_cpus` CPUs.
    """

    def __init__(
        self, root: Path, address: str | None, threads: int, local_cpus: int, overlap: bool = False
    ):
        require_ray()
        import ray  # optional: the ray extra

        self._ray = ray
        handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        if address:
            check_reachable(address)
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        else:
            ray.init(
                num_cpus=local_cpus,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
            )
        for number, handler in handlers.items():  # Ray's own would end the driver uncleanly
            signal.signal(number, handler)
        self._mailbox = ray.remote(_Mailbox).options(num_cpus=0).remote()
        cpus = threads + overlap
        self._task = ray.remote(_run_ray).options(num_cpus=cpus, max_retries=RAY_RETRIES)
        self._root, self._threads = root, threads
        self._refs: list = []

    def submit(self, spec: RunSpec) -> Future:
        ref = self._task.remote(spec, self._root, self._threads, self._mailbox)
        self._refs.append(ref)
        return ref.future()

    def events(self) -> list[Event]:
        return self._ray.get(self._mailbox.take.remote())

    def close(self, cancel: bool) -> None:
        if cancel:  # a forced cancel ends the worker processes; the lock goes with them
            for ref in self._refs:
                try:
                    self._ray.cancel(ref, force=True)
                except Exception:  # finished already: nothing to stop
                    pass
        self._ray.shutdown()


def check_reachable(address: str, timeout_s: float = 10.0) -> None:
    """Fail fast where no cluster listens at host:port: Ray itself retries such an address for
    minutes. 'auto' is Ray's own lookup, which fails fast by itself."""
    if address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    host = host.strip("[]")  # an IPv6 head: [::1]:6379
    if not host or not port.isdigit():
        raise ValueError(f"--address {address!r}: give the cluster's head as host:port, or 'auto'")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise ConnectionError(
            f"--address {address}: no Ray cluster answers there ({error}); start one with "
            "`ray start --head` and give the address it prints, or leave --address out to run "
            "Ray on this machine"
        ) from None


def require_ray() -> None:
    try:
        import ray  # noqa: F401
    except ImportError:
        raise ValueError(f"--backend ray needs Ray, not installed here: {INSTALL_RAY}") from None


class _Mailbox:
    """The runs' events for the driver, a Ray actor. Synchronous, so it keeps each run's events in
    the order the run sent them; a run sends without waiting, because a task blocked in ray.get
    lends its CPU to the next task, and waiting on every event ran more runs than CPUs."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def put(self, event: Event) -> None:
        self.events.append(event)

    def take(self) -> list[Event]:
        events, self.events = self.events, []
        return events


def _run_ray(spec: RunSpec, root: Path, threads: int, mailbox) -> dict:
    import ray  # optional: the ray extra

    check_results_writable(root)
    from gcrl_bench.baselines.threads import set_torch_threads  # imports torch

    set_torch_threads(threads)
    loaded_code()  # a worker serves the whole command: the code as it first imported it
    sent = []

    def send(event: Event) -> None:
        sent[:] = [mailbox.put.remote(event)]

    try:
        return run_one(spec, root, send)
    finally:
        ray.get(sent)  # the last event is in, so all are (one caller's calls run in order)


class ResultsUnreachable(RecordError):
    """A worker cannot reach or write the results folder: no run can go on there."""


def check_results_writable(root: Path) -> None:
    """On a cluster the results folder must be one shared path that every node can write."""
    host = socket.gethostname()
    if not (root / "gcrl-bench.json").exists():
        raise ResultsUnreachable(
            f"results folder {root} does not exist on host {host}; on a cluster --out must be "
            "a shared path every node mounts at the same place (NFS, a mounted bucket)"
        )
    try:
        with tempfile.TemporaryFile(dir=root):
            pass
    except OSError as error:
        raise ResultsUnreachable(
            f"results folder {root} is not writable on host {host} ({error.strerror}); on a "
            "cluster --out must be a shared path every node can write"
        ) from None
