"""Spec store service: versioned maps, specifications and session event logs."""
