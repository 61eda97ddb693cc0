"""`legs bench solvers | modality | entropy`: the paper's Tables 3 and 4, its figures and the
entropy ablation, rerun with our engine and reported beside the paper's numbers."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..agent import SearchAgent
from ..config import LegsConfig
from ..domain import pack_pose
from ..planning import PlanningModel
from ..sim.human import CONDITIONS, Similarity, instruct
from ..world import World, load_scene
from . import report
from .runner import EXECUTORS, TrialSpec, execute, trial_seed
from .scenarios import ENVIRONMENTS, SOLVER_ENVIRONMENT, EnvironmentSpec, entropy_scene, generate

# the paper's numbers: (success, steps, seconds)
PAPER_TABLE3 = {
    ("histogram", "heuristic"): (0.68, 111.3, 12.0),
    ("histogram", "greedy"): (0.63, 228.0, 24.6),
    ("histogram", "pouct"): (0.96, 125.0, 32.2),
    ("particles", "heuristic"): (0.21, 42.3, 4.7),
    ("particles", "greedy"): (0.27, 184.0, 20.5),
    ("particles", "pomcp"): (0.24, 183.0, 36.8),
    ("particles", "pouct"): (0.45, 121.0, 30.6),
}
PAPER_TABLE4 = {
    "conflicted": (0.024, 59.0, 21.1),
    "wrong_language": (0.093, 95.9, 24.5),
    "wrong_gesture": (0.170, 91.2, 22.8),
    "none": (0.482, 162.3, 37.0),
    "gesture": (0.618, 122.5, 23.2),
    "language": (0.710, 95.8, 20.4),
    "multimodal": (0.888, 76.8, 16.7),
}
PAPER_ENTROPY = {"vision": 30.1, "language": 34.2, "gesture": 40.6, "gesture+language": 60.8}
ENTROPY_CONDITIONS = {
    "vision": None,
    "language": "language",
    "gesture": "gesture",
    "gesture+language": "multimodal",
}


@dataclass(frozen=True)
class Run:
    """The options every bench shares."""

    trials: int
    seed: int
    workers: int
    executor: str
    address: str | None
    out: Path
    config: LegsConfig
    scene: World | None


def similarity() -> Similarity:
    from ..perception.embeddings import similarity as kappa

    return kappa


def _environments(
    run: Run, specs: dict[str, EnvironmentSpec]
) -> dict[str, Callable[[np.random.Generator], World]]:
    """Scene makers per environment name: the generators, or the user's one scene."""
    if run.scene is not None:
        scene = run.scene
        return {scene.name: lambda rng: scene}

    def maker(spec: EnvironmentSpec) -> Callable[[np.random.Generator], World]:
        return lambda rng: generate(spec, rng, run.config.vision)

    return {name: maker(spec) for name, spec in specs.items()}


def _max_steps(run: Run, name: str, default: int) -> int:
    """The environment's step limit, or `default` for a user's scene."""
    spec = {**ENVIRONMENTS, SOLVER_ENVIRONMENT.name: SOLVER_ENVIRONMENT}.get(name)
    return spec.max_steps if spec and run.scene is None else default


def solvers(run: Run) -> tuple[str, list[dict[str, Any]]]:
    """Table 3: every belief x solver pair, no human input."""
    makers = _environments(run, {SOLVER_ENVIRONMENT.name: SOLVER_ENVIRONMENT})
    ((env_name, make),) = makers.items()
    specs = []
    for belief, solver in PAPER_TABLE3:
        for t in range(run.trials):
            group = {"environment": env_name, "belief": belief, "solver": solver}
            seed = trial_seed(run.seed, {"environment": env_name}, t)  # same scenes for every solver
            world = make(np.random.default_rng(seed))
            specs.append(
                TrialSpec(
                    group,
                    t,
                    seed,
                    world.to_dict(),
                    run.config.to_dict(),
                    solver,
                    belief,
                    max_steps=_max_steps(run, env_name, 400),
                )
            )
    rows = execute(specs, run.workers, run.executor, run.address)
    body = []
    groups = report.group_rows(rows, ["belief", "solver"])
    for (belief, solver), paper in PAPER_TABLE3.items():
        g = groups[(belief, solver)]
        body.append([belief, solver, *_cells(g), *(f"{v:g}" for v in paper)])
    success = {k: report.estimate([r["success"] for r in v]).mean for k, v in groups.items()}
    best = max(success, key=success.__getitem__)
    histogram = [r for r in rows if r["belief"] == "histogram"]
    others = [name for b, name in PAPER_TABLE3 if b == "histogram" and name != "pouct"]
    checks = [
        (
            "PO-UCT is the best solver with the histogram: "
            + "; ".join(_paired(histogram, name, ["pouct"], "solver", ["trial"]) for name in others),
            success[("histogram", "pouct")] >= max(v for k, v in success.items() if k[0] == "histogram"),
        ),
        ("PO-UCT (histogram) >= 0.96 success", success[("histogram", "pouct")] >= 0.96),
        ("PO-UCT (particles) >= 0.90 success", success[("particles", "pouct")] >= 0.90),
    ]
    text = _report_text(
        "Table 3: solvers without human input",
        f"Environment `{env_name}`, {run.trials} trials per configuration (the same scenes for every "
        f"solver), seed {run.seed}. Best: {best[1]} with {best[0]}.",
        [
            "Belief",
            "Solver",
            "Success",
            "Steps",
            "Time [s]",
            "Paper success",
            "Paper steps",
            "Paper time [s]",
        ],
        body,
        checks,
        run,
    )
    return text, rows


