"""Every default of a learning session, in one place (the API, the CLI and the core read them here)."""

from __future__ import annotations

BUDGET = 20
"""K: queries a session asks at most."""

SEED = 0
"""Seed of the session's random choices (task subsets, samples)."""

SUBSET = 5
"""|L'| of thesis Algorithm 4: tasks considered per deterministic query."""

EPS_S = 1e-3
"""eps of thesis eq. 4.5, seconds: how much cheaper a preferred path must be than the other."""

P_HAT = 0.85
"""Accuracy the constant-accuracy user model assumes (thesis eqs. 6.2, 7.6)."""

BETA_HAT = 0.5
"""Scale of the logistic user model of MVR and information gain (per second of cost difference)."""

POOL_SAMPLES = 96
"""Prior weights planned per task for the probabilistic strategies' pools."""

PER_ITERATION = 8
"""l of thesis 10.3: weights planned per query by the sample-free regret strategy."""

I_MAX = 50
"""Vertices pi_vertexSearch visits at most per query (thesis Algorithm 2)."""

VERTEX_PLANS = 64
"""Shortest paths pi_vertexSearch may plan for one task per query."""

VERTEX_SECONDS = 1.0
"""Seconds pi_vertexSearch may search for one task per query (the experiments set no limit)."""

POLICIES = ("ruleSearch", "minSearch", "vertexSearch")
"""The deterministic strategy's policies: thesis Algorithms 3 (minSearch) and 2 (vertexSearch), and
ruleSearch: one rule soft at a time, then minSearch (see ``TaskSearch.rule_search``)."""

POLICY = "ruleSearch"
"""The deterministic strategy's default policy in sessions (the experiments name theirs)."""

PUBLISH_POLICIES = ("confirmed", "at once", "on accept")
"""When an approved path reaches robots: *confirmed* (a doubtful answer, one that approves a new path
or contradicts earlier answers, is asked again first), *at once*, or only *on accept*."""

PUBLISH = "confirmed"

FLEET_DOC = "default"
"""Name of the fleet document (robot assignments) in spec_store."""

CELL_M = 1.0
"""Side of a cost-map cell of the corrections strategy (thesis 9.1), metres."""

LAMBDA = 0.5
"""lambda of thesis eq. 9.12: generalisation over neighbouring cells (the thesis' choice, 9.3)."""

CORRECTION_EPS = 0.01
"""eps of thesis eq. 9.10: how much cheaper a correction is than the path it corrects (cost units)."""
