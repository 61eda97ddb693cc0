"""`legs bench particles`: what a particle belief gives up against the exact histogram, by N.

For N in 100, 500, 2,000 and 10,000 particles:
- approximation: the total variation between the particle belief and the exact histogram after
  the same observations, mean over seeds. Each seed's sequence is the human-free search of a
  Table 3 room by histogram PO-UCT (its LOOKs, poses and detections), replayed to both beliefs;
- deprivation: the share of Table 3 episodes that end with no particle on the target's cell;
- search: Table 3's success and steps for particle PO-UCT and POMCP, on the same scenes as
  `legs bench solvers`.
It writes `report.md`, `trials.csv` / `trials.json` and `particles.png` (TV and success against N).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..agent import SearchAgent
from ..config import LegsConfig
from ..domain import Action, pack_pose
from ..planning import PlanningModel
from ..sim.episode import detector_cells
from ..sim.scenarios import SOLVER_ENVIRONMENT, generate
from . import report
from .benches import bench_config
from .runner import TrialSpec, execute, streams, trial_seed

COUNTS = (100, 500, 2000, 10_000)
PLANNERS = ("pouct", "pomcp")


def looks_of_a_search(world_seed: int, config: LegsConfig, max_steps: int) -> tuple[Any, list[Any]]:
    """A Table 3 room and the (pose, detections) of every LOOK histogram PO-UCT takes in it."""
    draws = streams(world_seed)
    world = generate(SOLVER_ENVIRONMENT, draws.scene, config.vision)
    model = PlanningModel.build(world.static_view(), config)
    agent = SearchAgent(model, "histogram", "pouct", draws.agent)
    sought, confusers = detector_cells(world, world.object(world.target or "").category)
    pose, looks = pack_pose(world, world.robot), []
    for _ in range(max_steps):
        action = agent.plan(pose)
        observation = None
        if action.is_move:
            pose = int(model.next_pose[pose, action])
        elif action == Action.LOOK:
            seen = model.sensor.sample(pose, sought, draws.sensor, confusers).detections
            observation = agent.observe_look(pose, seen)
            looks.append(observation)
        else:
            break
        agent.update(action, observation)
    return model, looks


def total_variation_rows(config: LegsConfig, seeds: int, counts: tuple[int, ...]) -> list[dict[str, Any]]:
    """TV(particles, histogram) after each seed's LOOKs, for every N."""
    rows = []
    for seed in range(seeds):
        model, looks = looks_of_a_search(
            trial_seed(0, {"tv": "scene"}, seed), config, SOLVER_ENVIRONMENT.max_steps
        )
        exact = SearchAgent(model, "histogram", planner=None)
        for obs in looks:
            exact.observe_look(obs.pose, obs.detections)
        for n in counts:
            m = PlanningModel.build(
                model.world, config.replace(belief={"n_particles": n}), sensor=model.sensor
            )
            approx = SearchAgent(m, "particles", planner=None, rng=np.random.default_rng(seed))
            for obs in looks:
                approx.observe_look(obs.pose, obs.detections)
            p, q = approx.snapshot().probabilities, exact.snapshot().probabilities
            rows.append(
                {
                    "kind": "tv",
                    "n_particles": n,
                    "seed": seed,
                    "looks": len(looks),
                    "tv": 0.5 * float(np.abs(p - q).sum()),
                }
            )
    return rows


def search_specs(config: LegsConfig, trials: int, seed: int, counts: tuple[int, ...]) -> list[TrialSpec]:
    """Table 3's particle rows at each N, on the scenes `legs bench solvers` uses."""
    specs = []
    for n in counts:
        cfg = config.replace(belief={"n_particles": n}).to_dict()
        for planner in PLANNERS:
            for t in range(trials):
                scene_seed = trial_seed(seed, {"environment": SOLVER_ENVIRONMENT.name}, t)
                world = generate(SOLVER_ENVIRONMENT, streams(scene_seed).scene, config.vision)
                group = {"kind": "search", "n_particles": str(n), "solver": planner}
                specs.append(
                    TrialSpec(
                        group,
                        t,
                        scene_seed,
                        world.to_dict(),
                        cfg,
                        planner,
                        "particles",
                        None,
                        SOLVER_ENVIRONMENT.max_steps,
                        trace=True,
                    )
                )
    return specs


