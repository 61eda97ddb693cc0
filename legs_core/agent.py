"""The search agent: the belief, the models that score observations, and the planner, in one place.

This is pomdp_py's Agent role without its ceremony. Every loop that searches (the simulated
episode, the gymnasium environment, the benches and the server's session) drives one
`SearchAgent` through a few verbs, so the pipeline

    human evidence -> LOOK -> look-alike map -> fusion (Eq. 1) -> belief update (Eq. 3) -> plan

exists once (docs/architecture.md, "The agent"):

- `observe_human(gesture=..., language=...)`: per-modality log-likelihood maps of the person's
  pointing (Eq. 6) and words (Eq. 5), fused (Eq. 1) into the belief (Eq. 3);
- `observe_look(pose, detections, kappa)`: one LOOK's detected cells, scored by the fan sensor
  (Eq. 4) against the look-alike map, and the words' kappa for the objects detected (Eq. 5,
  applied once per cell: words about attributes reach the belief only through objects seen),
  fused and applied; returns the `VisionObservation` for `update`;
- `plan(pose)`: the planner's next action; `stats` says what the search did;
- `update(action, observation)`: tell the planner what happened (tree reuse, memory);
- `find(pose)`: the cell a FIND names;
- `replace_human(...)`: a new instruction in place of the last; `forget_plan()`: drop the tree;
- `reconfigure(...)`: new weights or budgets (a new model), another belief or planner: the belief
  is rebuilt from the evidence under the new weights and the planner starts without a tree;
- `snapshot()`: a frozen, typed `AgentState` for viewers and recordings.

The agent keeps each modality's evidence (the sum of its log-likelihood maps) so that a change of
weights shows at once. It sees only `model`: what the robot knows of the world.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .belief import Belief, entropy, make_belief, max_belief
from .domain import Action
from .observation import LookalikeMap, VisionObservation, fuse, language_loglik
from .planning import Planner, PlanningModel, PlanStats, make_planner

MODALITIES = ("vision", "gesture", "language")


@dataclass(frozen=True)
class AgentState:
    """What the agent believes now: the belief map, each modality's evidence, the last plan."""

    probabilities: np.ndarray  # (H, W) b(s_o), sums to one
    evidence: Mapping[str, np.ndarray]  # modality -> (H, W) summed log-likelihood so far
    entropy: float  # nats
    max_cell: int  # row-major index of the most likely cell
    max_belief: float
    plan: PlanStats = field(default_factory=PlanStats)


