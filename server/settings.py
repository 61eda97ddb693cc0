"""What the operator changes live in a session (besides the engine's config), and its checks."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from legs_core.agent import MODALITIES
from legs_core.belief import BELIEFS
from legs_core.planning import PLANNERS

LAYERS = ("belief", *MODALITIES)
CHOICES = {"solvers": sorted(PLANNERS), "beliefs": list(BELIEFS), "layers": list(LAYERS)}  # for the console
ENGINE = ("fusion", "planner")  # the parts of a change that go to LegsConfig


class SessionError(Exception):
    """A request the session cannot honour now (the message says why); the API answers 409."""


@dataclass
class LoopSettings:
    """What the operator changes live, besides the engine's config."""

    solver: str = "pouct"
    belief: str = "histogram"
    step_interval_s: float = 0.5  # at least this long between loop steps, so people can follow
    continuous: bool = False  # after FIND search again from the start, same input (kiosks, benchmarks)
    pause_after_find_s: float = 2.0  # continuous mode: how long a result stays up before the next episode
    reveal_target: bool = False  # show the true target (simulation only) to everyone
    layer: str = "belief"  # which map the 3D view shows: the fused belief or one modality
    use_embeddings: bool = True  # ground language with the embedding model when it is installed

    def changed(self, changes: dict[str, Any]) -> LoopSettings:
        """These settings with `changes` (loop settings only); ValueError naming a bad choice."""
        settings = replace(self, **changes)
        _check_choice("solver", settings.solver, sorted(PLANNERS))
        _check_choice("belief", settings.belief, BELIEFS)
        _check_choice("layer", settings.layer, LAYERS)
        return settings

    def rebuilds(self, other: LoopSettings) -> bool:
        """Whether going from `other` to these settings needs a new belief and planner."""
        return (self.solver, self.belief) != (other.solver, other.belief)


def _check_choice(name: str, value: str, allowed: Any) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: {value!r} is not one of {list(allowed)}")
