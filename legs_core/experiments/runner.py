"""Trials, their seeds and where they run: in this process, a local process pool, or a Ray cluster.

A trial is fully described by a picklable `TrialSpec` made in the parent process: the scene, the
human's instruction (kappa already computed, so workers never load an embedding model), the
config and the seed. The same specs give the same rows on every executor, in spec order.
"""

from __future__ import annotations

import multiprocessing
import sys
import zlib
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from ..agent import SearchAgent
from ..config import LegsConfig
from ..planning import PlanningModel
from ..sim.episode import run_episode
from ..sim.human import Instruction
from ..world import World

EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class TrialSpec:
    group: dict[str, str]  # what the trial is an instance of: environment, condition, solver, belief
    trial: int
    seed: int
    world: dict[str, Any]
    config: dict[str, Any]
    planner: str = "pouct"
    belief: str = "histogram"
    instruction: Instruction | None = None
    max_steps: int = 200
    trace: bool = False  # keep the per-step max- and target-belief
    extra: dict[str, Any] = field(default_factory=dict)  # carried into the row as it is


@dataclass(frozen=True)
class Streams:
    """Independent random streams of one trial (numpy SeedSequence.spawn): the scene's layout,
    the simulated human, the sensor's noise and the agent's own randomness (particles, planner),
    so that no draw of one replays another's."""

    scene: np.random.Generator
    human: np.random.Generator
    sensor: np.random.Generator
    agent: np.random.Generator


def streams(seed: int) -> Streams:
    return Streams(*(np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)))


def trial_seed(base: int, group: dict[str, str], trial: int) -> int:
    """A seed for one trial from the run's seed, the group's name and the trial's number."""
    key = zlib.crc32("/".join(f"{k}={v}" for k, v in sorted(group.items())).encode())
    return int(np.random.SeedSequence([base, key, trial]).generate_state(1)[0])


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """One episode; a flat row of what it did (plus the belief traces when asked)."""
    world = World.from_dict(spec.world)
    draws = streams(spec.seed)
    config = LegsConfig.from_dict(spec.config)
    config = config.replace(planner={"seed": int(draws.agent.integers(2**31))})
    model = PlanningModel.build(world.static_view(), config)
    agent = SearchAgent(model, spec.belief, spec.planner, draws.agent)
    result = run_episode(agent, world, draws.sensor, spec.instruction, spec.max_steps)
    row: dict[str, Any] = {
        **spec.group,
        "trial": spec.trial,
        "seed": spec.seed,
        "success": bool(result.success),
        "steps": result.steps,
        "seconds": result.seconds,
        "discounted_reward": result.discounted_reward,
        **spec.extra,
    }
    if spec.trace:
        row["max_belief_trace"] = [s.max_belief for s in result.trace]
        row["target_belief_trace"] = [s.target_belief for s in result.trace]
    return row


def warm_up() -> None:
    """Compile (or load from numba's cache) the planners before the first timed trial."""
    world = World.from_dict(
        {
            "size": [3, 3],
            "robot": {"x": 0, "y": 0},
            "objects": [{"id": "t", "cell": [2, 2], "category": "cup"}],
            "target": "t",
        }
    )
    config = LegsConfig().replace(planner={"num_sims": 10})
    model = PlanningModel.build(world.static_view(), config)
    for name in ("pouct", "pomcp", "heuristic"):
        rng = np.random.default_rng(0)
        run_episode(SearchAgent(model, "particles", name, rng), world, rng, max_steps=2)


def execute(
    specs: Sequence[TrialSpec], workers: int = 1, executor: str = "local", address: str | None = None
) -> list[dict[str, Any]]:
    """Run every spec; rows come back in spec order whatever ran them."""
    if executor == "ray":
        return _execute_ray(specs, address)
    if executor != "local":
        raise ValueError(f"unknown executor {executor!r}; expected one of {EXECUTORS}")
    if workers <= 1:
        warm_up()
        return [run_trial(s) for s in _progress(specs, len(specs))]
    rows: list[dict[str, Any] | None] = [None] * len(specs)
    # spawn, not fork: a parent that already runs torch or BLAS threads deadlocks forked children
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=warm_up) as pool:
        futures = {pool.submit(run_trial, s): i for i, s in enumerate(specs)}
        for future in _progress(as_completed(futures), len(specs)):
            rows[futures[future]] = future.result()
    return [r for r in rows if r is not None]


def _execute_ray(specs: Sequence[TrialSpec], address: str | None) -> list[dict[str, Any]]:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray executor needs the cluster extra: pip install 'legs[cluster]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(_warm_and_run)
        refs = [remote.remote(s) for s in specs]
        index = {ref: i for i, ref in enumerate(refs)}
        rows: list[dict[str, Any] | None] = [None] * len(specs)
        pending = list(refs)
        with _progress(None, len(specs)) as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                rows[index[done[0]]] = ray.get(done[0])
                bar.update(1)
        return [r for r in rows if r is not None]
    finally:
        if started_here:
            ray.shutdown()


def _warm_and_run(spec: TrialSpec) -> dict[str, Any]:
    warm_up()  # a no-op after the first call in a Ray worker: the functions are compiled
    return run_trial(spec)


def _progress(items: Iterable[Any] | None, total: int) -> Any:
    """A progress bar on stderr: trials done, rate and time left."""
    return tqdm(items, total=total, unit="trial", file=sys.stderr, dynamic_ncols=True, disable=None)
