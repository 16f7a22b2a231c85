"""Studies built on the optimal-control engine: sit-to-stand synthesis (thesis Chapter 6)."""
