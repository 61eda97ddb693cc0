"""Load benchmark (a script, not a test): many websocket viewers while the loop runs PO-UCT.

    python -m server.bench_load [--viewers 50] [--duration 60] [--baseline 30] [--time-budget 0]

Starts `legs serve` (simulated robot, kitchen scene, 3D view on) in a subprocess, runs the search
for "the red cup" with PO-UCT over and over (continuous mode), measures the loop's step rate with
no viewers (half before, half after them), connects the viewers over loopback for `--duration`
seconds and prints: frames delivered per viewer per second, p50/p95 latency from publish (the
frame's `t`) to receipt, and the loop's step rate with them.
Targets: >= 5 frames/s per viewer, p95 <= 100 ms, loop slowed by <= 10%.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np
import websockets

from legs_core.config import LegsConfig

TOKEN = "bench-token"


@dataclass
class Viewer:
    received: int = 0
    latencies: list[float] = field(default_factory=list)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve_command(port: int, viser_port: int, db: Path, token: str, *extra: str) -> list[str]:
    """`legs serve` as a user starts it, on these ports, with this operator token."""
    return [
        sys.executable, "-m", "legs_core.cli", "serve",
        "--port", str(port), "--viser-port", str(viser_port), "--token", token, "--db", str(db), *extra,
    ]  # fmt: skip


def _serve(port: int, viser_port: int, db: Path, interval: float, no_3d: bool) -> subprocess.Popen[bytes]:
    cmd = serve_command(
        port, viser_port, db, TOKEN, "--step-interval", str(interval), "--continuous", "--solver", "pouct"
    )
    proc = subprocess.Popen(
        [*cmd, *(["--no-3d"] if no_3d else [])], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    base = f"http://127.0.0.1:{port}"
    for _ in range(200):
        try:
            httpx.get(base + "/healthz", timeout=1)
            return proc
        except httpx.HTTPError:
            time.sleep(0.25)
    proc.terminate()
    raise SystemExit("legs serve did not start")


def _health(base: str) -> dict:
    return httpx.get(base + "/healthz", timeout=5).json()


def _loop_rate(base: str, seconds: float) -> tuple[float, float]:
    """(loop steps per second of wall time, mean work milliseconds per step) over `seconds`."""
    start, t0 = _health(base), time.time()
    time.sleep(seconds)
    end, t1 = _health(base), time.time()
    return (end["loop_steps"] - start["loop_steps"]) / (t1 - t0), end["step_ms"] or float("nan")


async def _watch(url: str, viewer: Viewer, until: float) -> None:
    async with websockets.connect(url, max_size=None) as ws:
        while time.time() < until:
            try:
                text = await asyncio.wait_for(ws.recv(), timeout=max(0.01, until - time.time()))
            except TimeoutError:
                break
            now = time.time()
            viewer.received += 1
            if viewer.received > 1:  # the first is the hub's latest frame, published before we joined
                viewer.latencies.append(now - json.loads(text)["t"])


async def _viewers(base: str, n: int, seconds: float) -> tuple[list[Viewer], float, float]:
    url = base.replace("http://", "ws://") + "/ws/stream"
    viewers = [Viewer() for _ in range(n)]
    start = time.time()
    until = start + seconds
    health_start = await asyncio.to_thread(_health, base)
    await asyncio.gather(*(_watch(url, v, until) for v in viewers))
    health_end = await asyncio.to_thread(_health, base)
    elapsed = time.time() - start
    rate = (health_end["loop_steps"] - health_start["loop_steps"]) / elapsed
    return viewers, rate, health_end["step_ms"] or float("nan")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m server.bench_load", description=__doc__.split("\n")[0])
    p.add_argument("--viewers", type=int, default=50)
    p.add_argument("--duration", type=float, default=60.0, help="seconds with the viewers connected")
    p.add_argument(
        "--baseline",
        type=float,
        default=30.0,
        help="seconds of loop without viewers, half before and half after them",
    )
    p.add_argument(
        "--time-budget",
        type=float,
        default=0.0,
        help="PO-UCT planning time per step, seconds (default 0: the config's num_sims)",
    )
    p.add_argument("--interval", type=float, default=0.0, help="loop pacing between steps, seconds")
    p.add_argument("--no-3d", action="store_true", help="run without the viser 3D view")
    args = p.parse_args(argv)
    port = free_port()
    with tempfile.TemporaryDirectory() as tmp:
        proc = _serve(port, free_port(), Path(tmp) / "bench.sqlite", args.interval, args.no_3d)
        base = f"http://127.0.0.1:{port}"
        try:
            auth = {"Authorization": f"Bearer {TOKEN}"}
            httpx.patch(
                base + "/api/session/settings",
                headers=auth,
                json={"planner": {"time_budget_s": args.time_budget}, "pause_after_find_s": 0.0},
            ).raise_for_status()
            httpx.post(
                base + "/api/instruction", headers=auth, json={"text": "the red cup"}
            ).raise_for_status()
            httpx.post(
                base + "/api/session/control", headers=auth, json={"action": "start"}
            ).raise_for_status()
            time.sleep(2.0)  # warm up (compiled planner, first frames)
            # without viewers before and after the viewers, so that drift (other work on the
            # machine) shows as the difference between the two and does not count as slowdown
            before, before_ms = _loop_rate(base, args.baseline / 2)
            viewers, loaded, loaded_ms = asyncio.run(_viewers(base, args.viewers, args.duration))
            time.sleep(1.0)  # the viewers' sockets close
            after, after_ms = _loop_rate(base, args.baseline / 2)
            print(f"loop steps/s without viewers: before {before:.2f}, after {after:.2f}")
            alone, alone_ms = (before + after) / 2, (before_ms + after_ms) / 2
        finally:
            proc.terminate()
            proc.wait(timeout=20)
    _report(args, viewers, alone, alone_ms, loaded, loaded_ms)
    return 0


def _budget(seconds: float) -> str:
    if seconds > 0:
        return f"time budget {seconds} s/step"
    return f"{LegsConfig().planner.num_sims} simulations/step (the default config)"


def _report(
    args: argparse.Namespace,
    viewers: list[Viewer],
    alone: float,
    alone_ms: float,
    loaded: float,
    loaded_ms: float,
) -> None:
    per_viewer = np.array([v.received / args.duration for v in viewers])
    latency = np.concatenate([np.array(v.latencies) for v in viewers]) * 1000
    budget = _budget(args.time_budget)
    slowdown = 100 * (1 - loaded / alone) if alone > 0 else float("nan")
    work_slowdown = 100 * (loaded_ms / alone_ms - 1)
    print(
        f"PO-UCT loop, {budget}, pacing {args.interval} s, "
        f"3D view {'off' if args.no_3d else 'on'}; {args.viewers} viewers for {args.duration:g} s"
    )
    print(
        f"frames/s per viewer: min {per_viewer.min():.2f}  mean {per_viewer.mean():.2f}  "
        f"max {per_viewer.max():.2f}"
        f"   (target >= 5)"
    )
    print(
        f"publish -> receipt latency: p50 {np.percentile(latency, 50):.1f} ms  "
        f"p95 {np.percentile(latency, 95):.1f} ms"
        f"  max {latency.max():.1f} ms   (target p95 <= 100 ms)"
    )
    print(
        f"loop steps/s: without viewers {alone:.2f}  with viewers {loaded:.2f}  slowdown {slowdown:.1f}%"
        f"   (target <= 10%)"
    )
    print(
        f"loop work per step (plan + act + publish, no pacing): without viewers {alone_ms:.1f} ms  "
        f"with viewers {loaded_ms:.1f} ms  slowdown {work_slowdown:.1f}%"
    )


if __name__ == "__main__":
    sys.exit(main())
