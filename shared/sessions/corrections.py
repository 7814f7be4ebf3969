"""The session application's side of the corrections strategy (thesis chapter 9): what differs
from a session that learns rule weights, on one :class:`~shared.sessions.service.SessionService`.

Views show a corrections session's paths in its rules' terms (evaluated once per change), its
report plans "after" on the learned cost map, its revision and accept write the learned penalty
areas as rules (:mod:`shared.sessions.cells`); robots assigned to the spec are planned on the
written version when it is announced.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from shared.contracts.revision import Revision, SessionReport
from shared.contracts.store import SpecVersionMsg
from shared.learning import session as ls
from shared.learning.corrections.fleet import FleetCorrections
from shared.sessions import cells
from shared.sessions.lifecycle import learned_by
from shared.sessions.ports import FloatArray

if TYPE_CHECKING:
    from shared.sessions.service import Runtime, SessionService


class CorrectionSessions:
    def __init__(self, service: SessionService) -> None:
        self.s = service

    def _strategy(self, rt: Runtime) -> FleetCorrections:
        strategy = rt.strategy
        assert isinstance(strategy, FleetCorrections)
        return strategy

    def shown(self, rt: Runtime) -> ls.SessionState:
        """The state as views show it: best and pending paths with their rules' features."""
        s = rt.state
        key = (s.answers, s.config.spec_version, s.pending.iteration if s.pending else 0)
        if rt.shown is None or rt.shown[0] != key:
            rt.shown = (key, cells.in_rules(s, self.s.planners.planner(s.config.spec_id, s.config.spec_version)))
        return rt.shown[1]

    def report(self, rt: Runtime, estimate: FloatArray) -> SessionReport:
        cfg = rt.state.config
        rules = self.s.planners.planner(cfg.spec_id, cfg.spec_version)
        return cells.corrections_report(rt.state, self.s._planner(cfg), rules, estimate)

    def revision(self, rt: Runtime) -> Revision:
        cfg = rt.state.config
        base = self.s.specs.version(cfg.spec_id, cfg.spec_version)
        conflicts = [int(x) for x in self._strategy(rt).learned(rt.state).dropped]
        zones = self._strategy(rt).zones(rt.state, self.s._planner(cfg))
        return cells.cost_map_revision(rt.state, self.s._constraints(cfg), base, zones, conflicts)

    def accept(self, rt: Runtime, author: str) -> SpecVersionMsg:
        """Write the learned penalty areas as a new version measured in metres (:mod:`shared.sessions.cells`);
        :class:`~shared.sessions.lifecycle.SessionLifecycle` logs the accept and says so."""
        cfg = rt.state.config
        base = self.s.specs.version(cfg.spec_id, cfg.spec_version)
        zones = self._strategy(rt).zones(rt.state, self.s._planner(cfg))
        geojson, weights = cells.revised_version(base, self.s._constraints(cfg), zones, cfg.session_id)
        return self.s.specs.write(
            cfg.spec_id,
            cfg.spec_version,
            geojson,
            weights=weights,
            lattice=base.lattice.model_copy(update={"features": "length"}),
            author=author,
            message=f"{learned_by(cfg.session_id)} {len(rt.state.corrections)} correction(s)",
        )
