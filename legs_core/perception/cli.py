"""The perception subcommands of `legs`, as plain functions `main_*(argv) -> exit code`.

`legs gesture`, `legs ground`, `legs transcribe`, `legs eval gesture`, `legs eval grounding`
(`legs bench perception` is `bench.main_bench`). Bad input prints one line naming it and exits 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import LegsConfig

USER_ERRORS: tuple[type[Exception], ...] = (ValueError, OSError)  # each module's errors subclass ValueError


def main_gesture(argv: Sequence[str]) -> int:
    """`legs gesture IMAGE [--intrinsics K] [--candidates U,V ...] [--json] [--annotate F]`"""
    from .pose import PointingSettings

    parser = argparse.ArgumentParser(
        prog="legs gesture", description="Pointing gesture and cone from a frame."
    )
    parser.add_argument("image", type=Path, help="RGB frame (PNG/JPEG) with a pointing person")
    parser.add_argument(
        "--intrinsics", type=Path, help="JSON with fx, fy, cx, cy, width, height (default: a guess)"
    )
    parser.add_argument(
        "--depth", type=Path, help="aligned metric depth: 16-bit PNG in millimetres, or .npy (H, W) in metres"
    )
    parser.add_argument(
        "--camera-pose", help="T_map_cam: JSON file, or 16 comma-separated numbers (row-major)"
    )
    parser.add_argument(
        "--candidates",
        nargs="+",
        default=[],
        metavar="U,V",
        help="pixel positions of candidate objects on the floor (where each stands)",
    )
    parser.add_argument(
        "--within",
        type=float,
        default=PointingSettings().pointed_within,
        metavar="SIGMAS",
        help="a candidate is pointed at when it lies within this many of the cone's sigmas (default 2)",
    )
    parser.add_argument("--pose-model", type=Path, help="MediaPipe PoseLandmarker .task (default: shipped)")
    parser.add_argument("--config", type=Path, help="LEGS config YAML (gesture group: sigma_min_deg, ...)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--annotate", type=Path, metavar="OUT.png", help="write the annotated frame here")
    args = parser.parse_args(list(argv))
    return _run("gesture", lambda: _gesture(args))


def _gesture(args: argparse.Namespace) -> int:
    from .camera import CameraPose, Intrinsics
    from .draw import draw_pointing, read_rgb, write_rgb
    from .pose import NoGesture, point_from_frame, score_candidates
    from .settings import PerceptionSettings

    rgb = read_rgb(args.image)
    height, width = rgb.shape[:2]
    intrinsics = Intrinsics.load(args.intrinsics) if args.intrinsics else Intrinsics.guess(width, height)
    pose = CameraPose.parse(args.camera_pose) if args.camera_pose else None
    depth = read_depth(args.depth) if args.depth else None
    cfg = (LegsConfig.load(args.config) if args.config else LegsConfig()).gesture
    model = args.pose_model or PerceptionSettings.from_env().pose_model
    result = point_from_frame(rgb, intrinsics, depth=depth, camera_pose=pose, model_path=model, cfg=cfg)
    pixels = np.array([_parse_pixel(c) for c in args.candidates]) if args.candidates else None
    scores = None
    if pixels is not None and not isinstance(result, NoGesture):
        scores = score_candidates(result, pixels, intrinsics, cfg)
    report = gesture_report(result, intrinsics, scores, pose, args.within)
    report["image"] = str(args.image)
    report["intrinsics"] = "given" if args.intrinsics else "guessed (69 degree field of view)"
    if args.annotate:
        write_rgb(args.annotate, draw_pointing(rgb, result, intrinsics, scores, args.within))
        report["annotated"] = str(args.annotate)
    print(json.dumps(report, indent=2) if args.json else _gesture_text(report))
    return 0


def gesture_report(
    result: Any, intrinsics: Any, scores: Any = None, camera_pose: Any = None, within: float = 2.0
) -> dict[str, Any]:
    """The JSON-ready description of a Pointing or NoGesture: landmarks, the four vectors, the cone
    (camera frame, and map frame given a camera pose), and the candidates with the one pointed at."""
    from .landmarks import LANDMARK_NAMES
    from .pose import NoGesture, image_ray, representation_cones

    report: dict[str, Any] = {"result": "no_gesture" if isinstance(result, NoGesture) else "pointing"}
    skeleton = result.skeleton
    if skeleton is not None:
        report["landmarks"] = [
            {
                "index": i,
                "name": name,
                "u": _r(skeleton.pixels[i, 0]),
                "v": _r(skeleton.pixels[i, 1]),
                "visibility": _r(skeleton.visibility[i]),
                "world_m": _r(skeleton.world[i]),
            }
            for i, name in enumerate(LANDMARK_NAMES)
        ]
    if isinstance(result, NoGesture):
        report["reason"] = result.reason
        return report
    report["arm"] = {
        "side": result.arm.side,
        "confidence": _r(result.arm.confidence),
        "extension": {k: _r(v) for k, v in result.arm.extension.items()},
    }
    report["lift"] = result.lift
    report["stature_m"] = _r(result.stature_m)
    report["wrist_height_m"] = _r(result.floor.height(result.wrist))
    report["representations"] = {}
    for name, cone in representation_cones(result).items():
        hit = result.floor.intersect(cone.apex, cone.axis)[0]
        entry = {
            "direction_cam": _r(cone.axis),
            "opening_deg": _r(np.degrees(cone.sigma)),
            "floor_hit_cam": _r(hit),
            "floor_hit_px": _r(intrinsics.project(hit[None])[0]),
        }
        if camera_pose is not None:
            entry["direction_map"] = _r(camera_pose.directions_to_map(cone.axis))
            entry["floor_hit_map"] = _r(camera_pose.to_map(hit))
        report["representations"][name] = entry
    cone = result.cone
    start, direction = image_ray(result, intrinsics)
    report["cone"] = {
        "apex_cam": _r(cone.apex),
        "axis_cam": _r(cone.axis),
        "sigma_deg": _r(np.degrees(cone.sigma)),
        "sigma_depth_deg": None if cone.sigma_depth is None else _r(np.degrees(cone.sigma_depth)),
        "depth_plane_normal_cam": None if cone.depth_normal is None else _r(cone.depth_normal),
        "spread_deg": _r(np.degrees(cone.spread)),
        "floor_hit_cam": None if result.floor_hit is None else _r(result.floor_hit),
        "image_ray": {"start_px": _r(start), "direction": _r(direction)},
        "frame": "camera (x right, y down, z forward)",
    }
    if result.cone_map is not None:
        report["cone_map"] = {
            "apex": _r(result.cone_map.apex),
            "axis": _r(result.cone_map.axis),
            "sigma_deg": _r(np.degrees(result.cone_map.sigma)),
            "floor_hit": None if result.floor_hit_map is None else _r(result.floor_hit_map),
            "frame": "map (z up, metres)",
        }
    if scores is not None:
        report.update(_candidates_report(scores, within))
    return report


def _candidates_report(scores: Any, within: float) -> dict[str, Any]:
    candidates = [
        {
            "pixel": _r(scores.pixels[i]),
            "floor_point_cam": _r(scores.floor_points[i]),
            "angle_deg": _r(scores.angles_deg["cone"][i]),
            "across_deg": _r(scores.across_deg[i]),
            "along_deg": _r(scores.along_deg[i]),
            "image_angle_deg": _r(scores.image_angle_deg[i]),
            "sigmas": _r(scores.sigmas[i]),
            "inside_sigma": bool(scores.sigmas[i] <= 1.0),
            "angles_deg": {k: _r(v[i]) for k, v in scores.angles_deg.items()},
            "likelihood": _r(scores.likelihood[i]),
            "probability": _r(scores.probability[i]),
        }
        for i in range(len(scores.pixels))
    ]
    best, margin = scores.pointed(within)
    if best is None:
        pointed: dict[str, Any] = {
            "candidate": None,
            "reason": f"no candidate within {within:g} sigmas of the cone",
        }
    else:
        pointed = {
            "candidate": best,
            "pixel": _r(scores.pixels[best]),
            "probability": _r(scores.probability[best]),
            "margin_loglik": None if not np.isfinite(margin) else _r(margin),
        }
    pointed["within_sigmas"] = within
    return {"candidates": candidates, "pointed": pointed}


def _gesture_text(report: dict[str, Any]) -> str:
    if report["result"] == "no_gesture":
        return f"no gesture: {report['reason']}"
    lines = [
        f"pointing with the {report['arm']['side']} arm (confidence {report['arm']['confidence']:.2f}), "
        f"depth from {report['lift']}, wrist {report['wrist_height_m']:.2f} m above the floor"
    ]
    for name, rep in report["representations"].items():
        lines.append(
            f"  {name:9s} direction {rep['direction_cam']}  floor hit at pixel {rep['floor_hit_px']}"
        )
    cone = report["cone"]
    lines.append(
        f"  cone sigma {cone['sigma_deg']:.1f} deg across, {cone['sigma_depth_deg'] or cone['sigma_deg']:.1f}"
        f" deg in depth, spread {cone['spread_deg']:.1f} deg"
    )
    for i, c in enumerate(report.get("candidates", [])):
        lines.append(
            f"  candidate {i} {c['pixel']}: {c['angle_deg']:.1f} deg off the axis "
            f"({c['image_angle_deg']:.1f} in the image), {c['sigmas']:.2f} sigma, P_g {c['likelihood']:.3f}, "
            f"probability {c['probability']:.3f}"
        )
    if "pointed" in report:
        p = report["pointed"]
        lines.append(
            f"  pointed at: candidate {p['candidate']} (margin {p['margin_loglik']} in log P_g)"
            if p["candidate"] is not None
            else f"  pointed at: nothing ({p['reason']})"
        )
    return "\n".join(lines)


def read_depth(path: Path) -> np.ndarray:
    """Metric depth in metres from a 16-bit PNG (millimetres, RealSense and Spot convention; 0 =
    no reading) or .npy (metres)."""
    if path.suffix == ".npy":
        return np.load(path).astype(float)
    import cv2

    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.ndim != 2 or raw.dtype != np.uint16:
        found = "unreadable" if raw is None else f"{raw.dtype} with shape {raw.shape}"
        raise ValueError(
            f"{path}: expected a single-channel 16-bit depth image in millimetres (or .npy in metres), "
            f"got {found} (a colour-mapped depth preview is not metric depth)"
        )
    return raw.astype(float) / 1000.0


def _parse_pixel(text: str) -> tuple[float, float]:
    try:
        u, v = (float(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"candidate {text!r}: expected a pixel position 'u,v'") from None
    return u, v


def _r(value: Any, digits: int = 4) -> Any:
    """Rounded, JSON-ready numbers (NaN -> None)."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return None if not np.isfinite(array) else round(float(array), digits)
    return [_r(v, digits) for v in array]


