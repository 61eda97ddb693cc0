"""The `legs` command: one entry point, subcommands dispatched to the modules that own them."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable

from .world import SceneError, example_scenes, load_scene

# quiet native libraries before anything imports them: pomdp_py's MOS imports pygame; gRPC (the
# Spot SDK) and absl/glog (MediaPipe) print INFO lines otherwise; their errors still show
for _name, _value in {
    "PYGAME_HIDE_SUPPORT_PROMPT": "1",
    "GRPC_VERBOSITY": "ERROR",
    "GLOG_minloglevel": "2",
}.items():
    os.environ.setdefault(_name, _value)


def _bench(argv: list[str]) -> int:
    names = ("speed", "solvers", "modality", "entropy", "ablation", "sensitivity", "particles", "perception")
    if not argv or argv[0] not in names:
        print(f"usage: legs bench {{{','.join(names)}}} [options]", file=sys.stderr)
        return 2
    name, rest = argv[0], argv[1:]
    if name == "speed":
        from .experiments import speed

        return speed.main(rest)
    if name == "particles":
        from .experiments import particles

        return particles.main(rest)
    if name == "perception":
        from .perception.bench import main_bench

        return main_bench(rest)
    from .experiments import benches

    return benches.main(name, rest)


def _perception(command: str) -> Callable[[list[str]], int]:
    def run(argv: list[str]) -> int:
        from .perception import cli

        return int(getattr(cli, f"main_{command}")(argv))

    return run


def _eval(argv: list[str]) -> int:
    if not argv or argv[0] not in ("gesture", "grounding"):
        print("usage: legs eval {gesture,grounding} --dataset DIR", file=sys.stderr)
        return 2
    return _perception(f"eval_{argv[0]}")(argv[1:])


def _serve(argv: list[str]) -> int:
    try:
        from server.cli import main_serve
    except ImportError as exc:
        print(
            f"error: the dashboard is not installed here ({exc}); install with pip install -e '.[all]'",
            file=sys.stderr,
        )
        return 1
    return int(main_serve(argv))


def _scene(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="legs scene", description="list, check or print scene files")
    parser.add_argument("action", choices=["list", "check", "show"])
    parser.add_argument("scene", nargs="?", help="a scene file or the name of a shipped scene")
    args = parser.parse_args(argv)
    if args.action == "list":
        print("\n".join(example_scenes()))
        return 0
    if args.scene is None:
        parser.error(f"'{args.action}' needs a scene")
    try:
        world = load_scene(args.scene)
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.action == "check":
        print(
            f"ok: {world.name}, {world.width}x{world.height} cells of {world.cell_size} m, "
            f"{int(world.obstacles.sum())} obstacles, {len(world.objects)} objects"
        )
    else:
        print(json.dumps(world.to_dict(), indent=2))
    return 0


COMMANDS: dict[str, Callable[[list[str]], int]] = {
    "serve": _serve,
    "bench": _bench,
    "scene": _scene,
    "gesture": _perception("gesture"),
    "ground": _perception("ground"),
    "transcribe": _perception("transcribe"),
    "eval": _eval,
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(
            f"usage: legs {{{','.join(COMMANDS)}}} ...\n\nLEGS-POMDP: language- and gesture-guided "
            "object search.",
            file=sys.stderr,
        )
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    return COMMANDS[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
