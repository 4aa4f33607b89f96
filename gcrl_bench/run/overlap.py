"""Collection in a process of its own, so a run collects the next cycle while it trains (--overlap).

The collector holds a copy of the agent and its own env copies, but no state that a checkpoint
would miss: every request brings the actor (`Agent.behaviour_state`), the random generators of
the trainer's env copies and of exploration, and the reply returns the rollout with those
generators advanced. The trainer keeps them, so a run with --overlap resumes exactly as it would
have gone on, and is deterministic per seed like a serial one.
"""

from __future__ import annotations

import multiprocessing as mp
from typing import Any

import numpy as np

from gcrl_bench.baselines.agent import Agent
from gcrl_bench.envs import make
from gcrl_bench.run.collect import Rollout, collect


def generator_from(state: dict[str, Any]) -> np.random.Generator:
    rng = np.random.default_rng()
    rng.bit_generator.state = state
    return rng


class Collector:
    """Collects exploring episodes from a copy of `agent`, one request at a time, in a spawned
    process with one torch thread (the batched policy calls are small)."""

    def __init__(self, agent: Agent, env_copies: int):
        if agent.behaviour_state() is None:
            raise ValueError(
                f"{type(agent).__name__} cannot collect through a copy of itself (it defines no "
                "behaviour_state), so it cannot run with --overlap"
            )
        context = mp.get_context("spawn")  # torch is not fork-safe once its threads started
        self._connection, child = context.Pipe()
        args = (child, type(agent), agent.spec, agent.config, agent.seed, env_copies)
        self._process = context.Process(target=_serve, args=args, daemon=True)
        self._process.start()
        child.close()
        self.pending = False  # a request is out

    def submit(self, agent: Agent, env_rngs: list[dict], explore_rng: dict) -> None:
        """Starts collecting one episode per env copy with the agent's actor as it is now."""
        assert not self.pending, "one request at a time"
        try:
            self._connection.send((agent.behaviour_state(), env_rngs, explore_rng))
        except ConnectionError:  # BrokenPipeError among them
            raise self._stopped() from None
        self.pending = True

    def result(self) -> tuple[Rollout, list[dict], dict]:
        """The rollout of the last request and the generators' states after it."""
        assert self.pending, "nothing was submitted"
        self.pending = False
        try:
            reply = self._connection.recv()
        except (EOFError, ConnectionError):
            raise self._stopped() from None
        if isinstance(reply, BaseException):
            raise RuntimeError(f"the --overlap collector failed: {reply!r}") from reply
        return reply

    def _stopped(self) -> RuntimeError:
        self._process.join(timeout=10)  # for its exit code
        return RuntimeError(
            f"the --overlap collector process stopped (exit code {self._process.exitcode})"
        )

    def close(self) -> None:
        if self._process.is_alive():
            self._connection.send(None)
            self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.kill()
        self._connection.close()


def _serve(connection, agent_type: type[Agent], spec, config, seed: int, env_copies: int) -> None:
    from gcrl_bench.baselines.threads import set_torch_threads  # imports torch

    set_torch_threads(1)
    agent = agent_type(spec, config, seed)
    envs = [make(spec) for _ in range(env_copies)]
    while (request := connection.recv()) is not None:
        try:
            behaviour, env_rngs, explore_rng = request
            rng = generator_from(explore_rng)
            agent.load_behaviour_state(behaviour, rng)
            for env, state in zip(envs, env_rngs, strict=True):
                env.unwrapped.np_random.bit_generator.state = state
            rollout = collect(envs, agent, "explore")
            states = [env.unwrapped.np_random.bit_generator.state for env in envs]
            connection.send((rollout, states, rng.bit_generator.state))
        except Exception as error:  # the trainer raises it; the next request may still work
            connection.send(error)
    connection.close()
