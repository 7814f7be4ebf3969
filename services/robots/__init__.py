"""Simulated robots: subscribe to their path keys and record every path they receive."""
