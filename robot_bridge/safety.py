"""Safety shared by every robot: a command queue that STOP jumps, a watchdog and the PAUSED state.

- Primitives run one at a time on the queue's own thread. `stop()` does not queue: it fails every
  queued primitive, signals the running one to abort and sends the robot's stop at once from the
  caller's thread, so that it goes ahead of everything.
- The watchdog thread checks, every `watchdog_period` seconds, the operator heartbeat (when one is
  required) and the robot's own faults (`_check_faults`: lost connection, lost lease, estop).
  A fault stops motion and enters PAUSED; listeners (the server) hear of every state change.
- Only `resume()` leaves PAUSED, and only once the fault is gone: the bridge never resumes motion
  by itself, even after it has reconnected.
- A primitive that is not attempted (paused, closed, not connected) is REFUSED; one that a
  fault ends is INTERRUPTED (`PrimitiveFault` carries what the runner knows of it).
"""

from __future__ import annotations

import logging
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, replace

from legs_core.domain import Action

from .base import BridgeState, Outcome, PrimitiveResult, RobotError, RobotHealth, StateListener

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class SafetySettings:
    """Watchdog timing. `heartbeat_timeout=None` means no operator heartbeat is required."""

    heartbeat_timeout: float | None = None
    watchdog_period: float = 0.1


@dataclass(frozen=True)
class HardwareStatus:
    """The robot-specific part of RobotHealth."""

    connected: bool
    has_lease: bool
    estopped: bool
    powered: bool
    battery: float | None = None
    checked_at: float | None = None


class PrimitiveFault(RobotError):
    """A fault ended a primitive; `result` is what the runner knows of how far it got."""

    def __init__(self, message: str, result: PrimitiveResult) -> None:
        super().__init__(message)
        self.result = result


def refused(action: Action | None, reason: str) -> PrimitiveResult:
    """A primitive that was not attempted: nothing moved."""
    return PrimitiveResult(action, False, reason, outcome=Outcome.REFUSED)


# A queued item is a primitive, or None for a re-centring (Robot.recenter()).
PrimitiveRunner = Callable[[Action | None, threading.Event], PrimitiveResult]


class CommandQueue:
    """Runs submitted primitives in order on one worker thread; `cancel_all` preempts them."""

    def __init__(self, run: PrimitiveRunner, name: str = "robot-commands") -> None:
        self._run = run
        self._cond = threading.Condition()
        self._pending: deque[tuple[Action | None, Future[PrimitiveResult]]] = deque()
        self._running_cancel: threading.Event | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def submit(self, action: Action | None) -> Future[PrimitiveResult]:
        future: Future[PrimitiveResult] = Future()
        with self._cond:
            if self._closed:
                future.set_result(refused(action, "robot closed"))
                return future
            self._pending.append((action, future))
            self._cond.notify()
        return future

    def cancel_all(self, reason: str) -> None:
        """Fail every queued primitive with `reason` and tell the running one to abort."""
        with self._cond:
            pending, self._pending = list(self._pending), deque()
            if self._running_cancel is not None:
                self._running_cancel.set()
        for action, future in pending:
            future.set_result(refused(action, reason))

    def close(self, join_timeout: float) -> None:
        """Refuse everything from now on; wait up to `join_timeout` s for the running primitive
        (it aborts at its next check; the worker is a daemon and ends by itself after that)."""
        self.cancel_all("robot closed")
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout=join_timeout)

    def _work(self) -> None:
        while True:
            with self._cond:
                while not self._pending and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                action, future = self._pending.popleft()
                cancel = self._running_cancel = threading.Event()
            result = self._run(action, cancel)  # runners return failures, they do not raise
            with self._cond:
                self._running_cancel = None
            future.set_result(result)


