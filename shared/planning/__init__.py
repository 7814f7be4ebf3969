"""Shortest paths for weight vectors on a motion graph (thesis 3.1, 4.1), and the metrics."""

from shared.planning.dijkstra import InProcessPlanner
from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Pose, Task

__all__ = ["InProcessPlanner", "PlanResult", "Planner", "Pose", "Task"]
