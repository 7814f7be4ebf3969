"""What clients see of a session and of a path (the replies of the session application)."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.contracts.common import ConstraintInfo, TaskMsg
from shared.contracts.learner import (
    CostMapView,
    PathView,
    PosteriorView,
    ProposalView,
    QueryView,
    SessionSummary,
    SessionView,
)
from shared.contracts.revision import RegionView
from shared.learning import registry
from shared.learning import session as ls
from shared.learning.disputed import disputed
from shared.learning.feasible import FeasibleSetLP
from shared.planning.task import PlanResult


def path_view(r: PlanResult, constraints: list[ConstraintInfo], *, cost: float | None = None) -> PathView:
    """Duration, the penalties a path violates and the lanes it follows, timed poses."""
    broken = [constraints[i].label for i in np.nonzero(r.phi > 0)[0] if constraints[i].sign > 0]
    followed = [constraints[i].label for i in np.nonzero(r.phi > 0)[0] if constraints[i].sign < 0]
    return PathView.model_construct(  # a planner's typed arrays: validated where a view is decoded
        task_id=r.task_id,
        travel_time=float(r.travel_time),
        cost=cost,
        violations=broken,
        follows=followed,
        phi=r.phi,
        times=r.arrival,
        poses=r.poses.reshape(-1, 4) if r.poses.size else np.zeros((0, 4)),
    )


def params_of(cfg: ls.SessionConfig) -> dict[str, float | int | str]:
    """The session's values of its strategy's parameters (the registry's list for it), as chosen."""
    own = {p.name for p in registry.info(strategy_of(cfg)).params}
    values: dict[str, float | int | str | None] = {
        "budget": cfg.budget,
        "seed": cfg.seed,
        "publish": cfg.publish,
        "policy": cfg.strategy.split(":", 1)[1] if ":" in cfg.strategy else None,
        "subset": cfg.subset,
        "eps": cfg.eps,
        "p_hat": cfg.p_hat,
        "cell_m": cfg.cells_m,
        "lam": cfg.lam,
    }
    out: dict[str, float | int | str] = {k: v for k, v in values.items() if k in own and v is not None}
    if cfg.style is not None:  # learning on a robot type's learned control set
        out.update(robot_type=cfg.style.robot_type, style_version=cfg.style.version)
    return out


def strategy_of(cfg: ls.SessionConfig) -> str:
    return cfg.strategy.split(":", 1)[0]


def session_view(state: ls.SessionState, constraints: list[ConstraintInfo], learned: dict[str, Any]) -> SessionView:
    """A session as its status reply: configuration, pending query, what was learned, best paths."""
    cfg = state.config
    q = state.pending
    pending = None
    if q is not None:
        pending = QueryView(
            iteration=q.iteration,
            task_index=q.task_index,
            task_id=cfg.tasks[q.task_index].task_id,
            kind="single" if q.single else "pair",
            a=path_view(q.a.result, constraints),
            b=None if q.single else path_view(q.b.result, constraints),
            confirms=q.confirms,
            why=(
                f"the query of iteration {q.confirms} is asked again because {state.doubt.reason}"
                if q.confirms is not None and state.doubt is not None
                else None
            ),
        )
    posterior = learned.get("posterior")
    cost_map = learned.get("cost_map")
    return SessionView(
        session_id=cfg.session_id,
        spec_id=cfg.spec_id,
        spec_version=cfg.spec_version,
        strategy=strategy_of(cfg),
        params=params_of(cfg),
        tasks=[TaskMsg.of(t) for t in cfg.tasks],
        robots={k: list(v) for k, v in cfg.robots.items()},
        iteration=state.answers,
        budget=cfg.budget,
        done=state.done,
        state=state.lifecycle,
        ended_because=state.ended_because,
        accepted=state.accepted,
        closure=state.closure,
        pending=pending,
        estimate=[] if cost_map else [float(x) for x in learned["estimate"]],
        intervals=learned.get("intervals"),
        conflicts=list(learned.get("conflicts", [])),
        overruled=list(state.overruled),
        notes=learned["notes"] if "notes" in learned else notes(state, constraints, list(learned.get("conflicts", []))),
        posterior=PosteriorView.model_validate(posterior, strict=False) if posterior else None,
        observations=learned.get("observations"),
        regions=[RegionView.model_validate(r, strict=False) for r in learned.get("regions", [])],
        constraints=constraints,
        best=[path_view(c.result, constraints) for c in state.best],
        corrections=[c.iteration for c in state.corrections],
        versions=[*state.history, cfg.spec_version],
        proposals=[proposal_view(p) for p in state.proposals],
        cost_map=CostMapView.model_validate(cost_map, strict=False) if cost_map else None,
    )


def proposal_view(p: ls.Proposed) -> ProposalView:
    return ProposalView(
        proposal_id=p.proposal_id,
        iteration=p.iteration,
        rule=dict(p.rule),
        weight=p.weight,
        cells=p.cells,
        status=p.status,  # type: ignore[arg-type]
        spec_version=p.spec_version,
    )


NAMED = 4
"""How many rules a note about a dropped or outvoted answer names before "and N more"."""


def _names(state: ls.SessionState, iteration: int, constraints: list[ConstraintInfo], lp: FeasibleSetLP | None) -> str:
    """The rules answer ``iteration`` and the answers that outweighed it disagree on, by name
    (:func:`~shared.learning.disputed.disputed`): at most :data:`NAMED`, then "and N more"."""
    _, a, _, _ = state.answered[iteration - 1]
    if a.result.phi.size != len(constraints):  # the corrections strategy: its paths are on the cost map
        return "the cells and motions of the cost map"
    names = list(dict.fromkeys(constraints[i].rule_name for i in disputed(state, iteration, lp)))
    if not names:
        return "no rule (only their times differ)"
    shown = ", ".join(names[:NAMED])
    return shown if len(names) <= NAMED else f"{shown} and {len(names) - NAMED} more"


def notes(
    state: ls.SessionState,
    constraints: list[ConstraintInfo],
    dropped: list[int],
    said: dict[tuple[str, int], str] | None = None,
) -> list[str]:
    """Answers that no longer count, and why, in words: the rules they disagree on with the answers
    that outweighed them. ``said``: the rules named for each answer when it was first set aside
    (``("dropped" | "outvoted", iteration)``), kept by the caller so that a note's LPs run once."""
    said = {} if said is None else said
    cfg = state.config
    lps: list[FeasibleSetLP] = []  # one LP for every note (its solves are remembered), made when one is needed

    def names(kind: str, it: int) -> str:
        if (kind, it) not in said:
            if not lps and cfg.dim == len(constraints):  # not the cost map's cells
                lps.append(FeasibleSetLP(cfg.lower, cfg.upper))
            said[kind, it] = _names(state, it, constraints, lps[0] if lps else None)
        return said[kind, it]

    out = []
    for it in dropped:
        task = state.config.tasks[state.answered[it - 1][0]].task_id
        choice = state.answered[it - 1][3]
        out.append(
            f"The answer to iteration {it} (task {task}, {choice!r}) was dropped: it contradicts later answers about"
            f" {names('dropped', it)}."
        )
    for it in state.overruled:
        choice = state.answered[it - 1][3]
        out.append(
            f"The answer {choice!r} to iteration {it} was outvoted when the same paths were shown again; it and the"
            f" answers that outvoted it disagree about {names('outvoted', it)}."
        )
    return out


def session_summary(state: ls.SessionState) -> SessionSummary:
    cfg = state.config
    return SessionSummary(
        session_id=cfg.session_id,
        spec_id=cfg.spec_id,
        spec_version=cfg.spec_version,
        strategy=strategy_of(cfg),
        iteration=state.answers,
        budget=cfg.budget,
        done=state.done,
        state=state.lifecycle,
        accepted_version=state.accepted.version if state.accepted is not None else None,
        tasks=len(cfg.tasks),
    )