def _run(command: str, body: Callable[[], int]) -> int:
    try:
        return body()
    except USER_ERRORS as exc:
        print(f"legs {command}: error: {exc}", file=sys.stderr)
        return 2


def main_ground(argv: Sequence[str]) -> int:
    """`legs ground IMAGE "the red cup" [--json] [--annotate OUT.png] [--grounder auto|offline|chat] ...`."""
    parser = argparse.ArgumentParser(
        prog="legs ground", description="Set-of-Marks grounding of an instruction."
    )
    parser.add_argument("image", type=Path)
    parser.add_argument("instruction")
    parser.add_argument(
        "--grounder",
        default="auto",
        choices=["auto", "offline", "chat"],
        help="auto: chat when LEGS_VLM_BASE_URL (or --base-url) is set, else offline",
    )
    parser.add_argument("--base-url", help="OpenAI-compatible API base URL, e.g. http://localhost:8000/v1")
    parser.add_argument("--model", help="chat model name (default LEGS_VLM_MODEL or gpt-4o)")
    parser.add_argument(
        "--proposer",
        default="offline",
        choices=["offline", "sam2"],
        help="sam2 needs the sam2 package, LEGS_SAM2_CONFIG and LEGS_SAM2_CHECKPOINT",
    )
    parser.add_argument("--max-regions", type=int, default=20)
    parser.add_argument("--no-ocr", action="store_true", help="do not read text in the regions")
    parser.add_argument("--intrinsics", type=Path, help="with --camera-pose and --scene: kappa per map cell")
    parser.add_argument("--camera-pose")
    parser.add_argument("--scene", help="scene name or file: the map the cells belong to")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--annotate", type=Path, metavar="OUT.png", help="write the numbered marks here")
    args = parser.parse_args(list(argv))
    return _run("ground", lambda: _ground(args))


