"""The built-in agents, one module each.

pyproject.toml's entry points (group gcrl_bench.agents) are the one list of them, by the names the
command line uses; `gcrl_bench.run.plugins.builtin_agents()` loads them. Only the order the study
presents them in is kept here, for listings; an agent missing from it is listed last.
"""

STUDY_ORDER = (
    "her",
    "mher",
    "mher-lambda",
    "mmher",
    "is-mher",
    "tmher-lambda",
    "qr-mher",
    "br-mher",
    "wgcsl",
)
