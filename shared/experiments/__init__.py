"""Simulated experiments reproducing the thesis' evaluations."""
