"""Perception timings on one CPU core, against the issue's targets (figures only, no assertions).

- pose and pointing per 1280x720 frame (target <= 100 ms): `--frame` with a person in it; without
  one, a generated frame with nobody (the detector's cost only);
- offline grounding per frame with 20 regions, as the server does it after its first frame
  (<= 300 ms, issue 18): the models loaded once (timed apart), then new instructions on
  `--grounding-frame` (default: a generated 1280x720 scene), with and without OCR;
- kappa for 50 candidates after warm-up (<= 50 ms): a new utterance against 50 descriptions;
- speech real-time factor (<= 0.5): espeak-ng audio of an instruction, when espeak-ng and sox exist.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

TARGETS = {"pose": 100.0, "grounding": 300.0, "kappa": 50.0, "speech_rtf": 0.5}
UTTERANCES = (
    "the red cup",
    "the blue bottle on the left",
    "my green mug",
    "that book near the window",
    "the small yellow box",
    "a white plate",
)


def main_bench(argv: Sequence[str]) -> int:
    """`legs bench perception [--frame IMAGE] [--repeats N] [--all-cores]`."""
    parser = argparse.ArgumentParser(prog="legs bench perception", description=__doc__.splitlines()[0])
    parser.add_argument("--frame", type=Path, help="a 1280x720 frame with a pointing person")
    parser.add_argument("--intrinsics", type=Path, help="the frame's intrinsics JSON")
    parser.add_argument("--grounding-frame", type=Path, help="a frame to ground instructions on")
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--all-cores", action="store_true", help="do not pin the process to one core")
    args = parser.parse_args(list(argv))
    if not args.all_cores:
        _one_core()
    print(f"perception benchmark ({'all cores' if args.all_cores else 'one core'}, {args.repeats} repeats)")
    _report("pose + pointing per frame", _bench_pose(args.frame, args.intrinsics, args.repeats), "ms", "pose")
    grounding_ms, ocr_free_ms = _bench_grounding(args.repeats, args.grounding_frame)
    _report("offline grounding, 20 regions, OCR", grounding_ms, "ms", "grounding")
    _report("offline grounding, 20 regions, no OCR", ocr_free_ms, "ms", "grounding")
    _report("kappa for 50 candidates (MiniLM, warm)", _bench_kappa(args.repeats), "ms", "kappa")
    rtf = _bench_speech(max(1, args.repeats // 3))
    if rtf is None:
        print("speech real-time factor: skipped (espeak-ng and sox are needed to make the audio)")
    else:
        _report("speech real-time factor (tiny.en int8)", rtf, "x", "speech_rtf")
    return 0


def _one_core() -> None:
    """Pin this process to one core; torch and the Whisper decoder use one thread."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time in milliseconds over `repeats` calls after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000 * float(np.median(times))


def _bench_pose(frame_path: Path | None, intrinsics_path: Path | None, repeats: int) -> float:
    from .camera import Intrinsics
    from .draw import read_rgb
    from .pose import point_from_frame

    if frame_path is None:
        print("  (no --frame: a frame with nobody in it, so this is the detector's cost only)")
        frame = np.full((720, 1280, 3), 180, np.uint8)
    else:
        frame = read_rgb(frame_path)
    k = Intrinsics.load(intrinsics_path) if intrinsics_path else None
    result = point_from_frame(frame, k)
    print(f"  frame: {frame.shape[1]}x{frame.shape[0]}, result: {type(result).__name__}")
    return _median_time(lambda: point_from_frame(frame, k), repeats)


