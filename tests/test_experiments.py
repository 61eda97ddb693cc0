"""The simulation and experiments of issue 3: conditions behave as they must by construction,
seeds reproduce, the gymnasium environment is a proper one, the benches write their reports."""

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from legs_core.agent import SearchAgent
from legs_core.belief import uniform_prior
from legs_core.config import LegsConfig
from legs_core.domain import Action
from legs_core.experiments import benches, report
from legs_core.experiments.runner import TrialSpec, execute, streams, trial_seed
from legs_core.observation.gesture import angle_between
from legs_core.planning import PlanningModel
from legs_core.sim import gym_env
from legs_core.sim.human import CONDITIONS, instruct
from legs_core.sim.scenarios import ENVIRONMENTS, entropy_scene, generate

QUICK = LegsConfig().replace(planner={"num_sims": 300})


def specs_for(environment: str, condition: str, trials: int, seed: int = 0) -> list[TrialSpec]:
    out = []
    for t in range(trials):
        draws = streams(trial_seed(seed, {"e": environment}, t))
        world = generate(ENVIRONMENTS[environment], draws.scene)
        group = {"environment": environment, "condition": condition}
        instruction = instruct(world, condition, draws.human, QUICK)
        out.append(
            TrialSpec(
                group,
                t,
                trial_seed(seed, {"e": environment}, t),
                world.to_dict(),
                QUICK.to_dict(),
                "pouct",
                "histogram",
                instruction,
                ENVIRONMENTS[environment].max_steps,
            )
        )
    return out


def test_scenes_follow_their_specs() -> None:
    for name, spec in ENVIRONMENTS.items():
        world = generate(spec, np.random.default_rng(3))
        assert world.shape == (spec.size, spec.size)
        target = world.object("target")
        assert len(world.lookalikes("target")) == 1 + spec.lookalikes, name
        for obj in world.lookalikes("target"):
            if spec.lookalike_radius is not None:
                assert (
                    max(abs(obj.cell[0] - target.cell[0]), abs(obj.cell[1] - target.cell[1]))
                    <= spec.lookalike_radius
                )
        assert len(world.objects) == 1 + spec.lookalikes + spec.others
    scene = entropy_scene()
    assert len(scene.objects) == 5 and len(scene.lookalikes("target")) == 3


def test_each_condition_points_and_speaks_as_defined() -> None:
    world = generate(ENVIRONMENTS["medium"], np.random.default_rng(5))
    for condition in CONDITIONS:
        ins = instruct(world, condition, np.random.default_rng(1), QUICK)
        points = condition in ("gesture", "multimodal", "wrong_gesture", "conflicted")
        speaks = condition in ("language", "multimodal", "wrong_language", "conflicted")
        assert (ins.cone is not None) == points and (ins.utterance is not None) == speaks
        if condition in ("gesture", "multimodal"):
            assert ins.pointed_at == "target"
        if condition in ("language", "multimodal"):
            assert ins.described == "target"
        # the robot gets the words only as place maps over the known map and kappa at detection
        expected = {m for m, on in (("gesture", points), ("language", ins.place is not None)) if on}
        assert set(ins.likelihoods(world.static_view(), QUICK)) == expected
        if condition.startswith("wrong") or condition == "conflicted":
            assert "target" not in (ins.pointed_at, ins.described)
        if condition == "conflicted":
            assert ins.pointed_at != ins.described


def test_a_wrong_gesture_lowers_the_target_belief() -> None:
    """Pointing at a distractor lowers the target's belief wherever the target is outside the cone
    (two sigma from its axis), and raises the distractor's in most draws (the aim misses by 14 deg
    on average, now and then by more than the cone)."""
    outside, raised = 0, 0
    for seed in range(10):
        world = generate(ENVIRONMENTS["large"], np.random.default_rng(seed))
        prior = uniform_prior(~world.obstacles)
        ins = instruct(world, "wrong_gesture", np.random.default_rng(seed), QUICK)
        agent = SearchAgent(PlanningModel.build(world.static_view(), QUICK), planner=None)
        agent.observe_human(**ins.likelihoods(agent.model.world, QUICK))
        belief = agent.belief
        target = world.object("target")
        point = np.array([target.cell[0] + 0.5, target.cell[1] + 0.5, target.height]) * world.cell_size
        assert ins.cone is not None
        if angle_between(point - ins.cone.apex, ins.cone.axis) > 2 * ins.cone.sigma:
            outside += 1
            assert belief.probabilities().flat[world.target_cell] < prior.flat[world.target_cell]
        pointed = world.cell_index(*world.object(ins.pointed_at).cell)
        raised += belief.probabilities().flat[pointed] > prior.flat[pointed]
    assert outside >= 5 and raised >= 8


def test_multimodal_beats_no_input_on_ambiguous_scenes() -> None:
    rows = {c: execute(specs_for("small-ambiguous", c, 12)) for c in ("none", "multimodal")}
    success = {c: np.mean([r["success"] for r in rs]) for c, rs in rows.items()}
    assert success["multimodal"] > success["none"]


