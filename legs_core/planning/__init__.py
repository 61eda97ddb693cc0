"""Planners behind one interface: Greedy, the belief heuristic, POMCP and PO-UCT."""

from .base import Planner, PlanningModel, PlanStats
from .greedy import Greedy
from .heuristic import BeliefHeuristic
from .pomcp import POMCP
from .pouct import POUCT

PLANNERS = {"greedy": Greedy, "heuristic": BeliefHeuristic, "pomcp": POMCP, "pouct": POUCT}

__all__ = ["PLANNERS", "POMCP", "POUCT", "BeliefHeuristic", "Greedy", "PlanStats", "Planner", "PlanningModel"]
