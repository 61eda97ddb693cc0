"""Spot camera images and intrinsics as the bridge's arrays."""

from __future__ import annotations

import cv2
import numpy as np
from bosdyn.api import image_pb2

from .base import RobotError


def decode_image(image: image_pb2.Image) -> np.ndarray:
    """An SDK Image (JPEG, or RAW grey/RGB/RGBA 8-bit) as an RGB uint8 array (H, W, 3)."""
    if image.format == image_pb2.Image.FORMAT_JPEG:
        decoded = cv2.imdecode(np.frombuffer(image.data, dtype=np.uint8), cv2.IMREAD_COLOR)
        if decoded is None:
            raise RobotError(f"camera image ({image.cols}x{image.rows}) is not a decodable JPEG")
        return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
    channels = {
        image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U8: 1,
        image_pb2.Image.PIXEL_FORMAT_RGB_U8: 3,
        image_pb2.Image.PIXEL_FORMAT_RGBA_U8: 4,
    }.get(image.pixel_format)
    if image.format != image_pb2.Image.FORMAT_RAW or channels is None:
        raise RobotError(f"unsupported camera image (format {image.format}, pixels {image.pixel_format})")
    pixels = np.frombuffer(image.data, dtype=np.uint8).reshape(image.rows, image.cols, channels)
    return np.repeat(pixels, 3, axis=2) if channels == 1 else pixels[:, :, :3].copy()


def intrinsics_of(source: image_pb2.ImageSource) -> np.ndarray:
    """The 3x3 pinhole matrix K of an image source."""
    if not source.HasField("pinhole"):
        raise RobotError(f"camera source {source.name!r} reports no pinhole intrinsics")
    k = source.pinhole.intrinsics
    return np.array(
        [
            [k.focal_length.x, k.skew.x, k.principal_point.x],
            [0.0, k.focal_length.y, k.principal_point.y],
            [0.0, 0.0, 1.0],
        ]
    )