def bench_scene(n_objects: int = 20, seed: int = 0) -> np.ndarray:
    """A 1280x720 room with `n_objects` coloured objects and one sign with text."""
    import cv2

    rng = np.random.default_rng(seed)
    frame = np.full((720, 1280, 3), (222, 218, 210), np.uint8)
    frame[400:] = (140, 132, 120)
    cv2.rectangle(frame, (980, 60), (1220, 150), (250, 250, 250), -1)
    cv2.putText(frame, "EXIT", (1010, 130), cv2.FONT_HERSHEY_SIMPLEX, 2.2, (30, 30, 30), 5)
    for i in range(n_objects - 1):
        x, y = 70 + (i % 8) * 140, 220 + (i // 8) * 170
        colour = tuple(int(c) for c in rng.integers(20, 235, 3))
        cv2.rectangle(frame, (x, y), (x + 60 + 5 * (i % 3), y + 70), colour, -1)
    return frame


def _bench_grounding(repeats: int, frame_path: Path | None) -> tuple[float, float]:
    from .draw import read_rgb
    from .grounding import OfflineGrounder, ground, load_models
    from .regions import propose_regions

    frame = read_rgb(frame_path) if frame_path else bench_scene()
    start = time.perf_counter()
    grounder = OfflineGrounder()
    load_models(grounder, ocr=True)
    print(f"  loading the models (MiniLM, calibration, OCR): {time.perf_counter() - start:.2f} s, once")
    start = time.perf_counter()
    ground(frame, "the first instruction", grounder, ocr=True)
    print(f"  first frame: {1000 * (time.perf_counter() - start):.0f} ms")
    print(f"  frame: {frame.shape[1]}x{frame.shape[0]}, {len(propose_regions(frame))} regions proposed")
    queries = iter([f"{u} {i}" for i in range(2 * repeats + 4) for u in GROUNDING_UTTERANCES])
    with_ocr = _median_time(lambda: ground(frame, next(queries), grounder, ocr=True), repeats)
    without = _median_time(lambda: ground(frame, next(queries), grounder, ocr=False), repeats)
    return with_ocr, without


GROUNDING_UTTERANCES = (  # new words each time (nothing cached), a landmark among them
    "the blue cup on the right",
    "the second cup from the left",
    "the cup nearest the door",
    "the red one",
)


def _bench_kappa(repeats: int) -> float:
    from .embeddings import default_embedder, similarity

    embedder = default_embedder()
    colours = ("red", "blue", "green", "white", "black", "yellow", "gray", "brown", "pink", "orange")
    things = ("cup", "mug", "bottle", "book", "plate")
    descriptions = [f"{c} {t}" for c in colours for t in things]
    similarity("warm-up", descriptions, embedder)  # fills the description cache
    queries = iter(f"{u} number {i}" for i in range(repeats + 1) for u in UTTERANCES[:1])
    print(f"  backend: {embedder.name}, {len(descriptions)} candidate descriptions")
    return _median_time(lambda: similarity(next(queries), descriptions, embedder), repeats)


def _bench_speech(repeats: int) -> float | None:
    from .speech import speech_recognizer

    if not (shutil.which("espeak-ng") and shutil.which("sox")):
        return None
    with tempfile.TemporaryDirectory() as folder:
        raw, wav = Path(folder) / "raw.wav", Path(folder) / "speech.wav"
        sentence = "find the red cup near the window and then bring me the blue bottle from the kitchen table"
        subprocess.run(["espeak-ng", "-s", "130", "-w", str(raw), sentence], check=True)
        subprocess.run(["sox", str(raw), "-r", "16000", "-c", "1", str(wav)], check=True)
        recognizer = speech_recognizer()
        recognizer.transcribe(wav)
        transcripts = [recognizer.transcribe(wav) for _ in range(repeats)]
    print(f"  audio: {transcripts[0].duration_s:.1f} s, text: {transcripts[0].text!r}")
    return float(np.median([t.real_time_factor for t in transcripts]))


def _report(label: str, value: float, unit: str, target: str) -> None:
    limit = TARGETS[target]
    verdict = "meets" if value <= limit else "MISSES"
    print(f"{label:42s} {value:8.2f} {unit:2s}  (target <= {limit:g} {unit}: {verdict})")
