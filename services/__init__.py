"""prefleet services: thin adapters around the domain core in ``shared``."""
