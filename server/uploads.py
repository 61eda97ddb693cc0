"""Upload limits: size (413) and type (415), each with a message that says what is accepted."""

from __future__ import annotations

from dataclasses import dataclass

from fastapi import HTTPException, UploadFile, status

MAX_REQUEST_BYTES = 16 * 1024 * 1024  # anything larger is refused before it is parsed


@dataclass(frozen=True)
class UploadKind:
    what: str
    max_bytes: int
    types: frozenset[str]
    suffixes: frozenset[str] = frozenset()


AUDIO = UploadKind(
    "audio",
    10 * 1024 * 1024,
    frozenset(
        {
            "audio/webm",
            "audio/ogg",
            "audio/wav",
            "audio/x-wav",
            "audio/wave",
            "audio/mpeg",
            "audio/mp4",
            "audio/flac",
            "video/webm",
        }
    ),
)
IMAGE = UploadKind("image", 8 * 1024 * 1024, frozenset({"image/png", "image/jpeg", "image/webp"}))
SCENE = UploadKind(
    "scene",
    1024 * 1024,
    frozenset({"application/json", "application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml"}),
    frozenset({".json", ".yaml", ".yml"}),
)


async def read_upload(upload: UploadFile, kind: UploadKind) -> bytes:
    """The upload's bytes, or 415 for a type not accepted, 413 for one too large."""
    content_type = (upload.content_type or "").split(";")[0].strip().lower()
    name = (upload.filename or "").lower()
    if content_type not in kind.types and not any(name.endswith(s) for s in kind.suffixes):
        accepted = ", ".join(sorted(kind.types | kind.suffixes))
        raise HTTPException(
            status.HTTP_415_UNSUPPORTED_MEDIA_TYPE,
            f"{kind.what} upload of type {content_type or 'unknown'!r} not accepted; send one of {accepted}",
        )
    data = await upload.read(kind.max_bytes + 1)
    if len(data) > kind.max_bytes:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE,
            f"{kind.what} upload larger than {kind.max_bytes // (1024 * 1024)} MiB",
        )
    if not data:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, f"file: the {kind.what} upload is empty")
    return data
