"""Running: a run's description, the agents, training, records, and the scheduler."""
