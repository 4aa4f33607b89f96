"""gcrl_bench.baselines: the shared goal-conditioned TD3 learner and the agents built on it."""
