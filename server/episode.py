"""One episode of a session: its agent, where the robot is, what the person said and showed.

An `Episode` is everything a reset forgets. The session builds a new one completely (recording,
agent with any carried-over evidence, pose, human input) before it swaps it in, so no viewer ever
sees half an episode. `state` is the agent's latest snapshot (`AgentState`): frames are built from
it, never from the agent itself, which only the holder of the session's act lock touches.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np

from legs_core.agent import AgentState, SearchAgent
from legs_core.config import VisionConfig
from legs_core.observation import GestureCone
from legs_core.world import Pose, World
from robot_bridge import LookResult

from .frame import (
    Frame,
    FrameCone,
    FrameDetection,
    FrameFound,
    FrameOutcome,
    FramePlan,
    HistoryPoint,
    Published,
    Status,
    joined,
    marks,
)
from .grounding import InstructionGrounding
from .recording import Event
from .settings import LoopSettings
from .stream import likelihood_layer, quantise

Mode = Literal["replace", "add"]
MODES: tuple[Mode, ...] = ("replace", "add")


def check_mode(mode: str) -> None:
    """ValueError naming `mode` unless it is one of MODES."""
    if mode not in MODES:
        raise ValueError(f"mode: {mode!r} is not one of {list(MODES)}")


@dataclass(frozen=True)
class HumanInput:
    """What the person has said and shown, in effect now (carried into the next episode in
    continuous mode): the instructions (oldest first), the latest one's grounding, the gesture."""

    instructions: tuple[str, ...] = ()
    grounding: InstructionGrounding | None = None
    cone: GestureCone | None = None

    def instructed(self, text: str, grounding: InstructionGrounding, mode: Mode) -> HumanInput:
        """With `text` replacing the instructions in effect, or added to them."""
        kept = self.instructions if mode == "add" else ()
        return HumanInput((*kept, text), grounding, self.cone)


class Carried(NamedTuple):
    """What a new episode takes over from the last one (continuous mode)."""

    human: HumanInput
    evidence: dict[str, np.ndarray]  # modality (gesture, language) -> summed log-likelihood map
    events: tuple[Event, ...]


@dataclass
class Episode:
    """One search, from a reset to the next: mutated on the event loop, step by step."""

    recording: int
    agent: SearchAgent
    state: AgentState
    pose: Pose
    human: HumanInput = field(default_factory=HumanInput)
    step: int = 0
    status: Status = "paused"
    action: str | None = None  # the last step's: an Action's name or RECENTRE
    outcome: FrameOutcome | None = None  # what the robot did with the last primitive asked of it
    look: LookResult | None = None
    detections: tuple[FrameDetection, ...] = ()
    seen: dict[int, str] = field(default_factory=dict)  # cell -> object id of the sought objects detected
    found: FrameFound | None = None
    history: tuple[HistoryPoint, ...] = ()
    error: str | None = None

    def publish(
        self, world: World, fan: np.ndarray, vision: VisionConfig, settings: LoopSettings
    ) -> Published:
        """The frame of the episode now (and its step on the charts), with what the 3D view draws."""
        frame = self.frame(world, fan, settings)
        self.chart(world)
        history, look, grounding = (
            self.visible_history(settings.reveal_target),
            self.look,
            self.human.grounding,
        )
        return Published.of(
            frame, world=world, vision=vision, history=history, look=look, grounding=grounding
        )

    def frame(self, world: World, fan: np.ndarray, settings: LoopSettings) -> Frame:
        """The episode as the viewers see it now; the target (and FIND's verdict) only when revealed."""
        state, human, reveal = self.state, self.human, settings.reveal_target
        belief, peak = quantise(state.probabilities)
        layers = {m: quantise(likelihood_layer(ll))[0] for m, ll in state.evidence.items()}  # type: ignore[arg-type]
        target = world.target if reveal and world.target is not None else None
        found = self.found
        if found is not None and not reveal:
            found = found.model_copy(update={"success": None})
        return Frame(
            t=time.time(),
            recording=self.recording,
            step=self.step,
            status=self.status,
            shape=world.shape,
            pose=(self.pose.x, self.pose.y, self.pose.heading),
            action=self.action,  # type: ignore[arg-type]
            outcome=self.outcome,
            belief=belief,
            belief_peak=peak,
            layers=layers,
            layer=settings.layer,  # type: ignore[arg-type]
            cone=None if human.cone is None else FrameCone.of(human.cone),
            fan=[int(c) for c in fan],
            detections=list(self.detections),
            entropy=state.entropy,
            max_belief=state.max_belief,
            max_cell=state.max_cell,
            found=found,
            instruction=joined(human.instructions),
            instructions=list(human.instructions),
            grounder=human.grounding.grounder if human.grounding else None,
            marks=marks(human.grounding),
            solver=settings.solver,
            plan=FramePlan.of(state.plan),
            error=self.error,
            target=target,
            target_belief=None if target is None else self.target_belief(world),
        )

    def target_belief(self, world: World) -> float | None:
        cell = world.target_cell
        return None if cell is None else float(self.state.probabilities.flat[cell])

    def chart(self, world: World) -> None:
        """Add this step to the history (once per step; the latest values win)."""
        point = HistoryPoint(self.step, self.state.entropy, self.state.max_belief, self.target_belief(world))
        earlier = self.history[:-1] if self.history and self.history[-1].step == self.step else self.history
        self.history = (*earlier, point)

    def carried(self, evidence: dict[str, np.ndarray]) -> Carried:
        """What the next episode of a continuous search keeps: the person's input, its `evidence`
        (from what the robot knows before it looks), and the input event that records it."""
        note = {"modality": "carried over", "from_recording": self.recording, "modalities": sorted(evidence)}
        note["instruction"] = joined(self.human.instructions)
        return Carried(self.human, evidence, (Event("input", note),) if evidence else ())

    def visible_history(self, reveal: bool) -> tuple[HistoryPoint, ...]:
        """The chart points; the target's belief only when revealed."""
        return self.history if reveal else tuple(p.hidden() for p in self.history)