def _ground(args: argparse.Namespace) -> int:
    import dataclasses
    import time

    from .calibration import SHOW_THRESHOLD
    from .draw import draw_marks, read_rgb, write_rgb
    from .grounding import ground, load_models, make_grounder
    from .referring import parse_referring
    from .regions import Sam2Proposer, propose_regions
    from .settings import PerceptionSettings

    settings = PerceptionSettings.from_env()
    settings = dataclasses.replace(
        settings,
        vlm_base_url=args.base_url or settings.vlm_base_url,
        vlm_model=args.model or settings.vlm_model,
    )
    rgb = read_rgb(args.image)
    ocr = settings.ocr and not args.no_ocr
    started = time.perf_counter()
    grounder = make_grounder(args.grounder, settings)
    load_models(grounder, ocr)
    loaded = time.perf_counter()
    if args.proposer == "sam2":
        if not settings.sam2_config or not settings.sam2_checkpoint:
            raise ValueError("--proposer sam2 needs LEGS_SAM2_CONFIG and LEGS_SAM2_CHECKPOINT")
        regions = Sam2Proposer(settings.sam2_config, settings.sam2_checkpoint)(rgb, args.max_regions)
    else:
        regions = propose_regions(rgb, max_regions=args.max_regions)
    result = ground(rgb, args.instruction, grounder, regions, ocr=ocr, max_regions=args.max_regions)
    grounded = time.perf_counter()
    report: dict[str, Any] = {
        "image": str(args.image),
        "instruction": result.instruction,
        "referring": _referring_json(parse_referring(args.instruction)),
        "grounder": result.grounder,
        "best_mark": None if result.best is None else result.best + 1,
        "shown_marks": [i + 1 for i in result.shown()],
        "show_threshold": SHOW_THRESHOLD,
        "timing_s": {"load_models": _r(loaded - started), "ground": _r(grounded - loaded)},
    }
    marks = [
        {"mark": i + 1, "box": list(r.box), "kappa": _r(k), "text": r.text}
        for i, (r, k) in enumerate(zip(result.regions, result.kappa, strict=True))
    ]
    for mark, description in zip(marks, result.descriptions, strict=False):
        mark["description"] = description
    report["marks"] = marks
    if args.scene:
        report["kappa_by_cell"] = _kappa_cells(args, result)
    if args.annotate:
        highlight = None if result.best is None else result.best + 1
        write_rgb(args.annotate, draw_marks(rgb, [r.box for r in result.regions], highlight))
        report["annotated"] = str(args.annotate)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        shown = set(report["shown_marks"])
        for m in marks:
            best = (
                " <- best"
                if m["mark"] == report["best_mark"]
                else (" <- matches" if m["mark"] in shown else "")
            )
            print(f"mark {m['mark']:2d} kappa {m['kappa']:.3f} {m.get('description', m['box'])}{best}")
        timing = report["timing_s"]
        print(f"loading the models took {timing['load_models']:.2f} s, grounding {timing['ground']:.3f} s")
    return 0


