"""The pointing gesture and its cone, paper Eq. 6 and section 4.1.

Four single-vector representations end at the wrist: eye-, nose-, shoulder- and elbow-to-wrist.
The gesture cone has the wrist as apex and the mean of the cone's vectors (by default the paper's
eye, shoulder and elbow) as axis; its opening is the spread of those vectors, and
    P_g(o_g | s) = exp(-theta_diff^2 / 2 sigma_g^2),   sigma_g = max(sigma_min, k * spread)
where theta_diff is the angle between the axis and the ray from the wrist to the hypothesised
target point: the cell centre at the height of the object there, or the floor.

A cone read from one camera frame knows its direction across the image line of the arm far better
than along it: moving the arm's landmarks along their pixels' rays (the depth a single view cannot
measure) turns the axis within the plane through the camera centre, the wrist and the axis. Such a
cone carries that plane's normal and its own opening within the plane, sigma_depth >= sigma_g, and
theta_diff splits into its parts across (theta_x) and within (theta_d) that plane:
    P_g(o_g | s) = exp(-theta_x^2 / 2 sigma_g^2 - theta_d^2 / 2 sigma_depth^2)
which is Eq. 6 when sigma_depth = sigma_g (to second order in the angles); a cone without the
plane (a drawn ray, the simulation) is scored by Eq. 6 itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import GestureConfig
from ..world import World

REPRESENTATIONS = ("eye", "nose", "shoulder", "elbow")
CONE_VECTORS = ("eye", "shoulder", "elbow")


@dataclass(frozen=True)
class GestureCone:
    """A pointing cone in the map frame (metres): apex at the wrist, unit axis, sigma_g in radians."""

    apex: np.ndarray  # (3,)
    axis: np.ndarray  # (3,) unit
    sigma: float
    spread: float  # mean angle of the cone's vectors from the axis, radians
    sigma_depth: float | None = None  # opening within the plane the camera cannot resolve, radians
    depth_normal: np.ndarray | None = None  # (3,) unit normal of that plane


def with_depth_uncertainty(cone: GestureCone, camera_centre: np.ndarray, sigma_depth: float) -> GestureCone:
    """The cone with its opening within the plane through `camera_centre`, the apex and the axis
    widened to sqrt(sigma_g^2 + sigma_depth^2); unchanged when the axis points at the camera."""
    normal = np.cross(cone.apex - np.asarray(camera_centre, dtype=float), cone.axis)
    if np.linalg.norm(normal) < 1e-9:
        return cone
    total = float(np.hypot(cone.sigma, sigma_depth))
    return GestureCone(cone.apex, cone.axis, cone.sigma, cone.spread, total, unit(normal))


def unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float) / np.linalg.norm(v, axis=-1, keepdims=True)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in radians between vectors along the last axis (broadcasting)."""
    cos = np.sum(unit(a) * unit(b), axis=-1)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def gesture_cone(
    wrist: np.ndarray,
    vectors: Mapping[str, np.ndarray],
    cfg: GestureConfig,
    use: Sequence[str] = CONE_VECTORS,
) -> GestureCone:
    """The cone of Eq. 6 from single vectors ending at `wrist`; names not in `vectors` are skipped."""
    chosen = np.array([unit(vectors[name]) for name in use if name in vectors])
    if len(chosen) == 0:
        raise ValueError(f"no pointing vectors among {list(use)}; got {sorted(vectors)}")
    axis = unit(chosen.mean(axis=0))
    spread = float(angle_between(chosen, axis[None, :]).mean())
    sigma = max(np.radians(cfg.sigma_min_deg), cfg.spread_scale * spread)
    return GestureCone(np.asarray(wrist, dtype=float), axis, float(sigma), spread)


def single_vector_cone(wrist: np.ndarray, vector: np.ndarray, cfg: GestureConfig) -> GestureCone:
    """A fixed-opening cone around one representation (the paper's single-vector baselines)."""
    return GestureCone(
        np.asarray(wrist, dtype=float), unit(vector), float(np.radians(cfg.single_vector_opening_deg)), 0.0
    )


def cell_points(world: World) -> np.ndarray:
    """(H*W, 3) target point of each cell in metres: its centre, at its object's height or 0."""
    ys, xs = np.divmod(np.arange(world.n_cells), world.width)
    return np.stack(
        [(xs + 0.5) * world.cell_size, (ys + 0.5) * world.cell_size, world.height_map().ravel()],
        axis=1,
    )


def split_angles(cone: GestureCone, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta_x, theta_d) in radians of the rays from the apex to `points` (N, 3): across the
    cone's depth plane and, signed, within it (positive toward normal x axis)."""
    if cone.depth_normal is None:
        raise ValueError("this cone has no depth plane (sigma_depth is None)")
    rays = unit(np.atleast_2d(points) - cone.apex)
    n = cone.depth_normal
    across = np.arcsin(np.clip(rays @ n, -1.0, 1.0))
    within = rays - (rays @ n)[:, None] * n
    along = np.arctan2(within @ np.cross(n, cone.axis), within @ cone.axis)
    return across, along


def gesture_loglik(cone: GestureCone, points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) log P_g of Eq. 6 for each cell's target point (`cell_points`); split into its parts
    across and within the depth plane when the cone has one (module docstring)."""
    if cone.sigma_depth is None or cone.depth_normal is None:
        theta = angle_between(points - cone.apex, cone.axis[None, :])
        return (-(theta**2) / (2 * cone.sigma**2)).reshape(shape)
    across, along = split_angles(cone, points)
    return (-(across**2) / (2 * cone.sigma**2) - along**2 / (2 * cone.sigma_depth**2)).reshape(shape)


def sample_pointing_vectors(
    wrist: np.ndarray,
    target: np.ndarray,
    rng: np.random.Generator,
    aim_error_deg: float,
    vector_noise_deg: float,
) -> dict[str, np.ndarray]:
    """Simulated skeleton vectors of a person at `wrist` pointing at `target` (metres).

    The person's aim misses by a random rotation of about `aim_error_deg` (shared by all four
    vectors), and each landmark adds its own `vector_noise_deg` of jitter, as pose estimation does.
    """
    axis = _perturb(unit(target - wrist), np.radians(aim_error_deg), rng)
    return {name: _perturb(axis, np.radians(vector_noise_deg), rng) for name in REPRESENTATIONS}


def _perturb(direction: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Rotate a unit vector by an angle ~ |N(0, sigma)| about a uniformly random perpendicular axis."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = unit(np.cross(direction, helper))
    e2 = np.cross(direction, e1)
    phi = rng.uniform(0, 2 * np.pi)
    angle = abs(rng.normal(0.0, sigma))
    perp = np.cos(phi) * e1 + np.sin(phi) * e2
    return unit(np.cos(angle) * direction + np.sin(angle) * perp)
