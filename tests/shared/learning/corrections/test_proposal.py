"""A correction the specification cannot explain proposes a rule over the cells it avoided (10.2)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from shared.errors import InvalidInput
from shared.learning.corrections.features import correction_features, planner_weights
from shared.learning.corrections.proposal import explained, propose_rule
from shared.learning.feasible import FeasibleSetLP
from shared.learning.feedback import HalfSpaces
from shared.learning.unified import Comparison, path_features
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from tests.shared.learning.floor import ACROSS, BLOCK, floor, spec

EPS = 0.01


def test_unexplained_correction_proposes_the_avoided_area_and_the_rule_explains_it() -> None:
    graph = floor()
    cf = correction_features(graph, 0.25)
    cplanner = InProcessPlanner(graph, cf.matrix())
    w_hidden = np.ones(cf.n_cells)
    inside = shapely.contains_xy(BLOCK, *cf.cost_map.centres().T)
    w_hidden[inside] = 10.0  # the operator avoids the block; the specification knows nothing of it
    q = cplanner.plan(ACROSS, planner_weights(w_hidden, np.ones(cf.n_motions)))

    f0 = feature_matrix(graph, spec())
    p = InProcessPlanner(graph, f0).plan(ACROSS, np.zeros(f0.dim))  # the fastest path, straight through
    lp = FeasibleSetLP(f0.lower, f0.upper)
    none = HalfSpaces(np.zeros((0, f0.dim)), np.zeros(0))

    def comparison(features: object) -> Comparison:
        pq, tq = path_features(features, graph.edge_duration, q.edges)  # type: ignore[arg-type]
        pp, tp = path_features(features, graph.edge_duration, p.edges)  # type: ignore[arg-type]
        return Comparison(pq, tq, pp, tp)

    assert q.travel_time > p.travel_time + EPS
    assert not explained(lp, none, [comparison(f0)], EPS)  # no rule touches either path: Q is just slower

    x_p = path_features(cf.matrix(), graph.edge_duration, p.edges)[0]
    proposal = propose_rule(cf, [(x_p, q.phi)], lam=0.5, eps=EPS)
    assert proposal is not None and proposal.sign == 1 and proposal.weight > 0
    phi_p, phi_q = cf.split(x_p)[0], cf.split(q.phi)[0]
    avoided = (phi_p >= 0.5 * cf.cost_map.cell_m) & (phi_q == 0) & inside  # P drove through, Q did not
    assert avoided.sum() >= 4
    assert shapely.contains_xy(proposal.polygon, *cf.cost_map.centres()[avoided].T).all()
    assert proposal.polygon.area < 4 * BLOCK.area  # a group of cells, not the whole floor

    rule = proposal.to_rule("proposed-1")
    f1 = feature_matrix(graph, spec(rule))
    lp1 = FeasibleSetLP(f1.lower, f1.upper)
    assert explained(lp1, HalfSpaces(np.zeros((0, f1.dim)), np.zeros(0)), [comparison(f1)], EPS)


def test_proposal_input_is_checked() -> None:
    cf = correction_features(floor(), 0.25)
    with pytest.raises(InvalidInput, match="corrections"):
        propose_rule(cf, [])
    same = np.zeros(cf.dim)
    assert propose_rule(cf, [(same, same)]) is None  # Q = P: no weights make Q cheaper