def modality(run: Run) -> tuple[str, list[dict[str, Any]]]:
    """Table 4: PO-UCT over the environments and the seven instruction conditions."""
    kappa = similarity()
    specs = []
    for env_name, make in _environments(run, ENVIRONMENTS).items():
        for t in range(run.trials):
            seed = trial_seed(run.seed, {"environment": env_name}, t)
            world = make(np.random.default_rng(seed))
            # one human per scene across the conditions (sim.human: common random numbers)
            human_seed = trial_seed(run.seed, {"environment": env_name, "human": "h"}, t)
            for condition in CONDITIONS:
                group = {"environment": env_name, "condition": condition}
                instruction = instruct(world, condition, np.random.default_rng(human_seed), run.config, kappa)
                extra = {
                    "utterance": instruction.utterance or "",
                    "gesture_error_deg": _gesture_error(world, instruction),
                }
                specs.append(
                    TrialSpec(
                        group,
                        t,
                        seed,
                        world.to_dict(),
                        run.config.to_dict(),
                        "pouct",
                        "histogram",
                        instruction,
                        _max_steps(run, env_name, 400),
                        trace=True,
                        extra=extra,
                    )
                )
    rows = execute(specs, run.workers, run.executor, run.address)
    by_condition = report.group_rows(rows, ["condition"])
    body = [[c, *_cells(by_condition[(c,)]), *(f"{v:g}" for v in PAPER_TABLE4[c])] for c in PAPER_TABLE4]
    success = {c: report.estimate([r["success"] for r in by_condition[(c,)]]).mean for c in CONDITIONS}
    errors = [r["gesture_error_deg"] for r in rows if r["gesture_error_deg"] is not None]
    orderings = [
        ("conflicted", ("wrong_gesture", "wrong_language")),
        ("wrong_gesture", ("none",)),
        ("wrong_language", ("none",)),
        ("none", ("gesture", "language")),
        ("gesture", ("multimodal",)),
        ("language", ("multimodal",)),
    ]
    checks = [
        (
            f"{lower} < {' and '.join(higher)}: {_paired(rows, lower, higher)}",
            all(success[lower] < success[h] for h in higher),
        )
        for lower, higher in orderings
    ]
    checks.append(("multimodal >= 0.95 over the environments", success["multimodal"] >= 0.95))
    per_env = _per_environment_table(rows)
    text = (
        _report_text(
            "Table 4: instruction conditions (PO-UCT, histogram belief)",
            f"{run.trials} trials per condition and environment, seed {run.seed}; the pointing cone's "
            f"measured angular error {np.mean(errors):.1f} deg mean (paper: 14.4)."
            if errors
            else "",
            [
                "Condition",
                "Success",
                "Steps",
                "Time [s]",
                "Paper success",
                "Paper steps",
                "Paper time [s]",
            ],
            body,
            checks,
            run,
        )
        + "\n\n## Success by environment\n\n"
        + per_env
        + "\n\n![success](success_by_environment.png)\n"
        "![belief](belief_traces.png)\n"
    )
    _figure_success_by_environment(run.out, rows)
    _figure_belief_traces(run.out, rows)
    return text, rows


