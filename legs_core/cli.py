"""The `legs` command: one entry point, subcommands dispatched to the modules that own them."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable

from .world import SceneError, example_scenes, load_scene

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pomdp_py's MOS imports pygame


def _bench(argv: list[str]) -> int:
    benches: dict[str, Callable[[list[str]], int]] = {}
    from .experiments import speed

    benches["speed"] = speed.main
    if not argv or argv[0] not in benches:
        print(f"usage: legs bench {{{','.join(benches)}}} [options]", file=sys.stderr)
        return 2
    return benches[argv[0]](argv[1:])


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


COMMANDS: dict[str, Callable[[list[str]], int]] = {"bench": _bench, "scene": _scene}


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
