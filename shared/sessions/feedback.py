"""All feedback counts (thesis 10.2): corrections, their preview, modifications, proposed rules.

On any query, in any strategy, the operator may choose (:meth:`SessionService.answer`), correct
or modify the specification:

* **correct** — via-points, a drawn sub-path or a previewed path, snapped to the lattice on a
  planner worker under the weights the shown path ``a`` was planned with (so what the operator
  did not draw follows what was learned so far). ``Q`` beats every path shown: two comparisons
  for a pair, one for the corrections strategy's single path. It becomes the task's best path
  (robots drive it). :meth:`preview` snaps without changing anything.
* **explained?** — deterministic strategies: the feasible set (after conflict recovery, 5.5.3)
  with ``Q``'s rows still holds weights; probabilistic ones: some weight of the prior box makes
  ``Q`` cheaper than every shown path (otherwise its likelihood is at most ``1 - p_hat`` per term
  under every weight, "negligible"); the corrections strategy's cost map explains every
  correction. An unexplained correction is kept, its rows wait, and a rule is proposed: the QP
  of eqs. 9.11-9.12 on a cost map with cells of the lattice's step, the connected group of
  cells it moved as one avoid zone (:mod:`shared.learning.corrections.proposal`).
* **modify** — the session continues under another version of its spec on the same lattice:
  every path is re-evaluated by the planner workers and the results logged
  (:class:`~shared.contracts.log.ModificationEvent`), so replay needs no planning; the strategy
  is rebuilt from all the feedback (:mod:`shared.learning.modification`). Accepting or editing a
  proposed rule writes a new version (the base's rules plus the rule, no learned weights, as the
  spec editor writes them) and modifies the session to it; rejecting it is logged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import shapely.geometry

from shared.contracts.common import ConstraintInfo
from shared.contracts.learner import CorrectionMsg, CorrectionPreview, SessionView
from shared.contracts.log import ModificationEvent, PathFeatures, ProposalDecisionEvent, ProposalEvent
from shared.contracts.planner import ConstraintsReply
from shared.contracts.store import SpecVersionMsg
from shared.errors import Conflict, InvalidInput
from shared.learning import defaults
from shared.learning import modification as mod
from shared.learning import session as ls
from shared.learning.balanced import balanced_weights
from shared.learning.comparisons import Comparison, half_spaces
from shared.learning.corrections.proposal import propose_rule
from shared.learning.deterministic import consistent_rows
from shared.learning.feasible import FeasibleSetLP
from shared.learning.feedback import HalfSpaces
from shared.learning.strategies import make_strategy
from shared.planning.task import PlanResult
from shared.rules.geojson import rule_from_feature
from shared.sessions import cells
from shared.sessions.fleet import as_driven
from shared.sessions.revision import revised_weights, touched
from shared.sessions.views import path_view

if TYPE_CHECKING:
    from shared.sessions.service import Runtime, SessionService

Decided = tuple[int, Literal["accept", "edit"]]  # a proposal and how the fleet manager took it


def same_lattice(a: ConstraintsReply, b: ConstraintsReply) -> bool:
    """Two versions plan on the same motion graph (map and lattice; how violations are measured may differ)."""
    da, db = a.lattice.model_dump(), b.lattice.model_dump()
    da.pop("features")
    db.pop("features")
    return a.map_hash == b.map_hash and da == db


def check_rules(
    constraints: Sequence[object], base: SpecVersionMsg, *, cells_session: bool, field: str, got: object
) -> None:
    """Refuse a version of a session's spec that the session cannot continue under.

    ``constraints`` are the version's rules' constraints: a rule-weight session needs at least one;
    a corrections session (``cells_session``, :func:`cells.check_base`) needs none, or rules measured
    in metres. ``base`` is the version it is written on (the same lattice). The gateway checks this
    before it writes a version for a modification, so that a refusal stores nothing.
    """
    if cells_session:
        cells.check_base(constraints, base, field)
    elif not constraints:
        raise InvalidInput(field, "a version with at least one rule to learn", got)


def carry(old: list[ConstraintInfo], new: list[ConstraintInfo]) -> np.ndarray[Any, np.dtype[np.int64]]:
    """Per new constraint, the index of the old one it continues (same rule and label), or -1."""
    index = {(c.rule_id, c.label): c.index for c in old}
    return np.array([index.get((c.rule_id, c.label), -1) for c in new], dtype=np.int64)


def probabilistic(state: ls.SessionState) -> bool:
    return not (state.config.strategy.startswith("deterministic:") or state.config.strategy == "random")


def explains(state: ls.SessionState, rows: HalfSpaces, before: ls.SessionState | None = None) -> bool:
    """Whether weights within the bounds make a correction cheaper than every path shown (see the module).

    ``before``: the session whose learned rows the correction must agree with (deterministic
    strategies; default ``state``).
    """
    cfg = state.config
    if cfg.cells_m is not None:
        return True
    lp = FeasibleSetLP(cfg.lower, cfg.upper)
    if probabilistic(state):
        return not lp.is_empty(rows.a, rows.b)
    kept = consistent_rows(lp, before or state)
    return not lp.is_empty(np.vstack([kept.a, rows.a]), np.concatenate([kept.b, rows.b]))


def correction_rows(state: ls.SessionState, q: PlanResult, shown: Sequence[PlanResult]) -> HalfSpaces:
    comps = [Comparison(q.phi, q.travel_time, p.phi, p.travel_time) for p in shown]
    return half_spaces(comps, state.config.dim, state.config.eps)


def unexplained(moved: ls.SessionState) -> list[int]:
    """Iterations of the corrections a modified session still cannot explain, in answer order."""
    out: list[int] = []
    for fix in moved.corrections:
        keep = [k for k, it in enumerate(moved.row_answer) if it < fix.iteration and it not in out]
        before = ls.SessionState(
            moved.config,
            moved.best,
            HalfSpaces(moved.feasible.a[keep], moved.feasible.b[keep]),
            row_answer=tuple(moved.row_answer[k] for k in keep),
        )
        rows = correction_rows(moved, fix.q.result, [s.result for s in fix.shown])
        if not explains(moved, rows, before):
            out.append(fix.iteration)
    return out


class SessionFeedback:
    """Corrections, previews, modifications and proposal decisions of one :class:`SessionService`'s sessions."""

    def __init__(self, service: SessionService) -> None:
        self.s = service

    # -- corrections --------------------------------------------------------------------------
    def _snap(self, rt: Runtime, iteration: int, msg: CorrectionMsg) -> tuple[ls.Query, PlanResult]:
        state = rt.state
        q = state.pending
        if q is None or q.iteration != iteration:
            raise ls.not_pending(state, iteration)
        if msg.of == "b" and q.single:
            raise InvalidInput("correction.of", "a (one path is shown)", "b")
        shown = (q.b if msg.of == "b" else q.a).result.edges if msg.drawn is not None else None
        task = state.config.tasks[q.task_index]
        planner = self.s._planner(state.config)
        r = planner.snap(task, q.a.weights, via=msg.via, drawn=msg.drawn, shown=shown, edges=msg.edges)
        if any(np.array_equal(r.edges, p.result.edges) for p in q.paths):
            raise InvalidInput("correction", "a path other than the ones shown (answer with a choice instead)")
        return q, r

    def _explained(self, state: ls.SessionState, q: ls.Query, r: PlanResult) -> bool:
        return explains(state, correction_rows(state, r, [p.result for p in q.paths]))

    def preview(self, session_id: str, iteration: int, msg: CorrectionMsg) -> CorrectionPreview:
        """The correction snapped to the lattice with its duration and the rules it breaks; nothing changes."""
        rt = self.s._runtime(session_id)
        with rt.lock:
            self.s._ensure_pending(rt)
            q, r = self._snap(rt, iteration, msg)
            explained = self._explained(rt.state, q, r)
            cfg = rt.state.config
            shown = r
            if cfg.cells_m is not None:  # the rules it breaks, in the spec's terms
                rules = self.s.planners.planner(cfg.spec_id, cfg.spec_version)
                shown = replace(r, phi=rules.evaluate([r])[0].phi if rules.dim else np.zeros(0))
            return CorrectionPreview(
                session_id=session_id,
                iteration=iteration,
                task_id=cfg.tasks[q.task_index].task_id,
                path=path_view(shown, self.s._constraints(cfg), cost=r.cost),
                edges=r.edges.tolist(),
                explained=explained,
            )

    def correct(self, session_id: str, iteration: int, msg: CorrectionMsg) -> SessionView:
        """Apply a correction of the pending query (logged first), propose a rule if it is unexplained."""
        rt = self.s._runtime(session_id)
        with rt.lock:
            self.s._ensure_pending(rt)
            state = rt.state
            if iteration <= state.answers:  # a retry: the same correction is acknowledged, another is refused
                done = next((c for c in state.corrections if c.iteration == iteration), None)
                if done is None or (msg.edges is not None and not np.array_equal(msg.edges, done.q.result.edges)):
                    raise Conflict(f"iteration {iteration} of session {session_id} was answered already")
                return self.s._view(rt)
            q, r = self._snap(rt, iteration, msg)
            explained = self._explained(state, q, r)
            fix = ls.Candidate(q.a.weights, r)
            self.s._append(
                session_id,
                f"answer:{iteration}",
                "correction",
                ls.correction_event(iteration, q.task_index, fix, explained),
            )
            rt.state = ls.correct(state, iteration, fix, explained=explained)
            if rt.state.config.publish != "on accept":  # a correction is deliberate: never asked again
                self.s._publish(rt.state, [q.task_index], f"operator corrected the path (iteration {iteration})")
            if not explained:
                self._propose(rt, iteration)
            self.s._advance(rt)
            return self.s._notice(rt, "corrected")

    def _propose(self, rt: Runtime, iteration: int) -> None:
        """Propose the rule explaining the correction of ``iteration`` (see the module); none if it is a reward."""
        state = rt.state
        cfg = state.config
        fix = next(c for c in state.corrections if c.iteration == iteration)
        step = self.s.planners.planner(cfg.spec_id, cfg.spec_version).constraints().lattice.step_m
        cells = self.s.planners.planner(cfg.spec_id, cfg.spec_version, cells_m=step)
        x = [e.phi for e in cells.evaluate([fix.q.result, *(p.result for p in fix.shown)])]
        space = ls.cost_map_space(cells.cost_map())
        pairs = [(p, x[0]) for p in x[1:]]
        keep_out = fix.q.result.poses[:, :2]  # the rule must not charge the correction itself
        found = propose_rule(space, pairs, lam=defaults.LAMBDA, eps=defaults.CORRECTION_EPS, keep_out=keep_out)
        if found is None or found.sign < 0:
            return
        pid = len(state.proposals) + 1
        rule = found.to_rule(
            f"proposed-{cfg.session_id}-{pid}", f"Proposed from the correction of iteration {iteration}"
        )
        feature = {
            "type": "Feature",
            "id": rule.rule_id,
            "geometry": _plain(shapely.geometry.mapping(rule.polygon)),
            "properties": {"kind": rule.kind.value, "name": rule.name},
        }
        event = ProposalEvent(
            proposal_id=pid, iteration=iteration, rule=feature, weight=found.weight, cells=int(found.cells.size)
        )
        self.s._append(cfg.session_id, f"proposal:{pid}", "proposal", event)
        rt.state = mod.propose(state, ls.proposal_of(event))

    # -- the last query -----------------------------------------------------------------------
    def revision_query(self, rt: Runtime) -> ls.Query | None:
        """When the strategy finds no new path: a task whose optimum under the weights accepting would
        write (:func:`~shared.sessions.revision.revised_weights`) is a path never shown for it.

        The strategies search the feasible set from its cheap end (Algorithms 2-4), the revision
        takes its conservative end; a path only that end makes optimal would reach robots unasked
        (it would beat a correction by less than anyone compared). It is shown beside the task's
        best path, so a session ends with weights under which every approved path is optimal,
        ties and set-aside answers apart. Not for the corrections strategy (its weights are cells).
        """
        state, cfg = rt.state, rt.state.config
        if cfg.cells_m is not None or state.doubt is not None:
            return None
        table = self.s._constraints(cfg)
        changed = touched(state)
        weights = revised_weights(state, balanced_weights(state, changed), np.array([c.initial for c in table]))
        [paths] = self.s._query_planner(cfg).plan_batch(list(cfg.tasks), weights[None, :])
        for i, r in enumerate(paths):
            seen = [state.best[i], *(c for t, c in state.shown if t == i)]
            if not any(r.equivalent_to(c.result) for c in seen):
                return ls.Query(state.answers + 1, i, state.best[i], ls.Candidate(weights, r))
        return None

    # -- modifications ------------------------------------------------------------------------
    def modify(
        self, session_id: str, spec_version: int, author: str, *, proposal: Decided | None = None
    ) -> SessionView:
        """Continue the session under ``spec_version`` of its spec (see the module)."""
        rt = self.s._runtime(session_id)
        with rt.lock:
            ls.refuse_if_ended(rt.state, "modifications")
            self._modify(rt, spec_version, author, proposal)
            self.s._ensure_pending(rt)
            return self.s._notice(rt, "modified", version=spec_version)

    def _modify(self, rt: Runtime, spec_version: int, author: str, proposal: Decided | None) -> None:
        state = rt.state
        cfg = state.config
        if spec_version == cfg.spec_version:
            return  # a retry, or nothing to do
        v = self.s.specs.version(cfg.spec_id, spec_version)
        old = self.s.planners.planner(cfg.spec_id, cfg.spec_version).constraints()
        new = self.s.planners.planner(cfg.spec_id, v.version).constraints()
        if not same_lattice(old, new):
            raise InvalidInput(
                "spec_version",
                "a version on the session's map and lattice (its paths are edges of that lattice); "
                "start a new session for another lattice",
                spec_version,
            )
        check_rules(new.constraints, v, cells_session=cfg.cells_m is not None, field="spec_version", got=spec_version)
        if cfg.cells_m is None:
            lower = np.array([c.lower for c in new.constraints])
            upper = np.array([c.upper for c in new.constraints])
            initial = np.array([c.initial for c in as_driven(v.weights, new.constraints)])  # learned ones kept
            moves = carry(old.constraints, new.constraints)
            violation: np.ndarray[Any, np.dtype[np.float64]] | None = np.array(
                [c.edge_violation for c in new.constraints]
            )
        else:  # the cost map does not depend on the rules: the weights carry over as they are
            lower, upper, initial, moves = cfg.lower, cfg.upper, cfg.lower, np.arange(cfg.dim, dtype=np.int64)
            violation = None
        learning = self.s.planners.planner(cfg.spec_id, v.version, cells_m=cfg.cells_m)
        paths = mod.session_paths(state)
        evaluated = learning.evaluate(paths)
        table = [
            PathFeatures(edges=p.edges, travel_time=e.travel_time, phi=e.phi)
            for p, e in zip(paths, evaluated, strict=True)
        ]
        args: dict[str, Any] = {
            "lower": lower,
            "upper": upper,
            "initial": initial,
            "carry": moves,
            "edge_violation": violation,
        }
        moved = mod.modify(
            state, spec_version=v.version, paths=[(t.edges, t.travel_time, t.phi) for t in table], **args
        )
        event = ModificationEvent(
            spec_version=v.version,
            paths=table,
            unexplained=unexplained(moved),
            author=author,
            proposal_id=proposal[0] if proposal else None,
            decision=proposal[1] if proposal else None,
            **args,
        )
        self.s._append(cfg.session_id, f"modification:{len(state.history) + 1}", "modification", event)
        rt.state = ls.apply_modification(state, event)
        rt.strategy = make_strategy(rt.state.config)
        rt.learned = rt.report = None
        rt.said.clear()  # the rules and their constraints may have changed

    # -- proposals ----------------------------------------------------------------------------
    def decide(
        self,
        session_id: str,
        proposal_id: int,
        decision: Literal["accept", "edit", "reject"],
        author: str,
        rule: dict[str, Any] | None = None,
    ) -> SessionView:
        """Accept (a new version with the rule; the session continues under it), edit (the same with the
        rule as edited) or reject a proposed rule."""
        rt = self.s._runtime(session_id)
        with rt.lock:
            state = rt.state
            cfg = state.config
            ls.refuse_if_ended(state, "proposal decisions")
            p = mod.proposal(state, proposal_id)
            if p.status != "open":
                raise Conflict(f"proposal {proposal_id} of session {session_id} was {p.status} already")
            if decision == "reject":
                event = ProposalDecisionEvent(proposal_id=proposal_id, decision="reject", author=author)
                self.s._append(session_id, f"proposal-decision:{proposal_id}", "proposal-decision", event)
                rt.state = mod.decide(state, proposal_id, "rejected")
                return self.s._notice(rt, "decided")
            if decision == "edit" and rule is None:
                raise InvalidInput("rule", "the edited rule (a GeoJSON Feature)")
            feature = dict(p.rule) if decision == "accept" else _plain(dict(rule or {}))
            try:  # refused here, with its field, before anything is written
                rule_from_feature(0, feature, None)
            except InvalidInput as exc:
                field = "rule" + (exc.field or "").removeprefix("features[0]")
                raise InvalidInput(field, exc.expected or "a rule", exc.got) from None
            base = self.s.specs.version(cfg.spec_id, cfg.spec_version)
            taken = {str(f.get("id")) for f in base.geojson.get("features", [])}
            if str(feature.get("id")) in taken:
                raise InvalidInput(
                    "rule.id", f"an id no rule of {cfg.spec_id} version {base.version} has", feature["id"]
                )
            geojson = {**base.geojson, "features": [*base.geojson.get("features", []), feature]}
            message = f"rule proposed by learning session {session_id} (iteration {p.iteration}), {decision}ed"
            v = self.s.specs.write(
                cfg.spec_id, cfg.spec_version, geojson, weights=None, lattice=None, author=author, message=message
            )
            self._modify(rt, v.version, author, (proposal_id, decision))
            self.s._ensure_pending(rt)
            return self.s._notice(rt, "decided", version=v.version)


def _plain(doc: Any) -> Any:
    """Tuples as lists, so a GeoJSON geometry encodes the same in JSON and msgpack."""
    if isinstance(doc, dict):
        return {k: _plain(v) for k, v in doc.items()}
    if isinstance(doc, list | tuple):
        return [_plain(v) for v in doc]
    return float(doc) if isinstance(doc, float | np.floating) else doc