def _referring_json(referring: Any) -> dict[str, Any]:
    """What the parser read in the instruction."""
    return {
        "noun": referring.noun,
        "kind": referring.kind,
        "colours": list(referring.colours),
        "relations": [repr(r) for r in referring.relations],
    }


def _kappa_cells(args: argparse.Namespace, result: Any) -> dict[str, float]:
    from ..world import load_scene
    from .camera import CameraPose, Intrinsics
    from .grounding import kappa_by_cell, mark_cells

    if not args.intrinsics or not args.camera_pose:
        raise ValueError("--scene needs --intrinsics and --camera-pose to place the marks on the map")
    world = load_scene(args.scene)
    cells = mark_cells(
        result.regions,
        Intrinsics.load(args.intrinsics),
        CameraPose.parse(args.camera_pose),
        world.cell_size,
        world.shape,
    )
    return {str(cell): _r(k) for cell, k in kappa_by_cell(cells, result.kappa).items()}


def main_transcribe(argv: Sequence[str]) -> int:
    """`legs transcribe AUDIO.wav [--model NAME|PATH] [--hotwords W ...] [--scene SCENE] [--json]`."""
    parser = argparse.ArgumentParser(prog="legs transcribe", description="Speech to text (faster-whisper).")
    parser.add_argument("audio", type=Path)
    parser.add_argument(
        "--model",
        help="faster-whisper model name (downloads) or CTranslate2 folder "
        "(default LEGS_WHISPER_MODEL, else the offline tiny.en)",
    )
    parser.add_argument("--hotwords", nargs="*", default=[], help="words to bias recognition toward")
    parser.add_argument("--scene", help="scene name or file: its object names become hotwords")
    parser.add_argument("--language", default="en")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(list(argv))
    return _run("transcribe", lambda: _transcribe(args))


