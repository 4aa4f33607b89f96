"""Gymnasium ids: `gymnasium.make("gcrl_bench.envs:gcrl_bench/<Task>-v0")`, from a fresh Python."""

from __future__ import annotations

import json
import subprocess
import sys

# Nothing of gcrl_bench imported first: the "module:" prefix has Gymnasium import it.
FRESH = """
import json, sys
import gymnasium as gym
try:
    gym.make("gcrl_bench/FetchPush-v0")
    plain = "built"
except gym.error.NamespaceNotFound:
    plain = "namespace not found"
env = gym.make("gcrl_bench.envs:gcrl_bench/FetchPush-v0")
obs, info = env.reset(seed=0)
reward = env.get_wrapper_attr("compute_reward")(obs["achieved_goal"], obs["desired_goal"], info)
print(json.dumps({
    "plain": plain, "id": env.spec.id, "obs": len(obs["observation"]),
    "horizon": env.get_wrapper_attr("task").horizon, "reward": float(reward),
    "torch": "torch" in sys.modules,
}))
"""


def test_the_module_prefix_registers_the_ids_without_an_import():
    result = subprocess.run(
        [sys.executable, "-c", FRESH], capture_output=True, text=True, check=True
    )
    made = json.loads(result.stdout)
    assert made["plain"] == "namespace not found"  # why the prefix is needed
    assert made["id"] == "gcrl_bench/FetchPush-v0"
    assert made["obs"] == 25 and made["horizon"] == 50
    assert made["reward"] in (0.0, -1.0)
    assert made["torch"] is False
