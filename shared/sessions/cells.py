"""Sessions of the corrections strategy (thesis chapter 9) in the session application.

Such a session learns on the lattice's cost-map cells and motion primitives, not on its spec's
rules: it plans through the planner port with ``cells_m`` (weights ``v = [w, u - 1]``, prior
``w = u = 1``). What the operator sees is still said in the spec's terms: the paths shown are
evaluated under the spec version's rules for their durations and the rules they break.

**Its result as a specification.** On accept, the learned cost map becomes rules: each of its
heaviest connected groups of penalised cells (``w_j - 1`` at least a quarter of the largest;
cells a correction drives in are left out) is one ``avoid_zone`` polygon, measured in metres
(the written version's lattice features are ``length``). The QP's cell weights are the least
change that explains the corrections *together with* the other cells and the motion weights,
which rules cannot carry, so each zone's weight is fitted instead: the least seconds per metre
inside under which every correction stays cheaper than the path it corrected
(:func:`shared.learning.corrections.fleet.fit_zone_weights`). The version keeps the base
version's rules (with their learned weights, else their initial ones) and adds the zones, so
robots planned on it drive the corrections. Rewards (``w_j < 1``) and motion weights (``u``)
have no rule kind and are not written; only a base without rules, or one already measured in
metres, can be revised this way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from shared.contracts.common import ConstraintInfo
from shared.contracts.revision import BeforeAfter, ConstraintOutcome, Revision, RuleOutcome, SessionReport
from shared.contracts.store import SpecVersionMsg
from shared.errors import InvalidInput
from shared.learning.corrections.costmap import CostMapSpace, planner_weights
from shared.learning.corrections.proposal import ProposedRule
from shared.learning.session import Candidate, SessionState
from shared.rules.geojson import rule_to_feature
from shared.rules.measure import UNITS
from shared.sessions.fleet import version_weights
from shared.sessions.ports import FloatArray, SessionPlanner
from shared.sessions.report import assemble
from shared.sessions.revision import outcomes


def check_base(table: Sequence[object], version: SpecVersionMsg, field: str = "spec_id") -> None:
    """A corrections session revises a specification without rules (``table`` its constraints) or one
    measured in metres."""
    if table and version.lattice.features != "length":
        raise InvalidInput(
            field,
            "for the corrections strategy a specification without rules, or one measuring violations in "
            "metres (lattice features 'length'): the learned cost map is in seconds per metre",
            f"{version.spec_id} version {version.version} ({version.lattice.features})",
        )


def prior(space: CostMapSpace) -> FloatArray:
    """``v0 = [w0, u0 - 1]`` with ``w0 = u0 = 1`` (Algorithm 7, line 1)."""
    return planner_weights(np.ones(space.n_cells), np.ones(space.n_motions))


def bounds(space: CostMapSpace) -> tuple[FloatArray, FloatArray]:
    """``v >= 0`` (``w >= 0``, ``u >= 1``, eq. 9.7), no upper bound."""
    return np.zeros(space.dim), np.full(space.dim, np.inf)


def in_rules(state: SessionState, rules: SessionPlanner) -> SessionState:
    """The session with its best and pending paths' features under the spec's rules (what views show)."""
    q = state.pending
    cands = [*state.best, *(q.paths if q is not None else ())]
    if rules.dim == 0:
        evaluated = [np.zeros(0) for _ in cands]
    else:
        evaluated = [e.phi for e in rules.evaluate([c.result for c in cands])]
    shown = []
    for c, phi in zip(cands, evaluated, strict=True):
        r = c.result
        shown.append(Candidate(c.weights, replace(r, phi=phi, cost=r.travel_time)))
    best = tuple(shown[: len(state.best)])
    pending = None
    if q is not None:
        a = shown[len(state.best)]
        pending = replace(q, a=a, b=shown[-1] if not q.single else a)
    return replace(state, best=best, pending=pending)


def revised_version(
    base: SpecVersionMsg, table: list[ConstraintInfo], zones: list[ProposedRule], session_id: str
) -> tuple[dict[str, Any], list[float]]:
    """GeoJSON and weights of the revised specification (see the module): the base's rules and weights
    (their initial weights when it has none) followed by one avoid zone per learned penalty area."""
    if not zones:
        raise InvalidInput("session", "a learned penalty area to write (every correction so far is a reward or none)")
    features = [
        rule_to_feature(z.to_rule(f"{session_id}-area-{k}", f"Learned by session {session_id}"))
        for k, z in enumerate(zones, start=1)
    ]
    geojson = {**base.geojson, "features": [*base.geojson.get("features", []), *features]}
    kept = version_weights(base, table).tolist()
    return geojson, [*kept, *(z.weight for z in zones)]


def corrections_report(
    state: SessionState, cells: SessionPlanner, rules: SessionPlanner, estimate: FloatArray
) -> SessionReport:
    """Thesis 5.2.4 figures of a corrections session: "before" the spec's rules obeyed (its initial
    weights), "after" the learned cost map; durations in s, violations of the spec's rules."""
    constraints = rules.constraints().constraints
    tasks = list(state.config.tasks)
    w0 = np.array([c.initial for c in constraints], dtype=np.float64)
    before, fastest = rules.plan_batch(tasks, np.vstack([w0, np.zeros(rules.dim)]))
    [after] = cells.plan_batch(tasks, estimate[None, :])
    if rules.dim:
        after_phi = [e.phi for e in rules.evaluate(after)]
        eta_before = rules.entropy_ratios(w0[None, :])[0]
    else:
        after_phi, eta_before = [np.zeros(0) for _ in after], 1.0
    [eta_after] = cells.entropy_ratios(estimate[None, :])
    converged = sum(a.equivalent_to(best.result, tol=1e-6) for a, best in zip(after, state.best, strict=True))
    shown = [replace(a, phi=phi) for a, phi in zip(after, after_phi, strict=True)]
    entropy = BeforeAfter(before=eta_before, after=eta_after)
    return assemble(
        state,
        constraints=constraints,
        before=before,
        after=shown,
        fastest=fastest,
        entropy=entropy,
        converged=converged,
    )