def _transcribe(args: argparse.Namespace) -> int:
    from ..world import load_scene
    from .settings import PerceptionSettings
    from .speech import scene_hotwords, speech_recognizer

    hotwords = list(args.hotwords) + (scene_hotwords(load_scene(args.scene)) if args.scene else [])
    recognizer = speech_recognizer(args.model or PerceptionSettings.from_env().whisper_model)
    transcript = recognizer.transcribe(args.audio, hotwords=hotwords, language=args.language)
    if args.json:
        print(
            json.dumps(
                {
                    "text": transcript.text,
                    "language": transcript.language,
                    "duration_s": _r(transcript.duration_s),
                    "elapsed_s": _r(transcript.elapsed_s),
                    "model": recognizer.model,
                    "hotwords": hotwords,
                    "segments": [
                        {"start_s": _r(s.start_s), "end_s": _r(s.end_s), "text": s.text}
                        for s in transcript.segments
                    ],
                },
                indent=2,
            )
        )
    else:
        print(transcript.text)
    return 0


def main_eval_gesture(argv: Sequence[str]) -> int:
    """`legs eval gesture --dataset DIR [--json] [--config CFG] [--pose-model M]`: Table 1."""
    parser = argparse.ArgumentParser(prog="legs eval gesture", description="Table 1 on YouRefIt-format data.")
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--config", type=Path, help="LEGS config YAML (gesture group)")
    parser.add_argument("--pose-model", type=Path)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(list(argv))
    return _run("eval gesture", lambda: _eval_gesture(args))


def _eval_gesture(args: argparse.Namespace) -> int:
    import dataclasses

    from .dataset import load_samples
    from .gesture_eval import evaluate_gesture, format_table

    cfg = (LegsConfig.load(args.config) if args.config else LegsConfig()).gesture
    evaluation = evaluate_gesture(load_samples(args.dataset), cfg, args.pose_model)
    if args.json:
        print(
            json.dumps(
                {
                    "n_samples": evaluation.n_samples,
                    "n_detected": evaluation.n_detected,
                    "detection_rate": _r(evaluation.detection_rate),
                    "rows": [_r_tree(dataclasses.asdict(row)) for row in evaluation.rows],
                    "plane": "image (Table 1's metrics; Gesture Cone (3D) is the 3D cone projected)",
                    "spatial_3d": None
                    if evaluation.spatial is None
                    else _r_tree(dataclasses.asdict(evaluation.spatial)),
                    "config": dataclasses.asdict(cfg),
                },
                indent=2,
            )
        )
    else:
        print(format_table(evaluation))
        print(f"config: {dataclasses.asdict(cfg)}")
    return 0


