"""WGCSL: weighted goal-conditioned supervised learning (Eq. A8), without TD3.

The policy regresses onto the replayed actions of fully relabelled transitions (goal g = ag_{t'},
t' > t), each weighted by

    w = gamma^(t'-t) * clip(exp(A), 0, K) * (1 if A >= A^ else eps_min)        (Eq. A8)
        DRW            GEAW                 BAW

Continuous actions: weighted squared error of the deterministic actor pi(s, g) to a_t (the WGCSL
code's deterministic variant). Discrete actions: weighted cross-entropy of the softmax policy.

The advantage follows the WGCSL code: A = (r + 1) + gamma V(s_{t+1}, g) - V(s_t, g), with
V(s, g) = Q(s, pi(s, g), g) from the current actor and a single critic Q learned by TD on the
0/1-shifted rewards r + 1 with target networks (no clipped double Q, no delayed updates). As in
that code the critic's goals are relabelled with the usual p = 0.8 while the policy's are all
relabelled; here they come from two draws of the sampler. A^ is a percentile of the last 50,000
advantages, the percentile rising with every batch up to 80 (the code's baw_delta and baw_max):
by 0.01 on FetchPush, FetchPickAndPlace, FetchSlide and the Hand tasks, by 0.15 on FetchReach,
Sawyer and the grid, the WGCSL code's steps for those task families.

DRW uses t' - t, the gamma^(i-t) of Eq. A8; the WGCSL code's offset is one step less, a constant
factor gamma on every weight (docs/fidelity.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from gcrl_bench.baselines.agent import LearnerConfig
from gcrl_bench.baselines.learner import ReplayLearner
from gcrl_bench.baselines.networks import mlp
from gcrl_bench.baselines.ranges import check_range
from gcrl_bench.baselines.sampler import Batch
from gcrl_bench.baselines.targets import ValueFn  # here V(s, g) = Q(s, pi(s, g), g)
from gcrl_bench.envs import TaskSpec


# -- the weights of Eq. A8 ----------------------------------------------------------------------
def discounted_relabelling_weight(goal_offset: torch.Tensor, gamma: float) -> torch.Tensor:
    """DRW = gamma^(t'-t) for the relabelled goal g = ag_{t'}, [B]."""
    return gamma ** goal_offset.to(torch.float32)


def exp_advantage_weight(advantage: torch.Tensor, K: float) -> torch.Tensor:
    """GEAW = clip(exp(A), 0, K), [B]."""
    return advantage.exp().clamp(0.0, K)


def best_advantage_weight(
    advantage: torch.Tensor, threshold: float, eps_min: float
) -> torch.Tensor:
    """BAW = 1 if A >= A^ else eps_min, [B]."""
    return torch.where(advantage >= threshold, 1.0, eps_min)


def wgcsl_weight(
    goal_offset: torch.Tensor,
    advantage: torch.Tensor,
    threshold: float,
    gamma: float,
    K: float,
    eps_min: float,
) -> torch.Tensor:
    """Eq. A8: w = DRW * GEAW * BAW, [B]."""
    return (
        discounted_relabelling_weight(goal_offset, gamma)
        * exp_advantage_weight(advantage, K)
        * best_advantage_weight(advantage, threshold, eps_min)
    )


# -- the value ----------------------------------------------------------------------------------
def value_target(batch: Batch, v_next: ValueFn, gamma: float) -> torch.Tensor:
    """y = (r_0 + 1) + gamma * Q'(s_{t+1}, pi'(s_{t+1}, g), g), [B]: TD on 0/1 rewards."""
    r_0, s_1 = batch.rewards[:, 0], batch.next_obs[:, 0]
    return (r_0 + 1) + gamma * v_next(s_1, batch.goal)


def advantage(batch: Batch, v: ValueFn, gamma: float) -> torch.Tensor:
    """A(s_t, a_t, g) = (r_0 + 1) + gamma * V(s_{t+1}, g) - V(s_t, g), [B].

    V(s, g) = Q(s, pi(s, g), g).
    """
    r_0, s_1 = batch.rewards[:, 0], batch.next_obs[:, 0]
    return (r_0 + 1) + gamma * v(s_1, batch.goal) - v(batch.obs, batch.goal)


class AdvantageQueue:
    """The BAW threshold A^: a percentile of a FIFO of the last `capacity` advantages.

    The percentile starts at 0 and rises by `step` with every batch up to `max_percentile`; each
    batch's advantages enter the FIFO before its threshold is taken (as in the WGCSL code).
    """

    def __init__(self, capacity: int, step: float, max_percentile: float):
        self.step, self.max_percentile = step, max_percentile
        self.values = np.zeros(capacity)
        self.size = 0
        self.next_index = 0
        self.percentile = 0.0

    def update(self, advantages: np.ndarray) -> float:
        """Adds a batch of advantages, raises the percentile, and returns the threshold A^."""
        capacity = self.values.size
        values = advantages.ravel()[-capacity:]
        self.values[(self.next_index + np.arange(values.size)) % capacity] = values
        self.next_index = (self.next_index + values.size) % capacity
        self.size = min(self.size + values.size, capacity)
        self.percentile = min(self.percentile + self.step, self.max_percentile)
        return float(np.percentile(self.values[: self.size], self.percentile))

    def state_dict(self) -> dict[str, Any]:
        return {
            "values": self.values[: self.size].copy(),
            "next_index": self.next_index,
            "percentile": self.percentile,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.size = len(state["values"])
        self.values[: self.size] = state["values"]
        self.next_index, self.percentile = int(state["next_index"]), float(state["percentile"])


@dataclass
class WGCSLConfig(LearnerConfig):
    """Table 1 where it applies (Sect. C.2: no TD3-specific settings; the critic's relabelling
    and target clipping, to [0, 1 / (1 - gamma)], come from it), K from Sect. C.2, BAW from the
    WGCSL code. tau is applied after every batch."""

    policy_relabel_prob: float = 1.0  # the policy learns from fully relabelled transitions
    adv_clip: float = 10.0  # K of GEAW (Sect. C.2)
    eps_min: float = 0.05  # BAW below the threshold
    baw_step: float | None = None  # percentile rise per batch (baw_delta); None: `baw_step_for`
    baw_max: float = 80.0  # the percentile's cap (baw_max)
    advantage_queue: int = 50_000  # FIFO of recent advantages for the threshold

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(self, "policy_relabel_prob", 0, 1)
        check_range(self, "adv_clip", 0, above=True)
        check_range(self, "eps_min", 0, 1)
        check_range(self, "baw_step", 0, 100, none="per task, as the WGCSL code")
        check_range(self, "baw_max", 0, 100)
        check_range(self, "advantage_queue", 1, integer=True)

    def for_task(self, spec: TaskSpec) -> WGCSLConfig:
        """The config with baw_step filled in for the task, unless it was set."""
        if self.baw_step is not None:
            return self
        return dataclasses.replace(self, baw_step=baw_step_for(spec))


def baw_step_for(spec: TaskSpec) -> float:
    """The WGCSL code's baw_delta for the task: 0.01 per batch on the hard Fetch tasks (all but
    FetchReach) and HandReach, 0.15 on FetchReach, Sawyer and the grid; that code lists no
    HandManipulateBlockRotateXYZ, which gets HandReach's."""
    slow = spec.family == "hand" or (spec.family == "fetch" and spec.name != "FetchReach")
    return 0.01 if slow else 0.15