class SearchAgent:
    """One search: the belief over the target cell, the look-alike map, the evidence, the planner."""

    def __init__(
        self,
        model: PlanningModel,
        belief: str = "histogram",
        planner: str | None = "pouct",
        rng: np.random.Generator | None = None,
    ) -> None:
        self.model = model
        self.belief_kind, self.planner_name = belief, planner
        self._rng = rng if rng is not None else np.random.default_rng()
        self.belief: Belief = make_belief(belief, model.world, model.config, self._rng)
        self.planner: Planner | None = None if planner is None else make_planner(planner, model)
        if getattr(self.planner, "owns_belief", False) and belief != "particles":
            raise ValueError(f"{planner} keeps its belief as particles in its tree: use belief 'particles'")
        self.lookalikes = LookalikeMap(model.world, model.config.vision)
        self.evidence: dict[str, np.ndarray] = {}
        self._planned = False  # the planner has a tree grown for the belief as it was
        self._deferred: np.ndarray | None = None  # a LOOK's loglik that POMCP's tree applies first
        self._kappa: dict[int, float] = {}  # the words' kappa applied at each detected cell

    @property
    def stats(self) -> PlanStats:
        return self.planner.stats if self.planner is not None else PlanStats()

    def observe_human(self, **logliks: np.ndarray) -> None:
        """Pointing and / or words as log-likelihood maps (`gesture=`, `language=`): Eq. 1, Eq. 3.

        A planner that has planned starts again without a tree: its tree was grown for a belief
        that has changed."""
        unknown = set(logliks) - {"gesture", "language"}
        if unknown:
            raise ValueError(f"unknown human modality {sorted(unknown)}; expected gesture or language")
        if not logliks:
            return
        self._apply(logliks)
        if self._planned:
            self._new_planner()

    def replace_human(self, kappa: Mapping[int, float] | None = None, **logliks: np.ndarray) -> None:
        """Pointing and / or words that replace what the person showed or said before (a new
        instruction, not a second one): each given modality's evidence becomes `loglik`, and the
        belief is rebuilt from the evidence (as `reconfigure`); the planner starts without a tree.
        New words come with `kappa`, their score of the objects detected so far by cell: the old
        words' kappa at detection is forgotten and these apply instead (Eq. 5, as in `observe_look`)."""
        unknown = set(logliks) - {"gesture", "language"}
        if unknown:
            raise ValueError(f"unknown human modality {sorted(unknown)}; expected gesture or language")
        self.evidence.update(logliks)
        if kappa is not None:
            self._kappa = {}
            seen = self._language_at_detection(kappa)
            if seen is not None:
                self.evidence["language"] = seen + self.evidence.get("language", 0.0)
        self.reconfigure()

    def forget_plan(self) -> None:
        """Drop the planner's tree (its world moved on without it, e.g. a move that did not
        complete); the belief is left as it is."""
        if self.planner_name is not None:
            self._new_planner()

    def observe_look(
        self, pose: int, detections: Iterable[int], kappa: Mapping[int, float] | None = None
    ) -> VisionObservation:
        """One LOOK from packed `pose` that detected objects at `detections` (cell indices): Eq. 4
        against the look-alike map (which learns from it), then Eq. 1 and Eq. 3. `kappa` is the
        words' score of the objects detected, by cell: a cell's language likelihood (Eq. 5) then
        replaces the unseen cell's `unseen_kappa` (applied with the vision, `language` evidence)."""
        observation = VisionObservation(pose, frozenset(int(c) for c in detections))
        language = self._language_at_detection(kappa or {})
        if language is not None:
            self._apply({"language": language})
        loglik = self.model.sensor.loglik(observation, self.lookalikes)
        if getattr(self.planner, "owns_belief", False) and self._planned:
            self.evidence["vision"] = loglik + self.evidence.get("vision", 0.0)
            self._deferred = loglik  # POMCP: the tree's particles become the belief in `update`
        else:
            self._apply({"vision": loglik})
        return observation

    def plan(self, pose: int) -> Action:
        """The planner's action from packed `pose` under the current belief."""
        if self.planner is None:
            raise RuntimeError("this agent has no planner: build it with planner=<name>")
        self._planned = True
        return self.planner.plan(self.belief, pose, self.lookalikes)

    def update(self, action: Action, observation: VisionObservation | None = None) -> None:
        """Tell the planner the action taken and what followed (a VisionObservation after LOOK).

        With POMCP the LOOK's belief update happens here: the tree's particles for what was seen
        (`POMCP.update_belief`), or, when none explains it, the LOOK's likelihood (Eq. 4, 3)."""
        deferred, self._deferred = self._deferred, None
        if self.planner is None:
            return
        self.planner.update(action, observation, self.belief)
        if deferred is not None and not self.planner.update_belief(self.belief):  # type: ignore[attr-defined]
            self.belief.update(Action.LOOK, fuse(self.model.config.fusion, vision=deferred))

    def find(self, pose: int) -> int:
        """The cell FIND names from `pose`: the one in view with the most belief, -1 if none."""
        return self.model.find_target(self.belief.probabilities(), pose)

    def reconfigure(
        self, model: PlanningModel | None = None, belief: str | None = None, planner: str | None = None
    ) -> None:
        """New weights or budgets (`model` built from the new config on the same world), another
        belief or planner. The belief is rebuilt from the evidence fused under the (new) weights;
        the look-alike map is kept; the planner starts without a tree."""
        if model is not None:
            self.model = model
        self.belief_kind = belief or self.belief_kind
        self.planner_name = planner or self.planner_name
        self.belief = make_belief(self.belief_kind, self.model.world, self.model.config, self._rng)
        if self.evidence:
            self.belief.update(Action.LOOK, fuse(self.model.config.fusion, **self.evidence))
        if self.planner_name is not None:
            self._new_planner()

    def snapshot(self) -> AgentState:
        p = self.belief.probabilities()
        cell, best = max_belief(p)
        p.flags.writeable = False
        return AgentState(p, MappingProxyType(dict(self.evidence)), entropy(p), cell, best, self.stats)

    def _language_at_detection(self, kappa: Mapping[int, float]) -> np.ndarray | None:
        """The change in log P_l (Eq. 5) from the detected objects' kappa, against what each cell
        had: `unseen_kappa`, or its kappa from an earlier LOOK. None when nothing changes."""
        changed = {c: k for c, k in kappa.items() if self._kappa.get(c) != k}
        if not changed:
            return None
        lang = self.model.config.language
        before = np.array([self._kappa.get(c, lang.unseen_kappa) for c in changed])
        after = np.array(list(changed.values()))
        self._kappa.update(changed)
        delta = np.zeros(self.model.world.n_cells)
        delta[list(changed)] = language_loglik(after, lang) - language_loglik(before, lang)
        return delta.reshape(self.model.world.shape)

    def _apply(self, logliks: dict[str, np.ndarray]) -> None:
        for modality, loglik in logliks.items():
            self.evidence[modality] = loglik + self.evidence.get(modality, 0.0)
        self.belief.update(Action.LOOK, fuse(self.model.config.fusion, **logliks))

    def _new_planner(self) -> None:
        assert self.planner_name is not None
        self.planner = make_planner(self.planner_name, self.model)
        self._planned = False
