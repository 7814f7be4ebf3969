"""Planner worker service: plans batches of (task, weight) pairs on the state lattice."""
