"""The session's two worker threads: the agent's and the recorder's.

Every call on an episode's `SearchAgent` runs on the one agent thread (`AgentThread`), so the
agent is never touched by two threads at once and the planner thinks on the live belief, without
a copy. The recorder's thread (`RecorderThread`) keeps SQLite off the event loop; the session
awaits a step's commit before it publishes the step (docs/architecture.md, "The server").
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from typing import Any, TypeVar

import numpy as np

from legs_core.agent import AgentState, SearchAgent
from legs_core.planning import PlanningModel

from .recording import Event, Recorder

_LOG = logging.getLogger(__name__)
T = TypeVar("T")


async def in_thread(pool: Executor, fn: Callable[..., T], *args: Any) -> T:
    return await asyncio.get_running_loop().run_in_executor(pool, fn, *args)


class AgentThread:
    """The thread of the agents: every call on one goes through `call` (or `build`)."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="legs-planner")

    async def build(
        self,
        model: PlanningModel,
        belief: str,
        planner: str,
        rng: np.random.Generator,
        evidence: Mapping[str, np.ndarray],
    ) -> tuple[SearchAgent, AgentState]:
        """A new agent that has observed the human `evidence` (gesture, language), and its snapshot."""

        def build() -> tuple[SearchAgent, AgentState]:
            agent = SearchAgent(model, belief, planner, rng)
            agent.observe_human(**evidence)
            return agent, agent.snapshot()

        return await in_thread(self._pool, build)

    async def call(self, agent: SearchAgent, work: Callable[[SearchAgent], T]) -> tuple[T, AgentState]:
        """`work(agent)` on the agent thread, and the agent's snapshot after it."""

        def call() -> tuple[T, AgentState]:
            result = work(agent)
            return result, agent.snapshot()

        return await in_thread(self._pool, call)

    def shutdown(self) -> None:
        self._pool.shutdown(wait=True)


class RecorderThread:
    """The recorder's thread: writes happen in the order they are asked for."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="legs-recorder")

    async def start(self, scene: dict[str, Any], config: dict[str, Any], robot: str) -> int:
        return await in_thread(self._pool, self.recorder.start, scene, config, robot)

    async def commit(self, recording: int, step: int, events: Sequence[Event], done: bool = False) -> None:
        """`events` on disk (one transaction) when this returns."""
        await in_thread(self._pool, self.recorder.commit, recording, step, events, done)

    async def finish(self, recording: int) -> None:
        await in_thread(self._pool, self.recorder.finish, recording)

    def queue(self, recording: int, step: int, events: Sequence[Event]) -> None:
        """Commit `events` without waiting (for what publishes nothing); a failure is logged."""
        future = self._pool.submit(self.recorder.commit, recording, step, events)
        future.add_done_callback(_log_failure)

    def shutdown(self) -> None:
        self._pool.shutdown(wait=True)


def _log_failure(future: Future[None]) -> None:
    if future.exception() is not None:
        _LOG.error("recording an event failed: %s", future.exception())
