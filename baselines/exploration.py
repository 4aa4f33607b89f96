"""The behaviour policy every built-in agent collects with, and its density mu(a | s) (Table 1)."""

from __future__ import annotations

import numpy as np
import torch

from gcrl_bench.baselines.agent import ActMode
from gcrl_bench.baselines.networks import Actor
from gcrl_bench.envs import TaskSpec


class Exploration:
    """Turns a deterministic actor into behaviour actions and their log-density log mu(a | s).

    - "random": a uniform action (a uniform one-hot on discrete tasks), log mu = log uniform;
    - "greedy": the actor's action (the argmax of its logits on discrete tasks), log mu = 0;
    - "explore": with probability `random_eps` a uniform action, otherwise the actor's action plus
      Gaussian noise of std `noise_eps`, clipped to the bounds [-1, 1] (continuous), or a draw from
      softmax(logits) (discrete); mu = random_eps * uniform + (1 - random_eps) * (Gaussian or
      softmax). Clipping at the bounds is not modelled in mu.

    Draws come from `rng`, the agent's generator, so checkpoints of it cover exploration too.
    """

    def __init__(
        self,
        spec: TaskSpec,
        random_eps: float,
        noise_eps: float,
        rng: np.random.Generator,
    ):
        self.spec, self.rng = spec, rng
        self.random_eps, self.noise_eps = random_eps, noise_eps

    def act(self, actor: Actor, x: torch.Tensor, mode: ActMode) -> tuple[np.ndarray, np.ndarray]:
        """Actions for the normalized inputs x [E, in_size]: ([E, action_dim], [E] log mu)."""
        count, d = x.shape[0], self.spec.action_dim
        if mode == "random":
            return self._random_actions(count), np.full(count, self._log_uniform, np.float32)
        with torch.no_grad():
            if self.spec.discrete:
                logits = actor.logits(x)  # [E, d]
                if mode == "greedy":
                    one_hot = np.eye(d, dtype=np.float32)[logits.argmax(-1).numpy()]
                    return one_hot, np.zeros(count, np.float32)
                probs = torch.softmax(logits, -1).numpy().astype(np.float64)
            else:
                pi = actor(x).numpy()  # [E, d]
                if mode == "greedy":
                    return pi, np.zeros(count, np.float32)
        eps = self.random_eps
        random = self.rng.random(count) < eps  # [E]
        if self.spec.discrete:
            # the main actor's Gumbel-softmax sample is a draw from softmax(logits)
            choice = (probs.cumsum(-1) > self.rng.random((count, 1))).argmax(-1)
            choice = np.where(random, self.rng.integers(d, size=count), choice)
            actions = np.eye(d, dtype=np.float32)[choice]
            mu = eps / d + (1 - eps) * probs[np.arange(count), choice]
            return actions, np.log(mu).astype(np.float32)
        sigma = self.noise_eps
        noisy = np.clip(pi + sigma * self.rng.standard_normal(pi.shape), -1.0, 1.0)
        actions = np.where(random[:, None], self._random_actions(count), noisy).astype(np.float32)
        log_gauss = (
            -0.5 * np.square((actions - pi) / sigma) - np.log(sigma * np.sqrt(2 * np.pi))
        ).sum(-1)
        log_mu = np.logaddexp(np.log(eps) + self._log_uniform, np.log1p(-eps) + log_gauss)
        return actions, log_mu.astype(np.float32)

    @property
    def _log_uniform(self) -> float:
        d = self.spec.action_dim
        return -np.log(d) if self.spec.discrete else -d * np.log(2.0)

    def _random_actions(self, count: int) -> np.ndarray:
        d = self.spec.action_dim
        if self.spec.discrete:
            return np.eye(d, dtype=np.float32)[self.rng.integers(d, size=count)]
        return self.rng.uniform(-1.0, 1.0, (count, d)).astype(np.float32)
