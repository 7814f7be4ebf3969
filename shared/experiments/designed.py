"""The rules of the chapter 4-5 trials: designed along the trial's tasks, or the site's own near them.

A :class:`RuleSource` is a site's roadmap with either

* ``designed`` rules: for each trial, rules placed on or beside its tasks' corridors
  (:mod:`shared.experiments.corridors`), ``n`` penalty constraints for a chapter 4 trial (one per
  avoid zone, speed zone or one-way road, whose reward chapter 4 does not learn), the study's
  median specification of 21 rules for a chapter 5 session;
* the site's ``own`` rules (the bundled warehouse's sample specification, the depot's Nav2 masks
  and route graph): the ``n`` penalty constraints nearest the trial task's corridor for chapter 4,
  every constraint for chapter 5.

Violations are counted in edges (``mode="count"``, thesis 4.2.1: ``phi_i = |E(P) & E_i|``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.experiments.corridors import corridors, design_spec, nearest_constraints, rules_mix, study_mix
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.features import feature_matrix
from shared.rules.model import Spec
from shared.sites.site import Site

IntArray = npt.NDArray[np.int64]
SOURCES = ("designed", "own")
MIN_CORRIDOR = 8.0  # metres: a chapter 4 task is a transport task that can carry several rules
STUDY_RULES = 21  # the median specification of the study (Table 5.1)


@dataclass(frozen=True)
class Instance:
    """A trial's planner (its rules on the roadmap), the constraints it learns, and their share on the corridor."""

    planner: InProcessPlanner
    columns: IntArray
    on_corridor: float


@dataclass(frozen=True)
class RuleSource:
    """A site, its roadmap planner under the site's own rules (count mode) and its drivable tasks."""

    site_name: str
    site: Site
    planner: InProcessPlanner
    tasks: tuple[Task, ...]
    kind: str  # designed or own

    @property
    def name(self) -> str:
        return f"{self.site_name}, {'designed rules' if self.kind == 'designed' else 'its own rules'}"

    def transport_tasks(self) -> list[Task]:
        """Tasks whose corridor (fastest path) is at least :data:`MIN_CORRIDOR` m long."""
        ways = corridors(self.planner, list(self.tasks))
        return [w.task for w in ways if w.length >= MIN_CORRIDOR]

    def _planner(self, spec: Spec) -> InProcessPlanner:
        g = self.planner.graph
        return InProcessPlanner(g, feature_matrix(g, spec, mode="count"))

    def single_task(self, task: Task, n: int, rng: np.random.Generator) -> Instance:
        """Chapter 4: ``n`` penalty constraints for ``task`` (module docstring)."""
        way = corridors(self.planner, [task])
        if self.kind == "designed":
            mix = study_mix(n, road_constraints=1)
            spec = design_spec(self.planner, way, mix, rng, grid=self.site.grid, name="rule")
            planner = self._planner(spec)
            return Instance(planner, np.nonzero(planner.features.signs > 0)[0], 1.0)
        pens = np.nonzero(self.planner.features.signs > 0)[0]
        cols, share = nearest_constraints(self.planner, way[0], pens, min(n, pens.size), rng)
        return Instance(self.planner, cols, share)

    def multi_task(self, tasks: list[Task], rng: np.random.Generator) -> InProcessPlanner:
        """Chapter 5: the session's planner, every constraint of its specification."""
        if self.kind == "own":
            return self.planner
        mix = rules_mix(STUDY_RULES)
        ways = corridors(self.planner, tasks)
        return self._planner(design_spec(self.planner, ways, mix, rng, grid=self.site.grid, name="rule"))
