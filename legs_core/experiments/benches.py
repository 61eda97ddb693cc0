"""`legs bench solvers | modality | entropy`: the paper's Tables 3 and 4, its figures and the
entropy ablation, rerun with our engine and reported beside the paper's numbers."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..agent import SearchAgent
from ..config import LegsConfig
from ..domain import pack_pose
from ..planning import PlanningModel
from ..sim.episode import detector_cells
from ..sim.human import CONDITIONS, instruct
from ..sim.scenarios import ENVIRONMENTS, SOLVER_ENVIRONMENT, EnvironmentSpec, entropy_scene, generate
from ..world import World, load_scene
from . import report
from .runner import EXECUTORS, TrialSpec, execute, streams, trial_seed

PREREGISTERED = Path(__file__).with_name("preregistered.yaml")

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


def _environments(run: Run, specs: dict[str, EnvironmentSpec]) -> dict[str, Callable[[int], World]]:
    """Scene makers per environment name, given a trial's seed: the generators (drawing from the
    trial's scene stream), or the user's one scene."""
    if run.scene is not None:
        scene = run.scene
        return {scene.name: lambda seed: scene}

    def maker(spec: EnvironmentSpec) -> Callable[[int], World]:
        return lambda seed: generate(spec, streams(seed).scene, run.config.vision)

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
            world = make(seed)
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
    particles = [r for r in rows if r["belief"] == "particles"]
    by_solver = [{**r, "config": f"{r['belief']} {r['solver']}"} for r in rows]
    claims = [
        *(_claim(histogram, "solver", name, "pouct", ["trial"]) for name in ("heuristic", "greedy")),
        _claim(particles, "solver", "pomcp", "pouct", ["trial"]),
        *(
            _claim(by_solver, "config", f"particles {name}", f"histogram {name}", ["trial"])
            for name in ("heuristic", "greedy", "pouct")
        ),
    ]
    steps = {k: float(np.mean([r["steps"] for r in v])) for k, v in groups.items()}
    aims = [
        _aim("PO-UCT (histogram) >= 0.96", success[("histogram", "pouct")], 0.96),
        _aim("PO-UCT (particles, <= 2,000 particles) >= 0.90", success[("particles", "pouct")], 0.90),
        _aim("POMCP >= 0.80", success[("particles", "pomcp")], 0.80),
        (
            f"PO-UCT (histogram) in fewer steps than the paper's 125: {steps[('histogram', 'pouct')]:.1f}",
            steps[("histogram", "pouct")] < 125.0,
        ),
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
        claims,
        run,
        aims,
    )
    return text, rows


REFERENCE_STEP_TIME_S = 0.02  # about what our PO-UCT takes for Table 3's 5,000 simulations


def solvers_reference(
    run: Run, step_time_s: float = REFERENCE_STEP_TIME_S
) -> tuple[str, list[dict[str, Any]]]:
    """Table 3's histogram PO-UCT row beside pomdp_py's POUCT on the LEGS domain and the same
    scenes (legs_core.reference.pomdp_py_legs): at the same simulations per step with our rollout
    and with pomdp_py's uniform one, and at equal time per step. Runs in this process."""
    from ..reference import load_pomdp_py_legs

    load_pomdp_py_legs().register_planners()
    ((env_name, make),) = _environments(run, {SOLVER_ENVIRONMENT.name: SOLVER_ENVIRONMENT}).items()
    sims, timed = f"{run.config.planner.num_sims} sims", f"{step_time_s:g} s"
    budgets = {sims: run.config, timed: run.config.replace(planner={"time_budget_s": step_time_s})}
    rows_spec = [
        ("pouct", sims),
        ("pomdp_py", sims),
        ("pomdp_py_uniform", sims),
        ("pouct", timed),
        ("pomdp_py", timed),
    ]
    specs = []
    for t in range(run.trials):
        seed = trial_seed(run.seed, {"environment": env_name}, t)  # Table 3's scenes
        world = make(seed).to_dict()
        for solver, budget in rows_spec:
            group = {"environment": env_name, "belief": "histogram", "solver": solver, "budget": budget}
            config = budgets[budget].to_dict()
            specs.append(
                TrialSpec(
                    group,
                    t,
                    seed,
                    world,
                    config,
                    solver,
                    "histogram",
                    max_steps=_max_steps(run, env_name, 400),
                )
            )
    rows = execute(specs, 1, "local")
    groups = report.group_rows(rows, ["solver", "budget"])
    body = [
        [solver, budget, *_cells(groups[(solver, budget)]), _wilson(groups[(solver, budget)])]
        for solver, budget in rows_spec
    ]
    at = {b: [r for r in rows if r["budget"] == b] for b in budgets}
    mean = {k: report.estimate([r["success"] for r in g]).mean for k, g in groups.items()}
    checks = [
        (
            f"Same {sims} per step, same rollout: each success within the other's 95% interval: "
            + _paired(at[sims], "pomdp_py", ["pouct"], "solver", ["trial"]),
            _within_each_other(groups[("pouct", sims)], groups[("pomdp_py", sims)]),
        ),
        (
            f"Equal time ({timed} per step): our success >= pomdp_py's with our rollout: "
            + _paired(at[timed], "pomdp_py", ["pouct"], "solver", ["trial"]),
            mean[("pouct", timed)] >= mean[("pomdp_py", timed)],
        ),
        (
            "The rollout policy is worth something (pomdp_py, our rollout over its uniform one): "
            + _paired(at[sims], "pomdp_py_uniform", ["pomdp_py"], "solver", ["trial"]),
            mean[("pomdp_py", sims)] > mean[("pomdp_py_uniform", sims)],
        ),
    ]
    text = _report_text(
        "Table 3's PO-UCT row against pomdp_py's POUCT on the LEGS domain",
        f"Environment `{env_name}`, histogram belief, {run.trials} trials per row on Table 3's scenes "
        f"(seed {run.seed}). pomdp_py 'uniform' is its RandomRollout; the others use our rollout.",
        ["Solver", "Budget per step", "Success", "Steps", "Time [s]", "Success 95% (Wilson)"],
        body,
        [],
        run,
        aims=checks,  # ours, not the paper's: ticked as each says, not by a paired interval
    )
    return text, rows