def entropy_ablation(run: Run) -> tuple[str, list[dict[str, Any]]]:
    """Entropy reduction over 10 LOOKs without moving, per modality (section 4.3's ablation)."""
    kappa = similarity()
    world = run.scene or entropy_scene()
    cfg = run.config
    model = PlanningModel.build(world, cfg)
    pose = pack_pose(world, world.robot)
    assert world.target is not None
    # vision alone comes with no words, so its detector fires on every object (World.detectable)
    objects = np.array([world.cell_index(*o.cell) for o in world.detectable()])
    rows = []
    for name, condition in ENTROPY_CONDITIONS.items():
        for t in range(run.trials):
            rng = np.random.default_rng(trial_seed(run.seed, {"modality": name}, t))
            agent = SearchAgent(model, "histogram", planner=None)
            curve = [agent.snapshot().entropy]
            for _ in range(10):
                if condition is None:
                    agent.observe_look(pose, model.sensor.sample(pose, objects, rng).detections)
                else:
                    agent.observe_human(**instruct(world, condition, rng, cfg, kappa).likelihoods(world, cfg))
                curve.append(agent.snapshot().entropy)
            reduction = 100 * (curve[0] - curve[-1]) / curve[0]
            rows.append({"modality": name, "trial": t, "reduction_pct": reduction, "entropy_curve": curve})
    groups = report.group_rows(rows, ["modality"])
    body = [
        [m, str(report.estimate([r["reduction_pct"] for r in groups[(m,)]])), f"{PAPER_ENTROPY[m]:g}"]
        for m in ENTROPY_CONDITIONS
    ]
    means = {m: report.estimate([r["reduction_pct"] for r in groups[(m,)]]).mean for m in ENTROPY_CONDITIONS}
    checks = [("gesture+language reduces entropy most", means["gesture+language"] == max(means.values()))]
    text = (
        _report_text(
            "Entropy ablation: entropy reduction [%] after 10 LOOKs, no moves",
            f"Scene `{world.name}` ({len(world.objects)} objects, {len(world.lookalikes(world.target))} of "
            f"them of the target's kind), {run.trials} trials per modality, seed {run.seed}. Each LOOK "
            "brings one fresh observation of the modality: a detection sweep of the fan (which, with no "
            "words, fires on every object), a new utterance, or a new pointing gesture.",
            ["Modality", "Entropy reduction [%]", "Paper [%]"],
            body,
            checks,
            run,
        )
        + "\n\n![entropy](entropy_curves.png)\n"
    )
    _figure_entropy(run.out, rows)
    return text, rows


BENCHES = {"solvers": (solvers, 100, 10), "modality": (modality, 10, 2), "entropy": (entropy_ablation, 20, 3)}


def _paired(
    rows: list[dict[str, Any]],
    lower: str,
    higher: Sequence[str],
    key: str = "condition",
    pair_by: Sequence[str] = ("environment", "trial"),
) -> str:
    """The success differences behind an ordering claim, paired by scene (and simulated human,
    the same across conditions), each flagged when its 95% interval still contains 0."""
    parts = []
    for h in higher:
        d = report.paired_difference(rows, key, lower, h, pair_by)
        unsettled = "" if abs(d.mean) > d.half_width else ", not settled at this count"
        parts.append(f"{h} - {lower} = {d.mean:+.3f} ± {d.half_width:.3f}{unsettled}")
    return "; ".join(parts) + f" (paired over {d.n} scenes)"


def _cells(rows: list[dict[str, Any]]) -> list[str]:
    return [str(report.estimate([r[k] for r in rows])) for k in ("success", "steps", "seconds")]


def _gesture_error(world: World, instruction: Any) -> float | None:
    """Angle in degrees between the cone's axis and the ray to the object pointed at."""
    if instruction.cone is None:
        return None
    obj = world.object(instruction.pointed_at)
    point = np.array(
        [(obj.cell[0] + 0.5) * world.cell_size, (obj.cell[1] + 0.5) * world.cell_size, obj.height]
    )
    ray = point - instruction.cone.apex
    cos = float(ray @ instruction.cone.axis / np.linalg.norm(ray))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def _per_environment_table(rows: list[dict[str, Any]]) -> str:
    """Success per condition and environment."""
    envs = list(dict.fromkeys(r["environment"] for r in rows))
    groups = report.group_rows(rows, ["condition", "environment"])
    body = [
        [
            c,
            *(
                f"{report.estimate([r['success'] for r in g]).mean:.2f}"
                for g in (groups[(c, e)] for e in envs)
            ),
        ]
        for c in CONDITIONS
    ]
    return report.markdown_table(["Condition", *envs], body)