class WGCSL(ReplayLearner):
    name = "wgcsl"
    paper = "https://arxiv.org/abs/2202.04478"
    update_cost = (1.1, 0.0)
    Config = WGCSLConfig

    def __init__(self, spec: TaskSpec, config: WGCSLConfig, seed: int):
        config = config.for_task(spec)  # the harness passes it filled in already; others may not
        super().__init__(spec, config, seed)
        self.build_networks(
            lambda: mlp(self.in_size + spec.action_dim, self.hidden, config.hidden_layers, 1)
        )
        self.advantages = AdvantageQueue(config.advantage_queue, config.baw_step, config.baw_max)
        self.updates = 0

    # -- values ------------------------------------------------------------------------------------
    @staticmethod
    def _q(critic: nn.Module, x: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q(s, a, g) for normalized inputs x and actions in [-1, 1], [...]."""
        return critic(torch.cat([x, action], dim=-1)).squeeze(-1)

    def value(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """V(s, g) = Q(s, pi(s, g), g), current actor (greedy on discrete tasks) and critic."""
        x = self.inputs(obs, goal)
        return self._q(self.critic, x, self.actor(x))

    def target_value(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Q'(s, pi'(s, g), g) with the target networks."""
        x = self.inputs(obs, goal)
        return self._q(self.critic_target, x, self.actor_target(x))

    # -- training ----------------------------------------------------------------------------
    def sample(self, relabel_prob: float) -> Batch:
        return self.sample_batch(1, relabel_prob)

    def train_step(self) -> dict[str, float]:
        return self.update(
            self.sample(self.config.relabel_prob), self.sample(self.config.policy_relabel_prob)
        )

    def update(self, critic_batch: Batch, policy_batch: Batch) -> dict[str, float]:
        """One weighted-regression policy step, one TD step of the critic, then the soft update."""
        with torch.no_grad():
            A = advantage(policy_batch, self.value, self.gamma)  # [B]
            threshold = self.advantages.update(A.numpy())
            c = self.config
            w = wgcsl_weight(
                policy_batch.goal_offset, A, threshold, self.gamma, c.adv_clip, c.eps_min
            )  # [B]
        x = self.inputs(policy_batch.obs, policy_batch.goal)
        if self.spec.discrete:
            per_sample = F.cross_entropy(
                self.actor.logits(x), policy_batch.action.argmax(-1), reduction="none"
            )
        else:
            per_sample = (self.actor(x) - policy_batch.action).pow(2).mean(-1)
        actor_loss = (w * per_sample).mean()
        self.actor_optim.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optim.step()

        with torch.no_grad():
            y = value_target(critic_batch, self.target_value, self.gamma)
            if c.clip_target:
                y = y.clamp(0.0, 1.0 / (1.0 - self.gamma))
        q = self._q(
            self.critic,
            self.inputs(critic_batch.obs, critic_batch.goal),
            critic_batch.action,
        )
        critic_loss = F.mse_loss(q, y)
        self.critic_optim.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optim.step()

        self.soft_update()
        self.updates += 1
        return {
            "actor_loss": actor_loss.item(),
            "critic_loss": critic_loss.item(),
            "q": q.mean().item(),
            "target": y.mean().item(),
            "advantage": A.mean().item(),
            "threshold": threshold,
            "weight": w.mean().item(),
        }

    def q_value(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Q(s, pi(s, g), g) - 1 / (1 - gamma): the critic's value on the task's -1/0 reward scale.

        The critic learns the 0/1-shifted rewards, and a shift by 1 per step adds sum_t gamma^t =
        1 / (1 - gamma) to every value; taking it off makes ISB and TSB comparable with TD3's.
        """
        with torch.no_grad():
            v = self.value(
                torch.as_tensor(obs, dtype=torch.float32),
                torch.as_tensor(goal, dtype=torch.float32),
            )
        return v.numpy() - 1.0 / (1.0 - self.gamma)

    # -- checkpoints ---------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "advantages": self.advantages.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.advantages.load_state_dict(state["advantages"])
        self.updates = int(state["updates"])