def _wilson(rows: list[dict[str, Any]]) -> str:
    low, high = _wilson_interval(rows)
    return f"[{low:.3f}, {high:.3f}]"


def _wilson_interval(rows: list[dict[str, Any]]) -> tuple[float, float]:
    """The 95% Wilson score interval of the success rate (sound at 0 and 1, unlike mean +- 1.96 se)."""
    from scipy.stats import binomtest

    ci = binomtest(sum(bool(r["success"]) for r in rows), len(rows)).proportion_ci(0.95, "wilson")
    return float(ci.low), float(ci.high)


def _within_each_other(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Each group's success rate lies inside the other's 95% Wilson interval."""
    mean_a, mean_b = (float(np.mean([r["success"] for r in g])) for g in (a, b))
    (lo_a, hi_a), (lo_b, hi_b) = _wilson_interval(a), _wilson_interval(b)
    return lo_b <= mean_a <= hi_b and lo_a <= mean_b <= hi_a


def modality(run: Run) -> tuple[str, list[dict[str, Any]]]:
    """Table 4: PO-UCT over the environments and the seven instruction conditions."""
    specs = []
    for env_name, make in _environments(run, ENVIRONMENTS).items():
        for t in range(run.trials):
            seed = trial_seed(run.seed, {"environment": env_name}, t)
            world = make(seed)
            for condition in CONDITIONS:
                group = {"environment": env_name, "condition": condition}
                # one human per scene across the conditions (sim.human: common random numbers)
                instruction = instruct(world, condition, streams(seed).human, run.config)
                extra = {
                    "utterance": instruction.utterance or "",
                    "utterance_type": instruction.utterance_type or "",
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
        ("conflicted", "wrong_gesture"),
        ("conflicted", "wrong_language"),
        ("wrong_gesture", "none"),
        ("wrong_language", "none"),
        ("none", "gesture"),
        ("none", "language"),
        ("gesture", "multimodal"),
        ("language", "multimodal"),
    ]
    claims = [
        _claim(rows, "condition", lower, higher, ["environment", "trial"]) for lower, higher in orderings
    ]
    steps = {c: float(np.mean([r["steps"] for r in by_condition[(c,)]])) for c in CONDITIONS}
    aims = [
        _aim("multimodal >= 0.90 over the five environments", success["multimodal"], 0.90),
        (
            f"multimodal in fewer steps than the paper's 76.8: {steps['multimodal']:.1f}",
            steps["multimodal"] < 76.8,
        ),
    ]
    per_env = _per_environment_table(rows)
    text = (
        _report_text(
            "Table 4: instruction conditions (PO-UCT, histogram belief)",
            f"{run.trials} trials per condition and environment, seed {run.seed}. The simulated human "
            "is the preregistered one (`legs_core/experiments/preregistered.yaml`), calibrated to "
            f"Tables 1 and 2; its cone's axis missed the object pointed at by {np.mean(errors):.1f} deg "
            "on average here (the calibration input: Table 1's 14.4)."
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
            claims,
            run,
            aims,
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
    """Entropy reduction per modality: the human's input once, then 10 LOOKs without moving
    (section 4.3's ablation)."""
    world = run.scene or entropy_scene()
    cfg = run.config
    model = PlanningModel.build(world.static_view(), cfg)
    pose = pack_pose(world, world.robot)
    assert world.target is not None
    sought, confusers = detector_cells(world, world.object(world.target).category)
    rows = []
    for name, condition in ENTROPY_CONDITIONS.items():
        for t in range(run.trials):
            draws = streams(trial_seed(run.seed, {"scene": world.name}, t))  # one human per trial
            instruction = None if condition is None else instruct(world, condition, draws.human, cfg)
            agent = SearchAgent(model, "histogram", planner=None)
            curve = [agent.snapshot().entropy]
            if instruction is not None:
                agent.observe_human(**instruction.likelihoods(model.world, cfg))
            for _ in range(10):
                seen = model.sensor.sample(pose, sought, draws.sensor, confusers).detections
                agent.observe_look(pose, seen, instruction.kappa_at(world, seen) if instruction else None)
                curve.append(agent.snapshot().entropy)
            reduction = 100 * (curve[0] - curve[-1]) / curve[0]
            rows.append({"modality": name, "trial": t, "reduction_pct": reduction, "entropy_curve": curve})
    groups = report.group_rows(rows, ["modality"])
    body = [
        [m, str(report.estimate([r["reduction_pct"] for r in groups[(m,)]])), f"{PAPER_ENTROPY[m]:g}"]
        for m in ENTROPY_CONDITIONS
    ]
    claims = [
        _claim(rows, "modality", lower, higher, ["trial"], "reduction_pct")
        for lower, higher in (
            ("vision", "language"),
            ("language", "gesture"),
            ("gesture", "gesture+language"),
        )
    ]
    text = (
        _report_text(
            "Entropy ablation: entropy reduction [%] after the input and 10 LOOKs, no moves",
            f"Scene `{world.name}` ({len(world.objects)} objects, {len(world.lookalikes(world.target))} of "
            f"them identical {world.object(world.target).category}s), {run.trials} trials per modality, "
            f"seed {run.seed}. The human's input (the preregistered human) comes once, before the first "
            "LOOK; the detector fires on the task's category. Words about colour reach the belief "
            "through the objects the LOOKs detect, place words through the room's landmarks.",
            ["Modality", "Entropy reduction [%]", "Paper [%]"],
            body,
            claims,
            run,
        )
        + "\n\n![entropy](entropy_curves.png)\n"
    )
    _figure_entropy(run.out, rows)
    return text, rows


BENCHES = {"solvers": (solvers, 100, 10), "modality": (modality, 10, 2), "entropy": (entropy_ablation, 20, 3)}
SEED_GROUPS = {"solvers": ["belief", "solver"], "modality": ["condition"]}  # reported per seed


def _bench(name: str) -> tuple[Callable[[Run], tuple[str, list[dict[str, Any]]]], int, int]:
    if name in BENCHES:
        return BENCHES[name]
    from . import sweeps

    return sweeps.BENCHES[name]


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


def _claim(
    rows: list[dict[str, Any]],
    key: str,
    lower: str,
    higher: str,
    pair_by: Sequence[str],
    value: str = "success",
) -> tuple[str, bool]:
    """A claim of the paper that `higher` beats `lower`: the paired difference of `value` and its
    95% interval, ticked only when the interval lies above 0."""
    d = report.paired_difference(rows, key, lower, higher, pair_by, value)
    held = d.n > 1 and d.mean - d.half_width > 0
    verdict = "holds" if held else "not shown at this count" if d.mean > 0 else "not met"
    return f"{higher} > {lower}: {d.mean:+.3f} ± {d.half_width:.3f} (paired over {d.n}): {verdict}", held


def _aim(text: str, value: float, target: float) -> tuple[str, bool]:
    """One of our aims: a figure against a target."""
    return f"{text}: {value:.3f}{'' if value >= target else ' (not met)'}", value >= target


def _report_text(
    title: str,
    intro: str,
    header: list[str],
    body: list[list[Any]],
    claims: list[tuple[str, bool]],
    run: Run,
    aims: list[tuple[str, bool]] | None = None,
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
        "Each claim with our paired difference and its 95% interval; ticked only when the interval "
        "excludes 0.",
        "",
    ]
    lines += [f"- [{'x' if ok else ' '}] {claim}" for claim, ok in claims]
    if aims:
        lines += ["", "## Our aims", ""] + [f"- [{'x' if ok else ' '}] {aim}" for aim, ok in aims]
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
    bench, default_trials, quick_trials = _bench(name)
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
    if name in SEED_GROUPS:
        parser.add_argument("--seeds", type=int, default=1, help="rerun at seeds seed+1.. and report each")
    if name == "solvers":
        _reference_options(parser)
    args = parser.parse_args(argv)
    if getattr(args, "reference", None):
        _check_reference(parser, args)
    config = bench_config(args.config)
    if args.quick:
        config = config.replace(planner={"num_sims": 300})
    trials = args.trials or (quick_trials if args.quick else default_trials)
    scene = load_scene(args.scene) if args.scene else None
    if scene is not None and scene.target is None:
        parser.error(f"scene {scene.name!r} names no target; a sweep needs one")
    out = report.results_dir(Path(args.out), name)
    run = Run(trials, args.seed, args.workers, args.executor, args.address, out, config, scene)
    if getattr(args, "reference", None):
        bench = partial(solvers_reference, step_time_s=args.ref_step_time)
    text, rows = bench(run)
    if getattr(args, "seeds", 1) > 1:
        text, rows = _other_seeds(bench, run, args.seeds, SEED_GROUPS[name], text, rows)
    report.write_results(out, text, rows, config.to_dict())
    print(text.split("## The paper's claims")[0])
    print(f"results in {out}", file=sys.stderr)
    return 0


def _other_seeds(
    bench: Callable[[Run], tuple[str, list[dict[str, Any]]]],
    run: Run,
    seeds: int,
    keys: list[str],
    text: str,
    rows: list[dict[str, Any]],
) -> tuple[str, list[dict[str, Any]]]:
    """The bench again at seeds seed+1 .. seed+seeds-1 (new scenes, humans and noise), and a table
    of success per seed beside the first seed's report."""
    every = [{**r, "run_seed": run.seed} for r in rows]
    for k in range(1, seeds):
        again = dataclasses.replace(run, seed=run.seed + k, out=run.out / f"seed-{run.seed + k}")
        again.out.mkdir(parents=True, exist_ok=True)
        every += [{**r, "run_seed": again.seed} for r in bench(again)[1]]
    groups = report.group_rows(every, [*keys, "run_seed"])
    names = list(dict.fromkeys(tuple(str(r[k]) for k in keys) for r in rows))
    body = [
        [
            " ".join(g),
            *(
                f"{report.estimate([r['success'] for r in groups[(*g, str(run.seed + k))]]).mean:.3f}"
                for k in range(seeds)
            ),
        ]
        for g in names
    ]
    table = report.markdown_table(["Configuration", *(f"seed {run.seed + k}" for k in range(seeds))], body)
    return text + f"\n\n## Success at {seeds} seeds ({run.trials} trials each)\n\n" + table + "\n", every


def bench_config(overrides: str | None) -> LegsConfig:
    """The preregistered config (human and detector, `preregistered.yaml`) with a user's YAML
    overrides on top, group by group."""
    import yaml

    merged = yaml.safe_load(PREREGISTERED.read_text())
    for group, values in (yaml.safe_load(Path(overrides).read_text()) or {} if overrides else {}).items():
        merged[group] = {**merged.get(group, {}), **values}
    return LegsConfig.from_dict(merged)


def _reference_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--reference",
        choices=["pomdp_py"],
        default=None,
        help="run Table 3's PO-UCT row beside pomdp_py's POUCT on the LEGS domain (the bench extra)",
    )
    parser.add_argument(
        "--ref-step-time",
        type=float,
        default=REFERENCE_STEP_TIME_S,
        help=f"seconds per step for the equal-time rows of --reference ({REFERENCE_STEP_TIME_S:g})",
    )


def _check_reference(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """--reference runs its trials in this process, where the pomdp_py planners are registered."""
    from ..reference import ReferenceMissing, load_pomdp_py_legs

    if args.workers != 1 or args.executor != "local":
        parser.error("--reference runs in this process: leave out --workers and --executor")
    if args.ref_step_time <= 0:
        parser.error(f"--ref-step-time must be > 0 seconds, got {args.ref_step_time}")
    try:
        load_pomdp_py_legs()
    except ReferenceMissing as exc:
        parser.error(str(exc))
