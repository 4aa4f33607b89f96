"""The built-in agents, by the names the command line uses."""

from gcrl_bench.baselines.agents.her import HER

AGENTS = {agent.name: agent for agent in (HER,)}
