"""The built-in agents, one module each.

pyproject.toml's entry points (group gcrl_bench.agents) are the one list of them, by the names the
command line uses; `gcrl_bench.run.plugins.builtin_agents()` loads them. Each class carries its
own facts: its config's defaults, the paper that defines it, its update cost for the planner.
"""
