"""One typed config for every parameter of LEGS-POMDP (paper section 3).

The paper gives the equations but few numbers; where it is silent the default is ours and the
docstring of each field group says why. Every result prints the config it used (`to_dict`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


@dataclass(frozen=True)
class VisionConfig:
    """Fan-shaped sensor, Eq. 4. Distances in metres, angles in degrees.

    A 90-degree field of view and a 4 m range are a Spot body camera after segmentation;
    r0 is the range where detection is most reliable.
    """

    fov_deg: float = 90.0
    max_range: float = 4.0
    r0: float = 2.0
    sigma_theta_deg: float = 30.0
    sigma_r: float = 1.5
    p_max: float = 0.95  # detection probability at the fan's sweet spot
    false_positive: float = 0.01  # detection on an empty visible cell
    confusion: float = 0.05  # the detector fires on an object of another category with this x P_v
    expected_lookalikes: float = 1.0  # look-alikes of the target expected in a scene, before looking


@dataclass(frozen=True)
class GestureConfig:
    """Pointing cone, Eq. 6. sigma_g = max(sigma_min, spread_scale * spread of the vectors)."""

    sigma_min_deg: float = 15.0  # the paper's fixed single-vector opening (Table 1) as the floor
    spread_scale: float = 1.0
    single_vector_opening_deg: float = 15.0  # paper, Table 1: opening for single-vector cones


@dataclass(frozen=True)
class LanguageConfig:
    """Similarity to likelihood, Eq. 5: P_l = eps_minus + (eps_plus - eps_minus) * kappa.

    Cells with no candidate object get `background_kappa`: a grounder that saw the scene would
    likely have marked the target had it stood there, so an unmarked cell scores like a poor match
    (MiniLM gives unrelated phrases about 0.2).
    """

    eps_minus: float = 0.1
    eps_plus: float = 0.9
    background_kappa: float = 0.2
    # kappa applied at detection (SearchAgent.observe_look): a cell whose object nobody has seen
    # yet has an unknown verdict, halfway between a match and a mismatch
    unseen_kappa: float = 0.5


@dataclass(frozen=True)
class FusionConfig:
    """Modality weights of the log-linear fusion, Eq. 1."""

    w_v: float = 1.0
    w_g: float = 1.0
    w_l: float = 1.0


@dataclass(frozen=True)
class RewardConfig:
    """R(s, a) and gamma of section 3.1: sparse find reward, small step costs."""

    find_correct: float = 100.0
    find_wrong: float = -100.0
    move: float = -1.0
    look: float = -1.0
    gamma: float = 0.95


@dataclass(frozen=True)
class BeliefConfig:
    """Particle belief (`belief/particles.py`): N particles, resampled when the effective sample
    size falls below `ess_threshold` N; Augmented MCL's averaging rates for reinvigoration
    (Thrun et al. 2005, Table 8.3: 0 <= alpha_slow << alpha_fast), chosen for episodes of tens to
    hundreds of updates: w_slow remembers about 20 updates, w_fast about 2."""

    n_particles: int = 2000
    ess_threshold: float = 0.5
    alpha_slow: float = 0.05
    alpha_fast: float = 0.5


@dataclass(frozen=True)
class PlannerConfig:
    """Budgets and constants of the tree-search planners (PO-UCT, POMCP) and heuristics."""

    num_sims: int = 5000
    time_budget_s: float = 0.0  # > 0: plan for this long instead of num_sims
    max_depth: int = 10
    exploration: float = 100.0  # UCB1 constant c; rewards are in the +-100 range
    rollout_explore: float = 0.25  # share of uniform actions in rollouts; 1.0 = uniform rollouts
    find_min_belief: float = 0.2  # FIND is tried inside the tree only where it names this much belief
    tie_margin: float = 1.0  # PO-UCT/POMCP take the belief heuristic's action when within this of the best
    exhausted_mass: float = 0.05  # PO-UCT/POMCP name the likeliest cell once unlooked cells hold less
    candidate_belief: float = 0.05  # PO-UCT/POMCP FIND only once no unlooked cell holds this much
    confirm_object: float = 0.999  # PO-UCT/POMCP FIND a cell only once it holds an object this surely
    negative_to_heuristic: bool = True  # PO-UCT/POMCP follow the heuristic when the search sees only costs
    leaf_value: bool = False  # value states cut off by the horizon by their distance to the target
    max_nodes: int = 400_000
    heuristic_find_threshold: float = 0.5  # belief heuristic: find when the best cell in view has this
    seed: int = 0


@dataclass(frozen=True)
class HumanConfig:
    """The simulated instructor of the experiments (legs_core/sim/human.py). The defaults are the
    preregistered values of legs_core/experiments/preregistered.yaml, each with its source there
    (Tables 1 and 2 of the paper, or ours where the paper is silent)."""

    aim_sigma_deg: float = 11.3  # Rayleigh scale of the aim's error: the cone axis errs 14.4 deg on average
    vector_noise_deg: float = 6.0  # pose-estimation jitter of each skeleton vector
    wrist_height: float = 1.3  # metres, a standing adult pointing (the one home of this number)
    min_distance: int = 2  # cells between the person and the object pointed at
    max_distance: int = 6
    # the share of each utterance type: category only, with colour, with place, with both
    utterance_mix: tuple[float, float, float, float] = (0.25, 0.25, 0.25, 0.25)
    accuracy_none: float = 0.793  # Table 2, Set-of-Marks
    accuracy_attribute: float = 0.944
    accuracy_spatial: float = 0.957
    accuracy_both: float = 0.818
    kappa_match: float = 0.8  # the calibrated grounder's kappa for what the words fit (issue 18)
    kappa_other: float = 0.2  # ... and for what they do not
    near_cells: int = 2  # 'by the window': within this many cells of the landmark


@dataclass(frozen=True)
class LegsConfig:
    vision: VisionConfig = field(default_factory=VisionConfig)
    gesture: GestureConfig = field(default_factory=GestureConfig)
    language: LanguageConfig = field(default_factory=LanguageConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    belief: BeliefConfig = field(default_factory=BeliefConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    human: HumanConfig = field(default_factory=HumanConfig)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def replace(self, **overrides: dict[str, Any]) -> LegsConfig:
        """A copy with some fields of some groups changed: `cfg.replace(planner={"num_sims": 50})`."""
        groups = {}
        for name, values in overrides.items():
            group = getattr(self, name)
            groups[name] = dataclasses.replace(group, **values)
        return dataclasses.replace(self, **groups)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LegsConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown config group(s) {sorted(unknown)}; expected {sorted(known)}")
        cfg = cls()
        for name, values in data.items():
            group_fields = {f.name for f in dataclasses.fields(getattr(cfg, name))}
            bad = set(values) - group_fields
            if bad:
                raise ValueError(f"unknown field(s) {sorted(bad)} in config group '{name}'")
        return cfg.replace(**data)

    @classmethod
    def load(cls, path: str | Path) -> LegsConfig:
        return cls.from_dict(yaml.safe_load(Path(path).read_text()) or {})
