"""`legs bench speed`: PO-UCT simulations per second and belief-update time, against pomdp_py.

For each grid size the scene has one target, three identical distractors and 10% obstacles.
PO-UCT runs at depth 10 from a uniform belief on one core, after a warm-up that compiles it.
The belief update is timed two ways, both through `SearchAgent`: one histogram update given a
precomputed modality map, and the whole step with all three modalities (vision from a LOOK,
gesture cone, language kappa, Eq. 1 fusion, Eq. 3 update). With pomdp-py installed (the `bench`
extra), its Cython POUCT runs in the same process on its own multi-object-search domain at the
same size and depth, for the ratio, and on the LEGS domain itself
(`legs_core.reference.pomdp_py_legs`: the same T, O, R, action set and rollout), against our
PO-UCT at the same number of simulations from the same belief.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..agent import SearchAgent
from ..belief import HistogramBelief, uniform_prior
from ..config import LegsConfig
from ..domain import pack_pose
from ..observation import (
    cell_points,
    gesture_cone,
    gesture_loglik,
    kappa_map,
    language_loglik,
)
from ..planning import POUCT, PlanningModel
from ..sim.scenarios import generate, speed_environment

SIZES = (10, 20, 50)
DEPTH = 10


@dataclass
class SpeedRow:
    size: str
    pouct_sims_per_s: float
    update_us: float  # histogram update given the fused map, median
    update_all_modalities_us: float  # likelihoods of all three modalities + fusion + update, median
    pomdp_py_sims_per_s: float | None
    ratio: float | None
    # the LEGS domain on pomdp_py, and our PO-UCT at the same simulation count (best of a few)
    pomdp_py_legs_sims_per_s: float | None = None
    pouct_sims_per_s_at_legs_sims: float | None = None
    pomdp_py_legs_ratio: float | None = None


def pouct_rate(model: PlanningModel, sims: int) -> float:
    cfg = model.config.planner
    planner = POUCT(
        model, cfg.__class__(num_sims=sims, max_depth=DEPTH, max_nodes=sims + 10, exploration=cfg.exploration)
    )
    belief = HistogramBelief(uniform_prior(~model.world.obstacles))
    pose = pack_pose(model.world, model.world.robot)
    planner.plan(belief, pose)  # warm-up: compiles on first use
    planner.reset()
    planner.plan(belief, pose)
    return planner.stats.simulations / planner.stats.seconds


def update_times(model: PlanningModel, repeats: int = 2000) -> tuple[float, float]:
    """Median microseconds of (one agent update given a modality's map, a full three-modality step).

    The first is Eq. 3 through `SearchAgent.observe_human` with a precomputed language map; the
    second computes all three likelihoods (a LOOK against the look-alike map, the cone, kappa) and
    applies them: `observe_look`, then `observe_human` with the cone's and the words' maps."""
    world, cfg = model.world, model.config
    rng = np.random.default_rng(0)
    points = cell_points(world)
    wrist = np.array([world.width / 2, 0.5, 1.2]) * [world.cell_size, world.cell_size, 1.0]
    cone = gesture_cone(
        wrist,
        {
            "eye": np.array([0.2, 1.0, -0.3]),
            "shoulder": np.array([0.25, 1.0, -0.35]),
            "elbow": np.array([0.3, 1.0, -0.4]),
        },
        cfg.gesture,
    )
    kappa = kappa_map(world.shape, {world.cell_index(*o.cell): 0.9 for o in world.objects}, cfg.language)
    objects = np.array([world.cell_index(*o.cell) for o in world.objects])
    pose = pack_pose(world, world.robot)
    looks = [model.sensor.sample(pose, objects, rng).detections for _ in range(16)]
    agent = SearchAgent(model, "histogram", planner=None)
    language = language_loglik(kappa, cfg.language) * 1e-3  # weak, so the belief never collapses
    alone, full = [], []
    for i in range(repeats):
        t0 = time.perf_counter()
        agent.observe_human(language=language)
        t1 = time.perf_counter()
        agent.observe_look(pose, looks[i % len(looks)])
        agent.observe_human(
            gesture=gesture_loglik(cone, points, world.shape), language=language_loglik(kappa, cfg.language)
        )
        t2 = time.perf_counter()
        alone.append(t1 - t0)
        full.append(t2 - t1)
    return statistics.median(alone) * 1e6, statistics.median(full) * 1e6


def pomdp_py_rate(size: int, sims: int, seed: int = 0) -> float | None:
    """pomdp_py's POUCT on its own MOS domain (one target, 90-degree fan), or None if absent."""
    try:
        import pomdp_py
        from pomdp_py.problems.multi_object_search.example_worlds import random_world
        from pomdp_py.problems.multi_object_search.problem import MosOOPOMDP
    except ImportError:
        return None
    import random

    random.seed(seed)
    world, robot_char = random_world(size, size, 1, int(0.1 * size * size))
    sensor = "laser fov=90 min_range=1 max_range=4 angle_increment=0.5"
    problem = MosOOPOMDP(
        robot_char,
        grid_map=world,
        sensors={robot_char: sensor},
        sigma=0.01,
        epsilon=1.0,
        belief_rep="histogram",
        prior="uniform",
        agent_has_map=True,
    )
    planner = pomdp_py.POUCT(
        max_depth=DEPTH,
        discount_factor=0.95,
        num_sims=sims,
        exploration_const=1000,
        rollout_policy=problem.agent.policy_model,
    )
    start = time.perf_counter()
    planner.plan(problem.agent)
    return sims / (time.perf_counter() - start)


def pomdp_py_legs_rates(model: PlanningModel, sims: int, repeats: int = 3) -> tuple[float, float] | None:
    """(pomdp_py's POUCT, our PO-UCT) simulations per second on the LEGS domain, `sims` each from
    the same uniform belief at depth 10, best of `repeats` (the machine is shared); None without
    pomdp_py."""
    from ..reference import ReferenceMissing, load_pomdp_py_legs

    try:
        reference = load_pomdp_py_legs()
    except ReferenceMissing:
        return None
    theirs = max(reference.sims_per_second(model, sims, DEPTH) for _ in range(repeats))
    ours = max(pouct_rate(model, sims) for _ in range(repeats))
    return theirs, ours


def run(
    sizes: tuple[int, ...] = SIZES,
    sims: int = 100_000,
    ref_sims: int = 2000,
    compare: bool = True,
    legs_sims: int = 5000,
) -> dict[str, Any]:
    config = LegsConfig()
    rows = []
    for size in sizes:
        world = generate(speed_environment(size), np.random.default_rng(size), config.vision)
        model = PlanningModel.build(world, config)
        rate = pouct_rate(model, sims)
        alone, full = update_times(model)
        ref = pomdp_py_rate(size, ref_sims) if compare else None
        row = SpeedRow(f"{size}x{size}", rate, alone, full, ref, rate / ref if ref else None)
        legs = pomdp_py_legs_rates(model, legs_sims) if compare else None
        if legs is not None:
            row.pomdp_py_legs_sims_per_s, row.pouct_sims_per_s_at_legs_sims = legs
            row.pomdp_py_legs_ratio = legs[1] / legs[0]
        rows.append(row)
        print(
            f"  {size}x{size}: PO-UCT {rate:,.0f} sims/s, update {alone:.1f} us "
            f"(all modalities {full:.1f} us)"
            + (f", pomdp_py {ref:,.0f} sims/s, x{rate / ref:,.0f}" if ref else "")
            + (f"; LEGS domain: pomdp_py {legs[0]:,.0f} sims/s, x{legs[1] / legs[0]:,.1f}" if legs else ""),
            file=sys.stderr,
        )
    return {
        "depth": DEPTH,
        "sims": sims,
        "legs_sims": legs_sims,
        "rows": [asdict(r) for r in rows],
        "config": config.to_dict(),
    }


def main(argv: list[str]) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="legs bench speed", description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the figures as JSON on stdout")
    parser.add_argument("--sims", type=int, default=100_000, help="PO-UCT simulations per measurement")
    parser.add_argument("--ref-sims", type=int, default=2000, help="pomdp_py simulations per measurement")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument(
        "--legs-sims", type=int, default=5000, help="simulations per measurement on the LEGS domain"
    )
    parser.add_argument("--no-compare", action="store_true", help="skip pomdp_py even when installed")
    args = parser.parse_args(argv)
    result = run(tuple(args.sizes), args.sims, args.ref_sims, not args.no_compare, args.legs_sims)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"{'grid':>6} {'PO-UCT sims/s':>14} {'update us':>10} {'3-modal us':>11} "
            f"{'pomdp_py/s':>11} {'ratio':>7} {'LEGS pomdp_py/s':>16} {'LEGS ratio':>11}"
        )
        for r in result["rows"]:
            ref = f"{r['pomdp_py_sims_per_s']:,.0f}" if r["pomdp_py_sims_per_s"] else "-"
            ratio = f"{r['ratio']:,.0f}x" if r["ratio"] else "-"
            legs = f"{r['pomdp_py_legs_sims_per_s']:,.0f}" if r["pomdp_py_legs_sims_per_s"] else "-"
            legs_ratio = f"{r['pomdp_py_legs_ratio']:,.1f}x" if r["pomdp_py_legs_ratio"] else "-"
            print(
                f"{r['size']:>6} {r['pouct_sims_per_s']:>14,.0f} {r['update_us']:>10.1f} "
                f"{r['update_all_modalities_us']:>11.1f} {ref:>11} {ratio:>7} {legs:>16} {legs_ratio:>11}"
            )
        print("config:", json.dumps(result["config"]))
    return 0