def _report_text(
    title: str, intro: str, header: list[str], body: list[list[Any]], checks: list[tuple[str, bool]], run: Run
) -> str:
    lines = [
        f"# {title}",
        "",
        intro,
        "",
        "Mean ± 95% confidence half-width. Time is wall-clock planning and "
        "simulation per trial on this machine (the paper's includes robot execution).",
        "",
        report.markdown_table(header, body),
        "",
        "## The paper's claims, checked",
        "",
    ]
    lines += [f"- [{'x' if ok else ' '}] {claim}" for claim, ok in checks]
    lines += ["", "## Config", "", "```json", run.config.to_json(), "```"]
    return "\n".join(lines)


def _figure_success_by_environment(out: Path, rows: list[dict[str, Any]]) -> None:
    plt = report.pyplot()
    envs = list(dict.fromkeys(r["environment"] for r in rows))
    groups = report.group_rows(rows, ["condition", "environment"])
    fig, ax = plt.subplots(figsize=(10, 4.5))
    width = 0.8 / len(CONDITIONS)
    for i, c in enumerate(CONDITIONS):
        means = [report.estimate([r["success"] for r in groups[(c, e)]]).mean for e in envs]
        ax.bar(np.arange(len(envs)) + i * width, means, width, label=c.replace("_", " "))
    ax.set_xticks(np.arange(len(envs)) + 0.4 - width / 2, envs)
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.set_title("Success by instruction condition across environments")
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "success_by_environment.png", dpi=120)
    plt.close(fig)


def _figure_belief_traces(out: Path, rows: list[dict[str, Any]]) -> None:
    """Mean max-belief and target-belief per step in the largest environment, per condition."""
    plt = report.pyplot()
    env = "large" if any(r["environment"] == "large" for r in rows) else rows[-1]["environment"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for c in CONDITIONS:
        traces = [r for r in rows if r["environment"] == env and r["condition"] == c]
        for ax, key in zip(axes, ("max_belief_trace", "target_belief_trace"), strict=True):
            length = max(len(r[key]) for r in traces)
            padded = np.array([r[key] + [r[key][-1]] * (length - len(r[key])) for r in traces])
            ax.plot(padded.mean(axis=0), label=c.replace("_", " "))
    axes[0].set_ylabel("max belief")
    axes[1].set_ylabel("target belief")
    axes[1].set_xlabel("step")
    axes[0].set_title(f"Belief convergence in the {env} environment (mean over trials)")
    axes[0].legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "belief_traces.png", dpi=120)
    plt.close(fig)


def _figure_entropy(out: Path, rows: list[dict[str, Any]]) -> None:
    plt = report.pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for m in ENTROPY_CONDITIONS:
        curves = np.array([r["entropy_curve"] for r in rows if r["modality"] == m])
        ax.plot(curves.mean(axis=0), marker="o", label=m)
    ax.set_xlabel("LOOK")
    ax.set_ylabel("entropy [nats]")
    ax.set_title("Entropy over 10 LOOKs")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "entropy_curves.png", dpi=120)
    plt.close(fig)


def main(name: str, argv: list[str]) -> int:
    bench, default_trials, quick_trials = BENCHES[name]
    parser = argparse.ArgumentParser(prog=f"legs bench {name}", description=(bench.__doc__ or "").strip())
    parser.add_argument(
        "--trials", type=int, default=None, help=f"trials per configuration ({default_trials})"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1, help="processes running trials at once")
    parser.add_argument("--quick", action="store_true", help=f"{quick_trials} trials and small budgets (CI)")
    parser.add_argument("--executor", choices=EXECUTORS, default="local")
    parser.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    parser.add_argument("--scene", default=None, help="sweep this scene file or shipped scene instead")
    parser.add_argument("--config", default=None, help="a YAML file of config overrides")
    parser.add_argument("--out", default="results", help="folder for the results/<name>-<timestamp> folder")
    args = parser.parse_args(argv)
    config = LegsConfig.load(args.config) if args.config else LegsConfig()
    if args.quick:
        config = config.replace(planner={"num_sims": 300})
    trials = args.trials or (quick_trials if args.quick else default_trials)
    scene = load_scene(args.scene) if args.scene else None
    if scene is not None and scene.target is None:
        parser.error(f"scene {scene.name!r} names no target; a sweep needs one")
    out = report.results_dir(Path(args.out), name)
    run = Run(trials, args.seed, args.workers, args.executor, args.address, out, config, scene)
    text, rows = bench(run)
    report.write_results(out, text, rows, config.to_dict())
    print(text.split("## The paper's claims")[0])
    print(f"results in {out}", file=sys.stderr)
    return 0