def test_the_same_seed_gives_the_same_rows_on_any_executor() -> None:
    specs = specs_for("small", "language", 3, seed=7)
    one = execute(specs, workers=1)
    two = execute(specs, workers=2)
    again = execute(specs_for("small", "language", 3, seed=7), workers=1)
    strip = [{k: v for k, v in r.items() if k != "seconds"} for r in one]
    assert strip == [{k: v for k, v in r.items() if k != "seconds"} for r in two]
    assert strip == [{k: v for k, v in r.items() if k != "seconds"} for r in again]


def test_gymnasium_environment_passes_the_checker() -> None:
    env = gym.make(gym_env.ENV_ID, environment="small", condition="multimodal")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and info["utterance"]
    obs, reward, terminated, truncated, _ = env.step(int(Action.LOOK))
    assert reward == QUICK.reward.look and not terminated and not truncated
    assert obs["belief"].sum() == pytest.approx(1.0, abs=1e-4)
    _, reward, terminated, _, info = env.step(int(Action.FIND))
    assert terminated and reward in (QUICK.reward.find_correct, QUICK.reward.find_wrong)
    with pytest.raises(ValueError, match="unknown environment"):
        gym_env.ObjectSearchEnv(environment="moon")


def test_entropy_bench_writes_its_report(tmp_path) -> None:
    assert benches.main("entropy", ["--quick", "--trials", "2", "--out", str(tmp_path)]) == 0
    (out,) = tmp_path.iterdir()
    report = (out / "report.md").read_text()
    assert "| gesture+language |" in report and "60.8" in report
    rows = json.loads((out / "trials.json").read_text())
    assert {r["modality"] for r in rows} == set(benches.ENTROPY_CONDITIONS)
    assert (out / "trials.csv").read_text().startswith("modality,trial,reduction_pct")
    assert (out / "entropy_curves.png").stat().st_size > 10_000
    assert json.loads((out / "config.json").read_text())["planner"]["num_sims"] == 300


def test_paired_difference_pairs_rows_by_scene() -> None:
    """Two conditions over four scenes: b succeeds where a does, and once more. Rows of other
    conditions and scenes that only one condition ran are left out of the pairs."""
    runs = {"a": [1, 0, 0, 1, 1], "b": [1, 1, 0, 1], "c": [0, 0, 0, 0]}
    rows = [
        {"condition": c, "environment": "small", "trial": t, "success": bool(v)}
        for c, values in runs.items()
        for t, v in enumerate(values)
    ]
    d = report.paired_difference(rows, "condition", "a", "b", ("environment", "trial"))
    assert d.n == 4 and d.mean == pytest.approx(0.25)
    assert d.half_width == pytest.approx(1.96 * np.std([0, 1, 0, 0], ddof=1) / 2)


@pytest.mark.slow
def test_modality_and_solver_benches_quick(tmp_path) -> None:
    assert benches.main("solvers", ["--quick", "--workers", "2", "--out", str(tmp_path)]) == 0
    assert benches.main("modality", ["--quick", "--workers", "2", "--out", str(tmp_path)]) == 0
    reports = {p.name.split("-")[0]: p for p in tmp_path.iterdir()}
    solvers = (reports["solvers"] / "report.md").read_text()
    assert (
        "| histogram | pouct |" in solvers and "pouct > heuristic: " in solvers and "## Our aims" in solvers
    )
    modality = (reports["modality"] / "report.md").read_text()
    assert "| multimodal |" in modality and "## Success by environment" in modality
    assert "multimodal > gesture: " in modality and "paired over" in modality
    assert (reports["modality"] / "success_by_environment.png").exists()
    assert (reports["modality"] / "belief_traces.png").exists()


@pytest.mark.slow
def test_particle_ablation_and_sensitivity_benches_quick(tmp_path) -> None:
    from legs_core.experiments import particles

    counts = ["--counts", "100", "500"]
    assert particles.main(["--quick", "--trials", "1", "--seeds", "1", *counts, "--out", str(tmp_path)]) == 0
    assert benches.main("ablation", ["--quick", "--trials", "1", "--out", str(tmp_path)]) == 0
    assert benches.main("sensitivity", ["--quick", "--trials", "1", "--out", str(tmp_path)]) == 0
    reports = {p.name.split("-")[0]: p for p in tmp_path.iterdir()}
    assert "| 100 |" in (reports["particles"] / "report.md").read_text()
    assert (reports["particles"] / "particles.png").exists()
    assert "| plain PO-UCT |" in (reports["ablation"] / "report.md").read_text()
    assert (reports["sensitivity"] / "sensitivity.png").exists()


@pytest.mark.slow
def test_ray_executor_matches_the_local_one() -> None:
    pytest.importorskip("ray", reason="the ray executor needs the cluster extra")
    specs = specs_for("small", "gesture", 3, seed=11)
    local = execute(specs, workers=1)
    remote = execute(specs, executor="ray")
    assert [{k: v for k, v in r.items() if k != "seconds"} for r in remote] == [
        {k: v for k, v in r.items() if k != "seconds"} for r in local
    ]
