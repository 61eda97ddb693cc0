"""`legs bench ablation | sensitivity`: what each of PO-UCT's rules is worth, and how Table 4
moves with the human's pointing error and the grounder's accuracy.

- ablation: Table 3's rooms (no human input, histogram belief), PO-UCT with every rule, without
  each one (a config switch each), with uniform rollouts instead of the goal-directed one, and
  plain PO-UCT (no rule, uniform rollouts), each paired by scene against the full planner;
- sensitivity: the medium environment's multimodal, gesture and language success over a grid of
  pointing error (the cone's mean angular error, 5 to 30 degrees) and grounding accuracy (every
  utterance type's, 0.5 to 1.0), as heatmaps with the paper's operating point (Table 1's 14.4
  degrees, Table 2's mean accuracy over our utterance mix) marked; ours is the same point, since
  the preregistered human is calibrated to those tables.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.human import UTTERANCE_TYPES, instruct
from ..sim.scenarios import ENVIRONMENTS, SOLVER_ENVIRONMENT
from . import report
from .benches import Run, _cells, _environments, _max_steps, _report_text
from .runner import TrialSpec, execute, streams, trial_seed

RULES_OFF: dict[str, dict[str, Any]] = {
    "tie-to-heuristic": {"tie_margin": 0.0},
    "confirm rule": {"confirm_object": 0.0},
    "FIND pruning": {"find_min_belief": 0.0},
    "negative value to heuristic": {"negative_to_heuristic": False},
    "check before FIND": {"candidate_belief": 2.0},
    "exhausted commit": {"exhausted_mass": 0.0},
}
UNIFORM_ROLLOUT = {"rollout_explore": 1.0}
POINTING_DEG = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
ACCURACY = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
RAYLEIGH_MEAN = math.sqrt(math.pi / 2)  # mean / scale of a Rayleigh angle
SENSITIVITY_ENVIRONMENT = "medium"


def variants() -> dict[str, dict[str, Any]]:
    """Planner overrides per ablation row."""
    plain = {k: v for off in RULES_OFF.values() for k, v in off.items()} | UNIFORM_ROLLOUT
    rows: dict[str, dict[str, Any]] = {"full": {}}
    rows |= {f"without {rule}": off for rule, off in RULES_OFF.items()}
    return rows | {"uniform rollout": UNIFORM_ROLLOUT, "plain PO-UCT": plain}


def ablation(run: Run) -> tuple[str, list[dict[str, Any]]]:
    """PO-UCT's override rules and rollout policy, each removed, on Table 3's scenes."""
    ((env_name, make),) = _environments(run, {SOLVER_ENVIRONMENT.name: SOLVER_ENVIRONMENT}).items()
    specs = []
    for t in range(run.trials):
        seed = trial_seed(run.seed, {"environment": env_name}, t)  # Table 3's scenes
        world = make(seed).to_dict()
        for name, overrides in variants().items():
            config = run.config.replace(planner=overrides).to_dict()
            group = {"environment": env_name, "variant": name}
            specs.append(
                TrialSpec(
                    group, t, seed, world, config, "pouct", "histogram", None, _max_steps(run, env_name, 400)
                )
            )
    rows = execute(specs, run.workers, run.executor, run.address)
    groups = report.group_rows(rows, ["variant"])
    body = []
    for name in variants():
        d = report.paired_difference(rows, "variant", "full", name, ["trial"])
        body.append([name, *_cells(groups[(name,)]), f"{d.mean:+.3f} ± {d.half_width:.3f}"])
    text = _report_text(
        "Ablation: what each of PO-UCT's rules and its rollout policy is worth",
        f"Environment `{env_name}` (Table 3's, no human input), histogram belief, {run.trials} trials per "
        f"row on the same scenes, seed {run.seed}. The last column: success minus the full planner's, "
        "paired by scene, with its 95% interval.",
        ["Variant", "Success", "Steps", "Time [s]", "Success - full"],
        body,
        [],
        run,
    )
    return text, rows


def sensitivity(run: Run) -> tuple[str, list[dict[str, Any]]]:
    """Table 4's multimodal, gesture and language success over pointing error x grounding accuracy."""
    env = ENVIRONMENTS[SENSITIVITY_ENVIRONMENT]
    make = _environments(run, {env.name: env})[run.scene.name if run.scene else env.name]
    grid: list[tuple[float | None, float | None]] = [(p, a) for p in POINTING_DEG for a in ACCURACY]
    cells: dict[str, list[tuple[float | None, float | None]]] = {
        "multimodal": grid,
        "gesture": [(p, None) for p in POINTING_DEG],
        "language": [(None, a) for a in ACCURACY],
    }
    specs = []
    for t in range(run.trials):
        seed = trial_seed(run.seed, {"environment": env.name}, t)
        world = make(seed)
        for condition, points in cells.items():
            for pointing, accuracy in points:
                config = _human_at(run, pointing, accuracy)
                instruction = instruct(world, condition, streams(seed).human, config)
                group = {"condition": condition, "pointing_deg": str(pointing), "accuracy": str(accuracy)}
                specs.append(
                    TrialSpec(
                        group,
                        t,
                        seed,
                        world.to_dict(),
                        config.to_dict(),
                        "pouct",
                        "histogram",
                        instruction,
                        _max_steps(run, env.name, 400),
                    )
                )
    rows = execute(specs, run.workers, run.executor, run.address)
    paper = _paper_point(run)
    _figure(run.out, rows, paper)
    groups = report.group_rows(rows, ["condition", "pointing_deg", "accuracy"])
    body = [
        [c, p, a, *_cells(groups[(c, p, a)])[:2]]
        for (c, p, a) in sorted(groups, key=lambda k: (k[0], float(k[1]) if k[1] != "None" else 0, k[2]))
    ]
    text = (
        _report_text(
            "Sensitivity: Table 4's success against pointing error and grounding accuracy",
            f"Environment `{env.name}`, PO-UCT with the histogram, {run.trials} trials per cell (the "
            f"same scenes and humans in every cell), seed {run.seed}. Pointing error is the cone's mean "
            "angular error; accuracy is the grounder's for every utterance type. The paper's operating "
            f"point ({paper[0]:.1f} deg, {paper[1]:.3f}) is marked; ours is the same point (the "
            "preregistered human).",
            ["Condition", "Pointing error [deg]", "Accuracy", "Success", "Steps"],
            body,
            [],
            run,
        )
        + "\n\n![sensitivity](sensitivity.png)\n"
    )
    return text, rows


