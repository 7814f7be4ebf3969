"""Learning from operator feedback: half-spaces, feasible sets and strategies."""
