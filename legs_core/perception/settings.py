"""Where perception finds its models and services: one typed settings object, read from the environment.

Nothing here downloads anything: the defaults are the offline models that ship in the package
(pose) or in pinned PyPI packages (MiniLM, Whisper tiny.en), and a chat-API grounder is used only
when a base URL is set.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

SHIPPED_POSE_MODEL = "pose_landmarker_full.task"


def shipped_pose_model() -> Path:
    """The PoseLandmarker bundle shipped as package data (models/README.md has its licence)."""
    return Path(str(resources.files("legs_core.perception") / "models" / SHIPPED_POSE_MODEL))


@dataclass(frozen=True)
class PerceptionSettings:
    """Model paths and service endpoints; `from_env` reads the LEGS_* variables named below."""

    pose_model: Path  # LEGS_POSE_MODEL: a MediaPipe PoseLandmarker .task file
    vlm_base_url: str | None = (
        None  # LEGS_VLM_BASE_URL, e.g. https://api.openai.com/v1 or http://localhost:8000/v1
    )
    vlm_model: str = "gpt-4o"  # LEGS_VLM_MODEL
    vlm_api_key: str | None = None  # LEGS_VLM_API_KEY, else OPENAI_API_KEY
    vlm_timeout_s: float = 60.0  # LEGS_VLM_TIMEOUT_S
    whisper_model: str | None = None  # LEGS_WHISPER_MODEL: a name ('tiny.en') or a CTranslate2 folder
    sam2_config: str | None = None  # LEGS_SAM2_CONFIG: SAM2 model config (with LEGS_SAM2_CHECKPOINT)
    sam2_checkpoint: Path | None = None  # LEGS_SAM2_CHECKPOINT
    ocr: bool = True  # LEGS_OCR=0 turns OCR of region text off

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> PerceptionSettings:
        env = os.environ if env is None else env
        checkpoint = env.get("LEGS_SAM2_CHECKPOINT")
        return cls(
            pose_model=Path(env.get("LEGS_POSE_MODEL") or shipped_pose_model()),
            vlm_base_url=env.get("LEGS_VLM_BASE_URL") or None,
            vlm_model=env.get("LEGS_VLM_MODEL") or "gpt-4o",
            vlm_api_key=env.get("LEGS_VLM_API_KEY") or env.get("OPENAI_API_KEY") or None,
            vlm_timeout_s=float(env.get("LEGS_VLM_TIMEOUT_S") or 60.0),
            whisper_model=env.get("LEGS_WHISPER_MODEL") or None,
            sam2_config=env.get("LEGS_SAM2_CONFIG") or None,
            sam2_checkpoint=Path(checkpoint) if checkpoint else None,
            ocr=(env.get("LEGS_OCR") or "1") not in ("0", "false", "no", "off"),
        )