def _human_at(run: Run, pointing: float | None, accuracy: float | None) -> Any:
    """The preregistered human with its pointing error and / or grounding accuracy replaced.

    The cone's error compounds the aim's Rayleigh angle with the skeleton vectors' jitter, which
    at the preregistered aim (11.3 deg for Table 1's 14.4 deg mean) acts like a Rayleigh scale j
    with (14.4 / sqrt(pi / 2))^2 = 11.3^2 + j^2; a mean error e then needs an aim of scale
    sqrt((e / sqrt(pi / 2))^2 - j^2)."""
    h = run.config.human
    human: dict[str, Any] = {}
    if pointing is not None:
        jitter2 = (14.4 / RAYLEIGH_MEAN) ** 2 - h.aim_sigma_deg**2
        human["aim_sigma_deg"] = math.sqrt(max(0.0, (pointing / RAYLEIGH_MEAN) ** 2 - jitter2))
    if accuracy is not None:
        human |= {f"accuracy_{kind}": accuracy for kind in UTTERANCE_TYPES}
    return run.config.replace(human=human)


def _paper_point(run: Run) -> tuple[float, float]:
    h = run.config.human
    mix = np.array(h.utterance_mix) / sum(h.utterance_mix)
    accuracy = float(mix @ [getattr(h, f"accuracy_{k}") for k in UTTERANCE_TYPES])
    return 14.4, accuracy


def _figure(out: Path, rows: list[dict[str, Any]], paper: tuple[float, float]) -> None:
    plt = report.pyplot()
    groups = report.group_rows(rows, ["condition", "pointing_deg", "accuracy"])
    fig, (heat, by_pointing, by_accuracy) = plt.subplots(1, 3, figsize=(14, 4.2))
    grid = np.array(
        [
            [np.mean([r["success"] for r in groups[("multimodal", str(p), str(a))]]) for p in POINTING_DEG]
            for a in ACCURACY
        ]
    )
    extent = (POINTING_DEG[0] - 2.5, POINTING_DEG[-1] + 2.5, ACCURACY[0] - 0.05, ACCURACY[-1] + 0.05)
    image = heat.imshow(grid, origin="lower", vmin=0, vmax=1, cmap="viridis", aspect="auto", extent=extent)
    heat.plot(*paper, marker="*", color="red", markersize=14, label="paper = ours (preregistered)")
    heat.set(xlabel="pointing error [deg]", ylabel="grounding accuracy", title="multimodal success")
    heat.legend(loc="lower left", fontsize=8)
    fig.colorbar(image, ax=heat)
    gesture = [np.mean([r["success"] for r in groups[("gesture", str(p), "None")]]) for p in POINTING_DEG]
    language = [np.mean([r["success"] for r in groups[("language", "None", str(a))]]) for a in ACCURACY]
    by_pointing.plot(POINTING_DEG, gesture, marker="o")
    by_pointing.axvline(paper[0], color="red", linestyle=":", label="paper = ours")
    by_pointing.set(ylim=(0, 1.05), xlabel="pointing error [deg]", ylabel="success", title="gesture")
    by_accuracy.plot(ACCURACY, language, marker="s", color="tab:orange")
    by_accuracy.axvline(paper[1], color="red", linestyle=":", label="paper = ours")
    by_accuracy.set(ylim=(0, 1.05), xlabel="grounding accuracy", ylabel="success", title="language")
    by_pointing.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "sensitivity.png", dpi=120)
    plt.close(fig)


BENCHES = {"ablation": (ablation, 100, 5), "sensitivity": (sensitivity, 20, 2)}