class SupervisedRobot(ABC):
    """Robot behaviour common to all robots: queue, STOP, watchdog, PAUSED, listeners.

    Subclasses implement the hooks `_run_primitive`, `_send_stop`, `_check_faults`,
    `_clear_faults` and `_hardware_status`; connect() calls `_check_not_connected()` first and
    `_start_supervision()` last, close() calls `_stop_supervision()` first.
    """

    def __init__(self, safety: SafetySettings | None = None) -> None:
        self._safety = safety or SafetySettings()
        self._lock = threading.RLock()
        self._state = BridgeState.DISCONNECTED
        self._pause_reason: str | None = None
        self._pauses = 0  # how often pause() ran: a resume() that overlaps one must not win
        self._last_error: str | None = None
        self._listeners: list[StateListener] = []
        self._last_heartbeat = time.monotonic()
        self._queue: CommandQueue | None = None
        self._watchdog: threading.Thread | None = None
        self._closing = threading.Event()

    # --- hooks -----------------------------------------------------------------------------
    @abstractmethod
    def _run_primitive(self, action: Action | None, cancel: threading.Event) -> PrimitiveResult:
        """Carry out one primitive (None: re-centre); abort soon after `cancel` is set.

        Raise RobotError on faults (PrimitiveFault when it knows how far the primitive got)."""

    @abstractmethod
    def _send_stop(self) -> None:
        """Tell the robot to stop moving now."""

    @abstractmethod
    def _check_faults(self) -> str | None:
        """Called by the watchdog: the reason motion is unsafe now, or None."""

    @abstractmethod
    def _clear_faults(self) -> None:
        """Called by resume(): try to undo what paused us (reacquire the lease, power on...)."""

    @abstractmethod
    def _hardware_status(self) -> HardwareStatus: ...

    # --- the Robot interface ---------------------------------------------------------------
    @property
    def state(self) -> BridgeState:
        return self._state

    def submit(self, primitive: Action) -> Future[PrimitiveResult]:
        return self._submit(Action(primitive))

    def execute(self, primitive: Action) -> PrimitiveResult:
        return self.submit(primitive).result()

    def recenter(self) -> PrimitiveResult:
        """Drive to the nearest cell centre and grid heading, as a step of its own (queued)."""
        return self._submit(None).result()

    def stop(self) -> None:
        """Operator STOP: abort everything, stop the robot and pause until resume()."""
        self.pause("stopped by the operator")

    def pause(self, reason: str) -> None:
        """Enter PAUSED (first reason wins), cancel all motion and send the robot's stop."""
        changed = False
        with self._lock:
            self._pauses += 1
            if self._state is BridgeState.READY:
                self._state, self._pause_reason, changed = BridgeState.PAUSED, reason, True
        if self._queue is not None:
            self._queue.cancel_all(f"paused: {reason}")
        self._try_stop()
        if changed:
            _LOG.warning("robot paused: %s", reason)
            self._notify()

    def resume(self) -> None:
        """Leave PAUSED once the fault is gone. Raises RobotError (staying PAUSED) otherwise.

        Holds no lock while it talks to the robot, so that a STOP during resume() goes through,
        and a STOP or fault during resume() keeps the robot PAUSED.
        """
        with self._lock:
            if self._state is BridgeState.DISCONNECTED:
                raise RobotError("cannot resume: not connected")
            if self._state is BridgeState.READY:
                return
            pauses = self._pauses
        try:
            self._clear_faults()
            reason = self._check_faults()
        except RobotError as exc:
            self._last_error = str(exc)
            raise
        if reason is not None:
            self._last_error = reason
            raise RobotError(f"cannot resume: {reason}")
        with self._lock:
            if self._pauses != pauses or self._state is not BridgeState.PAUSED:
                raise RobotError("cannot resume: stopped again while resuming")
            self._last_heartbeat = time.monotonic()
            self._state, self._pause_reason = BridgeState.READY, None
        self._notify()

    def heartbeat(self) -> None:
        self._last_heartbeat = time.monotonic()

    def health(self) -> RobotHealth:
        hw = self._hardware_status()
        return RobotHealth(
            self._state,
            hw.connected,
            hw.has_lease,
            hw.estopped,
            hw.powered,
            hw.battery,
            self._last_error,
            self._pause_reason,
            hw.checked_at,
        )

    def add_listener(self, listener: StateListener) -> None:
        self._listeners.append(listener)

    # --- for subclasses --------------------------------------------------------------------
    def _check_not_connected(self) -> None:
        """connect() calls this first: connecting twice would leak the first connection."""
        if self._state is not BridgeState.DISCONNECTED:
            raise RobotError(f"already connected ({self._state.value}); close() first")

    def _start_supervision(self, pause_reason: str | None = None) -> None:
        """Start the queue and the watchdog; enter READY, or PAUSED for `pause_reason`."""
        self._closing.clear()
        self._last_heartbeat = time.monotonic()
        self._queue = CommandQueue(self._run_guarded)
        self._watchdog = threading.Thread(target=self._watch, name="robot-watchdog", daemon=True)
        with self._lock:
            self._state = BridgeState.READY if pause_reason is None else BridgeState.PAUSED
            self._pause_reason = pause_reason
        self._watchdog.start()
        self._notify()

    def _stop_supervision(self, join_timeout: float = 5.0) -> None:
        """Enter DISCONNECTED, refuse and abort all motion, stop the watchdog and the queue.

        The state changes first, so that a watchdog round or a primitive that is still finishing
        no longer pauses (and so sends no stop that would cut across close()'s own commands).
        Waits at most about `join_timeout` s for the two threads (daemons: they end by themselves).
        """
        with self._lock:
            changed = self._state is not BridgeState.DISCONNECTED
            self._state = BridgeState.DISCONNECTED
        self._closing.set()
        deadline = time.monotonic() + join_timeout
        if self._queue is not None:
            self._queue.close(join_timeout)
            self._queue = None
        if self._watchdog is not None and self._watchdog is not threading.current_thread():
            self._watchdog.join(timeout=max(0.0, deadline - time.monotonic()))
        self._watchdog = None
        if changed:
            self._notify()

    def _explain_pause(self, reason: str) -> None:
        """While PAUSED, replace the pause reason with news the operator must see (e.g. the robot
        restarted); outside PAUSED, pause with it."""
        with self._lock:
            paused = self._state is BridgeState.PAUSED
            if paused:
                self._pause_reason = reason
        self._last_error = reason
        if paused:
            self._notify()
        else:
            self.pause(reason)

    # --- internals -------------------------------------------------------------------------
    def _submit(self, primitive: Action | None) -> Future[PrimitiveResult]:
        if self._queue is None:
            future: Future[PrimitiveResult] = Future()
            future.set_result(refused(primitive, "not connected"))
            return future
        return self._queue.submit(primitive)

    def _run_guarded(self, action: Action | None, cancel: threading.Event) -> PrimitiveResult:
        if self._state is not BridgeState.READY:
            return refused(action, f"{self._state.value}: {self._pause_reason or 'not connected'}")
        try:
            return self._run_primitive(action, cancel)
        except PrimitiveFault as exc:
            reason, result = str(exc), exc.result
        except RobotError as exc:  # before anything was sent: nothing moved
            reason, result = str(exc), PrimitiveResult(action, False, outcome=Outcome.INTERRUPTED)
        except Exception as exc:  # a bug here must still stop the robot and keep the queue alive
            _LOG.exception("primitive %s crashed", action.name if action else "re-centre")
            reason = f"internal error: {exc}"
            result = PrimitiveResult(action, False, outcome=Outcome.INTERRUPTED, moved=True)
        self._last_error = reason
        self.pause(reason)
        return replace(result, ok=False, reason=reason)

    def _try_stop(self) -> None:
        try:
            self._send_stop()
        except Exception as exc:  # best effort: the robot also stops by itself (short end times)
            self._last_error = f"stop failed: {exc}"
            _LOG.warning("stop failed: %s", exc)

    def _heartbeat_fault(self) -> str | None:
        timeout = self._safety.heartbeat_timeout
        if timeout is None or time.monotonic() - self._last_heartbeat <= timeout:
            return None
        return f"no operator heartbeat for {timeout:g} s"

    def _watch(self) -> None:
        while not self._closing.wait(self._safety.watchdog_period):
            try:
                reason = self._check_faults()
            except Exception as exc:  # the watchdog itself must survive anything
                reason = f"fault check failed: {exc}"
            if self._state is BridgeState.READY:
                reason = reason or self._heartbeat_fault()
                if reason is not None:
                    self._last_error = reason
                    self.pause(reason)

    def _notify(self) -> None:
        state, reason = self._state, self._pause_reason
        for listener in list(self._listeners):
            try:
                listener(state, reason)
            except Exception:
                _LOG.exception("robot state listener failed")