def cost_map_revision(
    state: SessionState,
    table: list[ConstraintInfo],
    base: SpecVersionMsg,
    zones: list[ProposedRule],
    conflicts: list[int],
) -> Revision:
    """What accepting a corrections session writes, said as a revision: the base's rules as written
    (the session asked nothing about them) and one learned avoid zone per penalty area."""
    _, weights = revised_version(base, table, zones, state.config.session_id) if zones else (None, [])
    kept, _ = outcomes(state, table, np.array(weights[: len(table)], dtype=np.float64)) if zones else ([], [])
    learned, rules = [], []
    for k, z in enumerate(zones, start=1):
        rule_id, index = f"{state.config.session_id}-area-{k}", len(table) + k - 1
        words = f"learned from corrections: the site accepts up to {z.weight:.2f} s of detour per metre avoided here"
        learned.append(
            ConstraintOutcome(
                index=index,
                label=f"{rule_id}/enter",
                rule_id=rule_id,
                rule_name=f"Learned by session {state.config.session_id}",
                kind="enter",
                sign=1,
                unit=UNITS["length"],
                status="made soft",
                weight=z.weight,
                asked=True,
                words=words,
            )
        )
        rules.append(
            RuleOutcome(
                rule_id=rule_id, rule_name=learned[-1].rule_name, status="made soft", words=words, constraints=[index]
            )
        )
    base_rules = [
        RuleOutcome(rule_id=o.rule_id, rule_name=o.rule_name, status=o.status, words=o.words, constraints=[o.index])
        for o in kept
    ]
    cfg = state.config
    return Revision(
        session_id=cfg.session_id,
        spec_id=cfg.spec_id,
        spec_version=cfg.spec_version,
        iteration=state.answers,
        strategy=cfg.strategy,
        ended_because=state.ended_because,
        conflicts=conflicts,
        weights=[float(w) for w in weights],
        constraints=[*kept, *learned],
        rules=[*base_rules, *rules],
    )
