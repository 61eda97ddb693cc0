"""Upload limits: size (413), type (415) and, for images, pixels (413), each with a message that says
what is accepted.

An image's pixel count is read from its header before anything decodes it: a 27 KB PNG can declare
15000 x 15000 pixels (675 MB to decode). Pillow's own decompression-bomb limit is set to the same
count, so that no other path decodes more.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass

from fastapi import HTTPException, UploadFile, status

MAX_REQUEST_BYTES = 16 * 1024 * 1024  # anything larger is refused before it is parsed
MAX_IMAGE_PIXELS = 4096 * 4096  # a 16 MP photo; about 50 MB as RGB
IMAGE_FORMATS = frozenset({"PNG", "JPEG", "WEBP"})


def check_image_header(data: bytes) -> None:
    """422 unless `data` starts like a PNG, JPEG or WebP image; 413 if its header declares more than
    MAX_IMAGE_PIXELS pixels. Reads the header only (`Image.open` is lazy)."""
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError:  # no Pillow: the perception endpoint answers 503 by itself
        return
    Image.MAX_IMAGE_PIXELS = MAX_IMAGE_PIXELS
    try:
        with Image.open(io.BytesIO(data), formats=sorted(IMAGE_FORMATS)) as image:
            size = (
                f"{image.width} x {image.height}" if image.width * image.height > MAX_IMAGE_PIXELS else None
            )
    except Image.DecompressionBombError:  # over twice the limit: Pillow refuses it from the header
        size = "over twice that many"
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT, f"file: not a PNG, JPEG or WebP image ({exc})"
        ) from None
    if size is not None:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE,
            f"file: at most {MAX_IMAGE_PIXELS:,} pixels (e.g. 4096 x 4096) are accepted; this image "
            f"declares {size}",
        )


@dataclass(frozen=True)
class UploadKind:
    what: str
    max_bytes: int
    types: frozenset[str]
    suffixes: frozenset[str] = frozenset()
    check: Callable[[bytes], None] | None = None  # raises HTTPException for content not accepted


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
IMAGE = UploadKind(
    "image", 8 * 1024 * 1024, frozenset({"image/png", "image/jpeg", "image/webp"}), check=check_image_header
)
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
    if kind.check is not None:
        kind.check(data)
    return data
