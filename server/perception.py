"""Speech and image gestures through legs_core.perception, run in the perception worker pool.

The heavy models (Whisper, MediaPipe) load on first use inside the pool's threads. When the
perception extra is not installed the endpoints answer 503 "perception not installed".
"""

from __future__ import annotations

import importlib
import io
import tempfile
from types import ModuleType

import numpy as np

from legs_core.config import GestureConfig
from legs_core.observation import GestureCone
from legs_core.world import World


class PerceptionUnavailable(RuntimeError):
    """A perception module or the model it needs is not installed."""


class NotAGesture(ValueError):
    """The image was read, but shows no usable pointing gesture (the message says why)."""


def _module(name: str) -> ModuleType:
    try:
        return importlib.import_module(f"legs_core.perception.{name}")
    except ImportError as exc:
        raise PerceptionUnavailable(
            f"perception not installed: legs_core.perception.{name} ({exc})"
        ) from None


def decode_image(data: bytes) -> np.ndarray:
    """RGB uint8 (H, W, 3) from PNG/JPEG/WebP bytes; ValueError if they are not an image."""
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError as exc:
        raise PerceptionUnavailable(f"perception not installed: image decoding ({exc})") from None

    try:
        with Image.open(io.BytesIO(data)) as image:
            return np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError) as exc:
        raise ValueError(f"file: not a decodable image ({exc})") from None


def transcribe(audio: bytes, suffix: str, world: World) -> str:
    """The words in an audio clip (blocking), biased towards the words of the scene's objects."""
    speech = _module("speech")
    with tempfile.NamedTemporaryFile(suffix=suffix) as clip:
        clip.write(audio)
        clip.flush()
        try:
            recognizer = speech.speech_recognizer()
            transcript = recognizer.transcribe(clip.name, hotwords=speech.scene_hotwords(world))
        except ImportError as exc:
            raise PerceptionUnavailable(f"perception not installed: speech model ({exc})") from None
        except speech.SpeechError as exc:
            raise ValueError(f"file: {str(exc).replace(clip.name, 'the recording')}") from None
    text: str = transcript.text
    return text


def image_gesture(data: bytes, map_T_camera: np.ndarray, cfg: GestureConfig) -> GestureCone:
    """The gesture cone in the map frame of a person pointing in an image taken by a camera at
    `map_T_camera` (blocking). NotAGesture when no arm points; ValueError for a bad image."""
    rgb = decode_image(data)
    pose, camera = _module("pose"), _module("camera")
    try:
        result = pose.point_from_frame(rgb, camera_pose=camera.CameraPose.from_matrix(map_T_camera), cfg=cfg)
    except (ImportError, FileNotFoundError) as exc:
        raise PerceptionUnavailable(f"perception not installed: pose model ({exc})") from None
    if isinstance(result, pose.NoGesture) or result.cone_map is None:
        raise NotAGesture(
            f"file: no pointing gesture found ({getattr(result, 'reason', 'no map-frame cone')})"
        )
    cone: GestureCone = result.cone_map
    return cone
