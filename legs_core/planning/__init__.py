"""Planners behind one interface: Greedy, the belief heuristic, POMCP and PO-UCT."""

from .base import Planner, PlanningModel, PlanStats
from .greedy import Greedy
from .heuristic import BeliefHeuristic
from .pomcp import POMCP
from .pouct import POUCT

PLANNERS = {"greedy": Greedy, "heuristic": BeliefHeuristic, "pomcp": POMCP, "pouct": POUCT}


def make_planner(name: str, model: PlanningModel) -> Planner:
    """A fresh planner `name` (one of PLANNERS) for `model`."""
    try:
        return PLANNERS[name](model)  # type: ignore[no-any-return]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; expected one of {sorted(PLANNERS)}") from None


__all__ = [
    "PLANNERS",
    "POMCP",
    "POUCT",
    "BeliefHeuristic",
    "Greedy",
    "PlanStats",
    "Planner",
    "PlanningModel",
    "make_planner",
]
