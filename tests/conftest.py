"""Fixtures shared by the test modules."""

import pytest

from gcrl_bench.run.runner import run_one


@pytest.fixture
def stop_run_after():
    """`stop(spec, root, epoch)`: runs `spec` until its `epoch` is recorded, then interrupts it
    as Ctrl-C would, leaving its records and checkpoint on disk."""

    def stop(spec, root, epoch: int) -> None:
        def interrupt(event):
            if event["kind"] == "epoch" and event["record"]["epoch"] == epoch:
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            run_one(spec, root, interrupt)

    return stop


def says(text: str, *parts: str) -> None:
    """`text`, an error or a note, conveys each of `parts`: what it names (the field, option or
    task), the bad value, the valid range or the fix, in whatever sentence carries them."""
    missing = [part for part in parts if part not in text]
    assert not missing, f"{text!r} does not say {missing}"
