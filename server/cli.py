"""`legs serve`: the FastAPI app (uvicorn) and the viser 3D view in one process."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from legs_core.config import LegsConfig
from legs_core.world import SceneError, World, load_scene
from robot_bridge import Robot, RobotError

from .app import ServerSettings, create_app
from .auth import new_token, token_from_file
from .session import LoopSettings, RobotFactory


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="legs serve",
        description="Serve the LEGS operator console, the live 3D "
        "view and the API for one robot (the simulated robot by default).",
    )
    p.add_argument(
        "--scene",
        default="kitchen",
        help="a scene file (YAML/JSON) or a shipped scene name (default: kitchen, three identical red cups)",
    )
    p.add_argument(
        "--robot", choices=["sim", "spot"], default="sim", help="the robot to drive (default: sim)"
    )
    p.add_argument(
        "--spot-host",
        help="Spot's address (overrides SPOT_HOST); SPOT_USERNAME, SPOT_PASSWORD, SPOT_PORT, SPOT_CA as in "
        "robot_bridge.spot",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (0.0.0.0 for every interface)")
    p.add_argument("--port", type=int, default=8000, help="console and API port (default 8000)")
    p.add_argument(
        "--viser-port",
        type=int,
        default=8080,
        help="3D view port (default 8080; the next free one is taken if busy)",
    )
    p.add_argument("--no-3d", action="store_true", help="do not start the viser 3D view")
    p.add_argument(
        "--token",
        default=os.environ.get("LEGS_TOKEN"),
        help="the operator token (or LEGS_TOKEN); else the --token-file's; else a random one, printed",
    )
    p.add_argument(
        "--token-file",
        type=Path,
        default=Path(os.environ["LEGS_TOKEN_FILE"]) if os.environ.get("LEGS_TOKEN_FILE") else None,
        help="keep the operator token in this file (or LEGS_TOKEN_FILE), made with a random one if it "
        "does not exist, so that a restart keeps it and open consoles stay logged in",
    )
    p.add_argument(
        "--db",
        type=Path,
        default=Path(os.environ.get("LEGS_DB", "legs-recordings.sqlite")),
        help="SQLite file for recordings (or LEGS_DB; default legs-recordings.sqlite)",
    )
    p.add_argument("--config", type=Path, help="a LegsConfig YAML file (defaults: the paper's)")
    p.add_argument("--solver", default="pouct", choices=["greedy", "heuristic", "pomcp", "pouct"])
    p.add_argument(
        "--step-interval", type=float, default=0.5, help="seconds between loop steps (default 0.5)"
    )
    p.add_argument("--continuous", action="store_true", help="after FIND, start a new episode by itself")
    p.add_argument("--reveal-target", action="store_true", help="show the scene's true target to everyone")
    return p


def operator_token(given: str | None, path: Path | None) -> str:
    """--token / LEGS_TOKEN, else the token file's (created if missing), else a new random one."""
    if given is not None:
        if not given.strip() or any(c.isspace() for c in given):
            raise ValueError("--token / LEGS_TOKEN: expected one token without spaces")
        return given
    return token_from_file(path) if path is not None else new_token()


OPERATOR_HEARTBEAT_TIMEOUT = 3.0  # seconds without a console heartbeat before Spot pauses


def robot_factory(kind: str, spot_host: str | None) -> RobotFactory:
    """How the session makes its robot for a world: SimRobot, or SpotRobot from SPOT_* settings."""
    if kind == "sim":
        from robot_bridge import SimRobot

        def make_sim(world: World) -> Robot:
            return SimRobot(world)

        return make_sim
    try:
        from robot_bridge.spot import SpotRobot, SpotSettings
    except ImportError as exc:
        raise SystemExit(f"error: --robot spot needs the Spot SDK (bosdyn-client): {exc}") from None
    try:
        env = {**os.environ, **({"SPOT_HOST": spot_host} if spot_host else {})}
        spot_settings = SpotSettings.from_env(env)
        # motion needs a live operator: a console that stops its 1 s heartbeat pauses Spot
        safety = dataclasses.replace(spot_settings.safety, heartbeat_timeout=OPERATOR_HEARTBEAT_TIMEOUT)
        spot_settings = dataclasses.replace(spot_settings, safety=safety)
    except RobotError as exc:
        raise SystemExit(f"error: {exc}") from None

    def make_spot(world: World) -> Robot:
        return SpotRobot(world, spot_settings)

    return make_spot


def main_serve(argv: list[str]) -> int:
    """Start the server; returns when it is stopped (Ctrl-C)."""
    args = _parser().parse_args(argv)
    try:
        world = load_scene(args.scene)
        config = LegsConfig.load(args.config) if args.config else LegsConfig()
        token = operator_token(args.token, args.token_file)
    except (SceneError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    import uvicorn

    # The loop's worker threads (planner, robot, camera) hand results back to the event loop many
    # times a step; with many viewers the event loop holds the GIL often, and the default 5 ms
    # switch interval then delays each handoff. 1 ms keeps the loop's pace (server/bench_load.py).
    sys.setswitchinterval(0.001)

    view, viser_port = None, None
    if not args.no_3d:
        import viser

        from .scene_view import SceneView

        server = viser.ViserServer(host=args.host, port=args.viser_port, label="LEGS 3D view", verbose=False)
        viser_port = server.get_port()
        view = SceneView(server)
    loop = LoopSettings(
        solver=args.solver,
        step_interval_s=args.step_interval,
        continuous=args.continuous,
        reveal_target=args.reveal_target,
    )
    settings = ServerSettings(
        world=world,
        robot_factory=robot_factory(args.robot, args.spot_host),
        robot_kind=args.robot,
        token=token,
        database=args.db,
        config=config,
        loop=loop,
        viser_port=viser_port,
        on_session=view.attach if view else None,
    )
    shown = "localhost" if args.host in ("0.0.0.0", "::") else args.host
    print(f"LEGS console:  http://{shown}:{args.port}/?token={token}", flush=True)
    print(
        f"3D view:       http://{shown}:{viser_port}/" if viser_port else "3D view:       off (--no-3d)",
        flush=True,
    )
    print(f"visitors:      http://{shown}:{args.port}/watch", flush=True)
    print(f"operator token: {token}", flush=True)
    if not (args.token or args.token_file):
        print("                (a new one each start: set LEGS_TOKEN or --token-file to keep it)", flush=True)
    uvicorn.run(create_app(settings), host=args.host, port=args.port, log_level="warning")
    return 0


if __name__ == "__main__":
    sys.exit(main_serve(sys.argv[1:]))
