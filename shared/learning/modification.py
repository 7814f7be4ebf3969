"""Modifying the specification mid-session, and the rules proposed from corrections (thesis 10.2).

A modification moves a session to another version of its spec on the same lattice. Paths are
lattice edge lists, so every path the session holds (initial and best paths, every path shown,
every correction) is re-evaluated under the new version; the times and features are logged with
the event, so the fold needs no planner. The learned rows are then rebuilt from every answer in
answer order, as they were first added but under the new features:

* choice ``a`` / ``b``: the chosen path cheaper by ``eps`` (eq. 4.5); ``same``: a tie, both ways;
* correction ``Q`` of the shown paths ``P^i``: ``Q`` over each ``P^i``, unless the new version
  cannot explain it either (``unexplained``: it keeps waiting for another modification);
* ``fine`` (one path shown, Algorithm 7): nothing.

So the rebuilt feasible set ``F`` (eq. 5.3) is the one built from scratch under the new features
(:func:`shared.learning.unified.feasible_set`), and the probabilistic strategies, which fold the
answered pairs again, rebuild their posterior from the same re-evaluated paths. A weight
continues under the new version when its constraint does (``carry``); a new constraint starts
at its initial weight; all are clipped to the new bounds ``[l, u]``.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from shared.errors import Conflict, InvalidInput, NotFound
from shared.learning.feedback import HalfSpaces, choice_rows, correction_rows
from shared.learning.state import Candidate, Corrected, Proposed, SessionState
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
PathTable = dict[bytes, tuple[float, FloatArray]]  # edges (int64 bytes) -> (t(P) s, phi(P))


def path_key(edges: IntArray) -> bytes:
    return np.asarray(edges, dtype=np.int64).tobytes()


def session_paths(state: SessionState) -> list[PlanResult]:
    """Every distinct path the session holds (by its edges), in a fixed order."""
    seen: dict[bytes, PlanResult] = {}
    cands: list[Candidate] = [*state.best, *state.initial, *(c for _, c in state.shown)]
    for _, a, b, _ in state.answered:
        cands += [a, b]
    for fix in state.corrections:
        cands += [fix.q, *fix.shown]
    if state.pending is not None:
        cands += list(state.pending.paths)
    if state.doubt is not None:
        cands += [state.doubt.a, state.doubt.b]
    for c in cands:
        seen.setdefault(path_key(c.result.edges), c.result)
    return list(seen.values())


def carry_weights(
    w: FloatArray, carry: IntArray, initial: FloatArray, lower: FloatArray, upper: FloatArray
) -> FloatArray:
    """``w'_i = w_{carry_i}`` for a continued constraint, ``w0_i`` for a new one, clipped to ``[l, u]``."""
    old = w[np.clip(carry, 0, None)] if w.size else np.zeros(carry.shape)
    out = np.where(carry >= 0, old, initial)
    return np.asarray(np.clip(out, lower, upper), dtype=np.float64)


def remap(c: Candidate, table: PathTable, weights: FloatArray) -> Candidate:
    """``c`` with its path's time and features under the new version and the carried weights."""
    key = path_key(c.result.edges)
    if key not in table:
        raise InvalidInput("paths", "the time and features of every path of the session", c.result.task_id)
    t, phi = table[key]
    r = c.result
    cost = t + float(phi @ np.where(phi > 0, weights, 0.0))
    result = PlanResult(r.task_id, r.states, r.edges, r.primitives, r.arrival, t, phi, cost, r.poses)
    return Candidate(weights, result)


def rebuild(state: SessionState) -> tuple[HalfSpaces, tuple[int, ...]]:
    """The learned rows of ``F`` from every answer, in answer order, and the answer of each row."""
    eps, dim = state.config.eps, state.config.dim
    corrected = {c.iteration: c for c in state.corrections}
    a_rows: list[FloatArray] = [np.zeros((0, dim))]
    b_rows: list[FloatArray] = [np.zeros(0)]
    owner: list[int] = []
    for it, (_, a, b, choice) in enumerate(state.answered, start=1):
        if choice in ("a", "b", "same"):
            h = choice_rows(a.result, b.result, choice, eps)
        elif choice == "correct" and corrected[it].explained:
            h = correction_rows(corrected[it].q.result, [s.result for s in corrected[it].shown], eps)
        else:
            continue
        a_rows.append(h.a)
        b_rows.append(h.b)
        owner += [it] * h.b.size
    return HalfSpaces(np.vstack(a_rows), np.concatenate(b_rows)), tuple(owner)


