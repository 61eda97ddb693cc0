"""Figures for issue 17: how long the Spot bridge takes in each failure, and what it leaves.

Runs SpotRobot through the real SDK against the fake Spot (tests/robot_bridge/fake_spot.py)
and prints one line per figure: close() and connect() during a 20 s stall, a connect refused
by a tablet that holds the lease (what is left of the robot's estop), the wrong-CA error, and
the time to recover from a robot restart with what health() says then.

    .venv/bin/python tests/robot_bridge/bench_faults.py [--trials 3]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("GRPC_VERBOSITY", "ERROR")
sys.path.insert(0, str(Path(__file__).parent))

from fake_spot import FakeSpot, wait_for
from spot_support import settings_for
from tablet import Tablet
from throwaway_ca import ThrowawayCA, make_ca

from legs_core.world import load_scene
from robot_bridge import BridgeState, RobotError
from robot_bridge.spot import SpotRobot

STALL = 20.0
WORLD = load_scene("kitchen")


def _fake(ca: ThrowawayCA) -> FakeSpot:
    fake = FakeSpot(ca.cert_pem, ca.key_pem)
    fake.start()
    return fake


def _running(fake: FakeSpot, ca: ThrowawayCA) -> SpotRobot:
    robot = SpotRobot(WORLD, settings_for(fake, ca))
    robot.connect()
    robot.resume()
    return robot


def _seconds(work: Callable[[], object]) -> float:
    started = time.perf_counter()
    with contextlib.suppress(RobotError):  # the figure is the time; tests check the errors
        work()
    return time.perf_counter() - started


def close_during_stall(ca: ThrowawayCA) -> float:
    fake = _fake(ca)
    robot = _running(fake, ca)
    fake.freeze(STALL)
    seconds = _seconds(robot.close)
    fake.stop()
    return seconds


def connect_during_stall(ca: ThrowawayCA) -> float:
    fake = _fake(ca)
    fake.freeze(STALL)
    seconds = _seconds(SpotRobot(WORLD, settings_for(fake, ca)).connect)
    fake.stop()
    return seconds


def refused_by_tablet(ca: ThrowawayCA) -> str:
    fake = _fake(ca)
    tablet = Tablet(fake, ca.ca_path)
    tablet.take_estop()
    tablet.take_lease()
    tablet.power_on()
    try:
        SpotRobot(WORLD, settings_for(fake, ca)).connect()
        error = "connected (not refused)"
    except RobotError as exc:
        error = f"{type(exc).__name__}: {exc}"
    time.sleep(0.5)
    left = f"estop endpoints registered {fake.estop_endpoints()}, checking in {fake.estop.live_names()}"
    tablet.close()
    fake.stop()
    return f"{error} | {left}"


def wrong_ca(ca: ThrowawayCA, other: ThrowawayCA) -> str:
    fake = _fake(ca)
    try:
        SpotRobot(WORLD, settings_for(fake, other)).connect()
        return "connected (no error)"
    except RobotError as exc:
        return f"{type(exc).__name__}: {exc}"
    finally:
        fake.stop()


def restart(ca: ThrowawayCA) -> tuple[float, str]:
    fake = _fake(ca)
    robot = _running(fake, ca)
    fake.restart()
    started = time.perf_counter()
    wait_for(lambda: "restarted" in (robot.health().pause_reason or ""), timeout=15)
    seconds = time.perf_counter() - started
    h = robot.health()
    summary = (f"state={h.state.value} connected={h.connected} has_lease={h.has_lease} powered={h.powered} "
               f"checked {time.time() - (h.checked_at or 0):.2f} s ago | {h.pause_reason}")  # fmt: skip
    robot.resume()
    summary += f" | after Run: {robot.state.value}, motors on={fake.powered()}"
    assert robot.state is BridgeState.READY
    robot.close()
    fake.stop()
    return seconds, summary


def _spread(values: list[float]) -> str:
    return f"median {statistics.median(values):.2f} s, max {max(values):.2f} s over {len(values)}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    trials = parser.parse_args().trials
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "a").mkdir()
        (Path(tmp) / "b").mkdir()
        ca, other = make_ca(Path(tmp) / "a"), make_ca(Path(tmp) / "b")
        for name, trial in (("close()", close_during_stall), ("connect()", connect_during_stall)):
            print(f"{name} during a {STALL:g} s stall: {_spread([trial(ca) for _ in range(trials)])}")
        print(f"connect refused by a tablet holding the lease: {refused_by_tablet(ca)}")
        print(f"wrong CA: {wrong_ca(ca, other)}")
        seconds, summary = restart(ca)
        print(f"robot restart: recovered in {seconds:.2f} s: {summary}")
        print(f"load average while measured: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