def main_eval_grounding(argv: Sequence[str]) -> int:
    """`legs eval grounding --dataset DIR` (Table 2) or `--labels FILE [--rendered N]` (kappa on
    labelled frames: top-1, separation, calibration; `--fit OUT.yaml` fits the calibration first)."""
    parser = argparse.ArgumentParser(
        prog="legs eval grounding",
        description="Table 2 on YouRefIt-format data, or kappa on labelled frames.",
    )
    parser.add_argument("--dataset", type=Path, help="YouRefIt-format folder: the paper's Table 2")
    parser.add_argument(
        "--labels", type=Path, help="YAML of labelled real frames (grounding_data.load_labels)"
    )
    parser.add_argument(
        "--images", type=Path, help="folder of the labelled frames (default: the file's image_root)"
    )
    parser.add_argument(
        "--rendered", type=int, default=0, metavar="N", help="also N rendered rooms (and N/2 held out)"
    )
    parser.add_argument("--split", default="all", choices=["all", "fit", "held_out"])
    parser.add_argument(
        "--fit", type=Path, metavar="OUT.yaml", help="fit the calibration on the fit split first"
    )
    parser.add_argument("--calibration", type=Path, help="calibration file (default: the shipped one)")
    parser.add_argument("--reliability", type=Path, metavar="OUT.png", help="write the reliability diagram")
    parser.add_argument("--grounder", default="auto", choices=["auto", "offline", "chat"])
    parser.add_argument("--no-ocr", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(list(argv))
    if (args.dataset is None) == (args.labels is None and not args.rendered):
        parser.error("give --dataset (Table 2), or --labels and/or --rendered (kappa)")
    return _run("eval grounding", lambda: _eval_grounding(args) if args.dataset else _eval_kappa(args))


def _eval_grounding(args: argparse.Namespace) -> int:

    from .dataset import load_samples
    from .grounding import make_grounder
    from .grounding_eval import evaluate_grounding, format_table
    from .settings import PerceptionSettings

    settings = PerceptionSettings.from_env()
    grounder = make_grounder(args.grounder, settings)
    rows = evaluate_grounding(load_samples(args.dataset), grounder, ocr=settings.ocr and not args.no_ocr)
    return _print_rows(args.json, grounder.name, rows, format_table(rows))


def _eval_kappa(args: argparse.Namespace) -> int:
    import dataclasses

    from .calibration import fit, load_calibration
    from .embeddings import default_embedder
    from .grounding import OfflineGrounder, make_grounder
    from .grounding_data import frame_marks, load_labels, rendered_frames
    from .grounding_eval import evaluate_kappa, format_kappa_table, plot_reliability, summarise_kappa
    from .settings import PerceptionSettings

    settings = PerceptionSettings.from_env()
    frames = load_labels(args.labels, args.images) if args.labels else []
    frames += rendered_frames(range(args.rendered), "fit")
    frames += rendered_frames(range(RENDERED_HELD_OUT, RENDERED_HELD_OUT + args.rendered // 2), "held_out")
    marks = frame_marks(frames, ocr=settings.ocr and not args.no_ocr)
    if args.fit:
        provenance = _provenance(args, marks)
        calibration = fit([m for m in marks if m.frame.split == "fit"], default_embedder(), provenance)
        grounder: Any = OfflineGrounder(calibration=calibration)
    elif args.grounder == "offline" or (args.grounder == "auto" and not settings.vlm_base_url):
        grounder = OfflineGrounder(calibration=load_calibration(args.calibration))
    else:
        grounder = make_grounder(args.grounder, settings)
    outcomes = [o for o in evaluate_kappa(marks, grounder) if args.split in ("all", o.split)]
    rows = summarise_kappa(outcomes)
    if args.fit:
        calibration.provenance["results"] = [_r_tree(dataclasses.asdict(r)) for r in rows]
        calibration.save(args.fit)
    if args.reliability:
        plot_reliability(outcomes, args.reliability, f"kappa reliability ({grounder.name} grounder)")
    return _print_rows(args.json, f"{grounder.name}; split: {args.split}", rows, format_kappa_table(rows))


def _print_rows(as_json: bool, grounder: str, rows: Sequence[Any], table: str) -> int:
    """An evaluation's rows as JSON, or as its table under the grounder's name."""
    import dataclasses

    if as_json:
        print(
            json.dumps(
                {"grounder": grounder, "rows": [_r_tree(dataclasses.asdict(r)) for r in rows]}, indent=2
            )
        )
    else:
        print(f"grounder: {grounder}")
        print(table)
    return 0


RENDERED_HELD_OUT = 1000  # rendered rooms from this seed on are held out


def _provenance(args: argparse.Namespace, marks: Sequence[Any]) -> dict[str, Any]:
    """Where a fitted calibration's data came from (written into the calibration file)."""
    import datetime
    import hashlib
    import subprocess

    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=False)
    counts: dict[str, dict[str, int]] = {}
    for m in marks:
        row = counts.setdefault(
            f"{m.frame.source}/{m.frame.split}", {"frames": 0, "instructions": 0, "marks": 0}
        )
        row["frames"] += 1
        row["instructions"] += len(m.frame.instructions)
        row["marks"] += len(m.regions) * len(m.frame.instructions)
    return {
        "fitted": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "git_commit": commit.stdout.strip() or None,
        "command": "legs eval grounding " + " ".join(sys.argv[3:] if len(sys.argv) > 3 else []),
        "labels": str(args.labels) if args.labels else None,
        "labels_sha256": hashlib.sha256(args.labels.read_bytes()).hexdigest() if args.labels else None,
        "rendered": {
            "fit_seeds": [0, args.rendered],
            "held_out_seeds": [RENDERED_HELD_OUT, RENDERED_HELD_OUT + args.rendered // 2],
        },
        "fitted_on": "the fit split only; the results below are for every split",
        "counts": counts,
    }


def _r_tree(value: Any) -> Any:
    """_r applied through nested dicts, leaving strings and ints alone."""
    if isinstance(value, dict):
        return {k: _r_tree(v) for k, v in value.items()}
    if isinstance(value, str | int) and not isinstance(value, bool):
        return value
    return _r(value)
