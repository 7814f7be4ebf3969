"""Bayesian preference learning on finite candidate sets (thesis chapters 6, 7 and 10.3).

A path is a feature row ``phi`` (length D) and costs ``c(P, w) = phi(P) . w`` (eq. 7.1); on a
lattice ``phi = [violations..., travel time]`` and the last weight is fixed to 1, so the cost
is eq. 4.3. An answer "P preferred over Q" is the row ``h = phi(P) - phi(Q)``: under a
deterministic user ``h . w <= 0``.
"""