def run(
    config: LegsConfig, trials: int, seeds: int, seed: int, workers: int, counts: tuple[int, ...]
) -> list[dict[str, Any]]:
    print(f"total variation over {seeds} seeds ...", file=sys.stderr)
    rows = total_variation_rows(config, seeds, counts)
    search = execute(search_specs(config, trials, seed, counts), workers)
    for r in search:
        r["target_lost"] = r.pop("target_belief_trace")[-1] == 0.0
        r.pop("max_belief_trace")
    return rows + search


def report_text(rows: list[dict[str, Any]], counts: tuple[int, ...], config: LegsConfig) -> str:
    tv = report.group_rows([r for r in rows if r["kind"] == "tv"], ["n_particles"])
    search = report.group_rows([r for r in rows if r["kind"] == "search"], ["n_particles", "solver"])
    body = []
    for n in counts:
        cells = [str(report.estimate([r["tv"] for r in tv[(str(n),)]]))]
        for planner in PLANNERS:
            g = search[(str(n), planner)]
            cells += [
                str(report.estimate([r["success"] for r in g])),
                f"{np.mean([r['steps'] for r in g]):.1f}",
                f"{np.mean([r['target_lost'] for r in g]):.2f}",
            ]
        body.append([f"{n:,}", *cells])
    header = ["N", "TV to histogram"] + [
        f"{p} {k}" for p in ("PO-UCT", "POMCP") for k in ("success", "steps", "target lost")
    ]
    return "\n".join(
        [
            "# Particle beliefs against the exact histogram",
            "",
            f"Table 3's room (`{SOLVER_ENVIRONMENT.name}`), no human input. TV: mean ± 95% half-width "
            f"over {len(tv[(str(counts[0]),)])} replayed searches. Search: "
            f"{len(search[(str(counts[0]), 'pouct')])} episodes "
            "per cell; 'target lost' is the share of episodes that end with no particle (zero belief) on the "
            "target's cell. The paper: particle PO-UCT 0.45, POMCP 0.24 (Table 3).",
            "",
            report.markdown_table(header, body),
            "",
            "![particles](particles.png)",
            "",
            "## Config",
            "",
            "```json",
            config.to_json(),
            "```",
        ]
    )


def figure(out: Path, rows: list[dict[str, Any]], counts: tuple[int, ...]) -> None:
    plt = report.pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    tv = [[r["tv"] for r in rows if r["kind"] == "tv" and r["n_particles"] == n] for n in counts]
    left.errorbar(counts, [np.mean(v) for v in tv], yerr=[np.std(v) for v in tv], marker="o")
    left.set(
        xscale="log", xlabel="particles N", ylabel="total variation to the histogram", title="Approximation"
    )
    for planner in PLANNERS:
        success = [
            np.mean(
                [
                    r["success"]
                    for r in rows
                    if r["kind"] == "search" and r["n_particles"] == str(n) and r["solver"] == planner
                ]
            )
            for n in counts
        ]
        right.plot(counts, success, marker="o", label=planner)
    right.set(
        xscale="log", xlabel="particles N", ylabel="success rate", ylim=(0, 1.05), title="Table 3 search"
    )
    right.legend()
    fig.tight_layout()
    fig.savefig(out / "particles.png", dpi=120)
    plt.close(fig)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="legs bench particles", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--trials", type=int, default=None, help="Table 3 episodes per N and planner (30)")
    parser.add_argument("--seeds", type=int, default=None, help="replayed searches for the TV (10)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--counts", type=int, nargs="+", default=list(COUNTS))
    parser.add_argument("--quick", action="store_true", help="3 trials, 2 seeds, small budgets (CI)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")
    parser.add_argument("--config", default=None, help="a YAML file of config overrides")
    parser.add_argument("--out", default="results")
    args = parser.parse_args(argv)
    config = bench_config(args.config)
    if args.quick:
        config = config.replace(planner={"num_sims": 300})
    trials = args.trials or (3 if args.quick else 30)
    seeds = args.seeds or (2 if args.quick else 10)
    counts = tuple(args.counts)
    rows = run(config, trials, seeds, args.seed, args.workers, counts)
    out = report.results_dir(Path(args.out), "particles")
    text = report_text(rows, counts, config)
    report.write_results(out, text, rows, config.to_dict())
    figure(out, rows, counts)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(text.split("## Config")[0])
    print(f"results in {out}", file=sys.stderr)
    return 0
