"""gcrl-bench: a benchmark suite for multi-step off-policy goal-conditioned RL."""

from importlib import metadata

try:  # pyproject.toml's, as the runs' records name it
    __version__ = metadata.version("gcrl-bench")
except metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
    __version__ = "unknown"