def modify(
    state: SessionState,
    *,
    spec_version: int,
    lower: FloatArray,
    upper: FloatArray,
    initial: FloatArray,
    carry: IntArray,
    paths: Sequence[tuple[IntArray, float, FloatArray]],
    unexplained: Collection[int] = (),
    edge_violation: FloatArray | None = None,
) -> SessionState:
    """The session under ``spec_version``: paths re-evaluated, ``F`` rebuilt, the pending query withdrawn.

    ``paths``: (edges, t(P) in s, phi(P) under the new version) of every path of
    :func:`session_paths`; ``carry``: per new weight the old weight it continues, or -1;
    ``edge_violation``: the new constraints' median violation of one edge. An answer waiting for
    its confirmation keeps waiting, its pair re-evaluated like every other path.
    """
    cfg = state.config
    d = lower.shape[0]
    if upper.shape != (d,) or initial.shape != (d,) or carry.shape != (d,):
        raise InvalidInput("modification", f"bounds, initial weights and carry of {d} weights each")
    if carry.size and int(carry.max()) >= cfg.dim:
        raise InvalidInput("carry", f"indices of the old weights (0..{cfg.dim - 1}) or -1", int(carry.max()))
    if any(p.shape != (d,) for _, _, p in paths):
        raise InvalidInput("paths", f"features of {d} constraints per path")
    table: PathTable = {path_key(e): (float(t), np.asarray(p, dtype=np.float64)) for e, t, p in paths}
    memo: dict[int, Candidate] = {}

    def m(c: Candidate) -> Candidate:
        if id(c) not in memo:
            memo[id(c)] = remap(c, table, carry_weights(c.weights, carry, initial, lower, upper))
        return memo[id(c)]

    doubt = state.doubt
    moved = replace(
        state,
        config=replace(cfg, spec_version=spec_version, lower=lower, upper=upper, edge_violation=edge_violation),
        best=tuple(m(c) for c in state.best),
        initial=tuple(m(c) for c in state.initial),
        doubt=None if doubt is None else replace(doubt, a=m(doubt.a), b=m(doubt.b)),
        shown=tuple((t, m(c)) for t, c in state.shown),
        answered=tuple((t, m(a), m(b), ch) for t, a, b, ch in state.answered),
        corrections=tuple(
            Corrected(c.iteration, c.task_index, m(c.q), tuple(m(s) for s in c.shown), c.iteration not in unexplained)
            for c in state.corrections
        ),
        pending=None,  # posed under the old version: the strategy asks again under the new one
        history=(*state.history, cfg.spec_version),
    )
    feasible, owner = rebuild(moved)
    return replace(moved, feasible=feasible, row_answer=owner)


def propose(state: SessionState, proposal: Proposed) -> SessionState:
    if any(p.proposal_id == proposal.proposal_id for p in state.proposals):
        raise Conflict(f"session {state.config.session_id}: proposal {proposal.proposal_id} exists")
    return replace(state, proposals=(*state.proposals, proposal))


def proposal(state: SessionState, proposal_id: int) -> Proposed:
    for p in state.proposals:
        if p.proposal_id == proposal_id:
            return p
    raise NotFound("proposal", f"{state.config.session_id}/{proposal_id}")


def decide(state: SessionState, proposal_id: int, status: str, spec_version: int | None = None) -> SessionState:
    """Record the fleet manager's decision on an open proposal (``accepted``, ``edited``, ``rejected``)."""
    p = proposal(state, proposal_id)
    if p.status != "open":
        raise Conflict(f"proposal {proposal_id} of session {state.config.session_id} was {p.status} already")
    done = replace(p, status=status, spec_version=spec_version)
    return replace(state, proposals=tuple(done if q is p else q for q in state.proposals))
