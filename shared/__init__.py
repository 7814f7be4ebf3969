"""prefleet domain core: maps, motion graphs, traffic rules, features and planning.

Nothing in this package performs network, database or HTTP I/O; service adapters in
``services/`` wrap it.
"""
