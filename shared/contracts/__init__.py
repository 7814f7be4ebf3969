"""Typed contracts: the request and reply of every bus operation and every published event.

:mod:`~shared.contracts.ops` lists the operations, :mod:`~shared.contracts.base` holds the
one codec and the error envelope; the other modules hold the types by service.
"""
