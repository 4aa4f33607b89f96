"""gcrl-bench: a benchmark suite for multi-step off-policy goal-conditioned RL."""

__version__ = "0.1.0"
