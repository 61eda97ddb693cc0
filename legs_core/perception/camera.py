"""The pinhole camera model that ties pixels to metres: intrinsics, camera pose, the floor plane.

Frames: the camera frame is OpenCV's (x right, y down, z forward, metres); the map frame is the
grid's (x east along columns, y north along rows, z up, origin at the grid's corner, the floor at
z = 0), as in `legs_core.observation.gesture.cell_points`. A camera pose is the 4x4 transform
T_map_cam taking camera-frame points to the map frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


class CameraError(ValueError):
    """Intrinsics or a camera pose that cannot be used."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels (no distortion: undistort frames before use)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "intrinsics") -> Intrinsics:
        try:
            values = {k: float(data[k]) for k in ("fx", "fy", "cx", "cy", "width", "height")}
        except KeyError as exc:
            raise CameraError(
                f"{source}: missing {exc.args[0]!r}; expected fx, fy, cx, cy, width, height"
            ) from None
        except (TypeError, ValueError):
            raise CameraError(f"{source}: fx, fy, cx, cy, width, height must be numbers") from None
        if values["fx"] <= 0 or values["fy"] <= 0:
            raise CameraError(
                f"{source}: focal lengths must be positive, got fx={values['fx']}, fy={values['fy']}"
            )
        if any(abs(d) > 1e-9 for d in data.get("distortion", [])):
            raise CameraError(f"{source}: non-zero distortion; undistort the frames and pass zero distortion")
        return cls(
            values["fx"],
            values["fy"],
            values["cx"],
            values["cy"],
            int(values["width"]),
            int(values["height"]),
        )

    @classmethod
    def from_matrix(cls, k: np.ndarray, width: int, height: int) -> Intrinsics:
        """Intrinsics from a 3x3 pinhole matrix K (as robots report it) and the frame's size."""
        m = np.asarray(k, dtype=float)
        if m.shape != (3, 3) or m[0, 0] <= 0 or m[1, 1] <= 0:
            raise CameraError(
                f"intrinsics: expected a 3x3 matrix K with positive focal lengths, got {m.tolist()}"
            )
        return cls(float(m[0, 0]), float(m[1, 1]), float(m[0, 2]), float(m[1, 2]), int(width), int(height))

    @classmethod
    def load(cls, path: str | Path) -> Intrinsics:
        return cls.from_dict(_read_json(path), source=str(path))

    @classmethod
    def guess(cls, width: int, height: int, hfov_deg: float = 69.0) -> Intrinsics:
        """Intrinsics for a frame with none given: principal point at the centre, a typical RGB-D
        camera's horizontal field of view (69 degrees, Intel RealSense D435 colour)."""
        f = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
        return cls(float(f), float(f), width / 2, height / 2, width, height)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """(N, 3) unit rays in the camera frame through pixel positions (N, 2)."""
        uv = np.atleast_2d(np.asarray(pixels, dtype=float))
        rays = np.stack(
            [(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy, np.ones(len(uv))], axis=1
        )
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def backproject(self, pixels: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points at metric depth z (N,) along the pixels' rays."""
        uv = np.atleast_2d(np.asarray(pixels, dtype=float))
        z = np.asarray(depth, dtype=float)
        return np.stack([(uv[:, 0] - self.cx) / self.fx * z, (uv[:, 1] - self.cy) / self.fy * z, z], axis=1)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) pixel positions of camera-frame points (N, 3); NaN for points behind the camera."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        z = np.where(p[:, 2] > 1e-6, p[:, 2], np.nan)
        return np.stack([self.fx * p[:, 0] / z + self.cx, self.fy * p[:, 1] / z + self.cy], axis=1)


@dataclass(frozen=True)
class Plane:
    """The plane n . x + d = 0 with unit normal n pointing up (away from the floor)."""

    normal: np.ndarray
    offset: float

    @classmethod
    def through(cls, point: np.ndarray, up: np.ndarray) -> Plane:
        n = np.asarray(up, dtype=float) / np.linalg.norm(up)
        return cls(n, float(-n @ np.asarray(point, dtype=float)))

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance above the plane of points (..., 3)."""
        return np.asarray(points, dtype=float) @ self.normal + self.offset

    def intersect(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(N, 3) points where rays o + t d (t > 0) meet the plane; NaN rows for rays that miss."""
        o = np.atleast_2d(np.asarray(origins, dtype=float))
        d = np.atleast_2d(np.asarray(directions, dtype=float))
        denom = d @ self.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -(o @ self.normal + self.offset) / denom
        t = np.where((np.abs(denom) > 1e-9) & (t > 0), t, np.nan)
        return o + t[:, None] * d


@dataclass(frozen=True)
class CameraPose:
    """T_map_cam: camera-frame points to map-frame points (metres)."""

    matrix: np.ndarray  # (4, 4)

    @classmethod
    def parse(cls, text: str) -> CameraPose:
        """A pose from a JSON file ({"matrix": 4x4} or 16 numbers) or 16 comma-separated numbers."""
        path = Path(text)
        values: Any = _read_json(path) if path.suffix == ".json" or path.exists() else text.split(",")
        if isinstance(values, dict):
            values = values.get("matrix", values.get("T_map_cam"))
        try:
            matrix = np.asarray(values, dtype=float).reshape(4, 4)
        except (TypeError, ValueError):
            raise CameraError(
                f"camera pose {text!r}: expected 16 numbers (a row-major 4x4 T_map_cam)"
            ) from None
        return cls.from_matrix(matrix)

    @classmethod
    def from_matrix(cls, matrix: np.ndarray) -> CameraPose:
        m = np.asarray(matrix, dtype=float)
        r = m[:3, :3]
        if (
            m.shape != (4, 4)
            or not np.allclose(r @ r.T, np.eye(3), atol=1e-3)
            or not np.allclose(m[3], [0, 0, 0, 1])
        ):
            raise CameraError(
                "camera pose: expected a rigid 4x4 transform (orthonormal rotation, last row 0 0 0 1)"
            )
        return cls(m)

    @classmethod
    def looking_at(cls, eye: np.ndarray, target: np.ndarray) -> CameraPose:
        """A level camera (no roll) at `eye` with its optical axis through `target`, map frame."""
        z = np.asarray(target, dtype=float) - np.asarray(eye, dtype=float)
        z /= np.linalg.norm(z)
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        m = np.eye(4)
        m[:3, :3] = np.stack([x, y, z], axis=1)
        m[:3, 3] = eye
        return cls(m)

    @property
    def rotation(self) -> np.ndarray:
        return self.matrix[:3, :3]

    @property
    def position(self) -> np.ndarray:
        return self.matrix[:3, 3]

    def to_map(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float) @ self.rotation.T + self.position

    def directions_to_map(self, vectors: np.ndarray) -> np.ndarray:
        return np.asarray(vectors, dtype=float) @ self.rotation.T

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, dtype=float) - self.position) @ self.rotation

    def floor(self) -> Plane:
        """The map's floor z = 0, expressed in the camera frame."""
        up = self.rotation.T @ np.array([0.0, 0.0, 1.0])
        return Plane(up, float(self.position[2]))


def cells_of(points_map: np.ndarray, cell_size: float, shape: tuple[int, int]) -> np.ndarray:
    """Flat cell index (row-major, row = y) of map points (N, 2+); -1 outside the grid or NaN."""
    p = np.atleast_2d(np.asarray(points_map, dtype=float))
    height, width = shape
    with np.errstate(invalid="ignore"):
        xs = np.floor(p[:, 0] / cell_size)
        ys = np.floor(p[:, 1] / cell_size)
        inside = (xs >= 0) & (xs < width) & (ys >= 0) & (ys < height)
    return np.where(inside, np.nan_to_num(ys) * width + np.nan_to_num(xs), -1).astype(int)


def _read_json(path: str | Path) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except OSError as exc:
        raise CameraError(f"{path}: cannot read ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise CameraError(f"{path}: not valid JSON ({exc})") from None
