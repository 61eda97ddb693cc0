"""The decaying fan-shaped vision sensor, paper Eq. 4.

P_v(o_v = 1 | s) = p_max * exp(-theta_diff^2 / 2 sigma_theta^2) * exp(-(r - r0)^2 / 2 sigma_r^2)
for a cell inside the field of view, within the maximum range and in line of sight (obstacles
occlude); 0 elsewhere. theta_diff is the angle between the camera axis (the robot's heading) and
the direction to the cell centre, r the distance in metres.

An observation is the set of visible cells where an object was detected. The detector cannot tell
the target from a look-alike (the state is object-independent), so for a hypothesised target cell t
in the fan the likelihood ratio against "t is not the target" is
    detected:      p(t) / q(t)              not detected: (1 - p(t)) / (1 - q(t))
with q(t) = occ(t) * p(t) + (1 - occ(t)) * fp the chance of a detection at t when the target is
elsewhere; fp is the false-positive rate and occ(t) the probability that a look-alike stands at t.
Cells outside the fan: ratio 1. This is Eq. 4 turned into a normalisable observation model; its log
is what fusion adds.

occ starts at the density rho of look-alikes and is itself updated by Bayes after each LOOK
(`LookalikeMap`). That matters: seeing the same object ten times proves ten times that an object is
there, not that it is the target, so the evidence for t = A from repeated detections at A is
bounded by 1 / rho instead of growing without limit; without it the belief collapses onto the first
look-alike the robot sees. rho is learned as the robot looks (`LookalikeMap.density`): two objects
of the sought kind seen mean at least one look-alike, so each sighting then weighs less against
the human's words and pointing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import VisionConfig
from ..world import World


@dataclass(frozen=True)
class VisionObservation:
    """What one LOOK saw: the packed pose it was taken from and the cells with a detection."""

    pose: int
    detections: frozenset[int]


class FanSensor:
    """Eq. 4 for every pose of one world, precomputed as a compressed (CSR) table.

    `start[pose]:start[pose+1]` index `cells` (visible cell indices) and `p` (their P_v).
    """

    def __init__(self, world: World, cfg: VisionConfig) -> None:
        self.world = world
        self.cfg = cfg
        self.start, self.cells, self.p = _fan_tables(world, cfg)
        self.lookalike_density = lookalike_density(world, cfg)

    def fan(self, pose: int) -> tuple[np.ndarray, np.ndarray]:
        """Visible cells from a packed pose and their detection probabilities P_v."""
        lo, hi = self.start[pose], self.start[pose + 1]
        return self.cells[lo:hi], self.p[lo:hi]

    def loglik(self, obs: VisionObservation, lookalikes: LookalikeMap | None = None) -> np.ndarray:
        """(H, W) log-likelihood ratio of `obs` for each hypothesised target cell.

        With a `LookalikeMap` the ratio uses its occupancy (and the map is then updated by `obs`);
        without one, the prior density rho."""
        lo, hi = self.start[obs.pose], self.start[obs.pose + 1]
        cells, p = self.cells[lo:hi], self.p[lo:hi]
        seen = np.isin(cells, np.fromiter(obs.detections, dtype=np.int64, count=len(obs.detections)))
        if lookalikes is not None:
            return lookalikes.observe(cells, p, seen).reshape(self.world.shape)
        q = self.elsewhere(p, self.lookalike_density)
        out = np.zeros(self.world.n_cells)
        out[cells] = np.where(seen, np.log(p / q), np.log1p(-p) - np.log1p(-q))
        return out.reshape(self.world.shape)

    def occupancy(self, cells: np.ndarray | int, lookalikes: LookalikeMap | None) -> np.ndarray | float:
        """occ at `cells`: the map's, or the prior density rho without one."""
        return self.lookalike_density if lookalikes is None else lookalikes.occupancy[cells]

    def elsewhere(self, p: np.ndarray, occ: np.ndarray | float) -> np.ndarray:
        """q: the chance of a detection at a visible cell that is not the target's."""
        return occ * p + (1.0 - occ) * self.cfg.false_positive

    def known_lookalike_q(self, lookalikes: LookalikeMap | None, known: float = 0.5) -> np.ndarray:
        """For every entry of the fan table, the chance of detecting a look-alike already seen there
        (occupancy >= `known`), else 0: the planners' model of detections that are not the target.
        Unseen look-alikes and false positives are left out of planning; modelling them at their
        prior rates would make nearly every simulated LOOK report something."""
        if lookalikes is None:
            return np.zeros_like(self.p)
        occ = lookalikes.occupancy[self.cells]
        return np.where(occ >= known, occ, 0.0) * self.p

    def sample(
        self,
        pose: int,
        object_cells: np.ndarray,
        rng: np.random.Generator,
        confusers: np.ndarray | None = None,
    ) -> VisionObservation:
        """Draw a LOOK's detections: each visible object of the sought category with P_v, each
        visible object of another category (`confusers`) with confusion x P_v, each empty visible
        cell with fp. One uniform draw per visible cell whatever stands there, so the noise of a
        LOOK does not depend on where the objects are."""
        cells, p = self.fan(pose)
        chance = np.where(np.isin(cells, object_cells), p, self.cfg.false_positive)
        if confusers is not None and confusers.size:
            chance = np.where(np.isin(cells, confusers), self.cfg.confusion * p, chance)
        hits = cells[rng.random(len(cells)) < chance]
        return VisionObservation(pose, frozenset(int(c) for c in hits))


class LookalikeMap:
    """occ(c): the probability that a look-alike of the target (not the target) stands at cell c,
    from every LOOK so far, and rho, how densely look-alikes stand.

    Each cell keeps its Bayes factor BF(c) = L1(c) / L0(c): the likelihood of its LOOKs with an
    object there (detected with p, missed with 1 - p) over without (fp, 1 - fp). Then
    occ(c) = rho BF / (1 + rho (BF - 1)), and the LOOKs' likelihood for target cell t against a
    common constant is V(t) = log BF(t) - log(1 + rho (BF(t) - 1)), Eq. 4 over all LOOKs at once.
    """

    def __init__(self, world: World, cfg: VisionConfig) -> None:
        self.cfg = cfg
        self.free_cells = max(1, int((~world.obstacles).sum()))
        self.log_bf = np.zeros(world.n_cells)
        self.log_missed = np.zeros(world.n_cells)  # log of the chance an object there went unseen
        self.looked = 0.0  # sum over cells of 1 - exp(log_missed): cells' worth of room looked at
        self.density = lookalike_density(world, cfg)
        self._v = np.zeros(world.n_cells)  # V(t) at the current density: what the LOOKs say of t

    @property
    def occupancy(self) -> np.ndarray:
        """occ(c) for every cell."""
        return _occupancy(self.density, self.log_bf)

    def observe(self, cells: np.ndarray, p: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """Add one LOOK (its visible cells, their P_v, which were detected); return its
        log-likelihood for every target cell: the change it makes to V, rho's included."""
        fp = self.cfg.false_positive
        self.log_bf[cells] += np.where(seen, np.log(p / fp), np.log1p(-p) - np.log1p(-fp))
        missed = self.log_missed[cells]
        self.looked += float((np.exp(missed) * p).sum())  # 1 - e^(m + log(1 - p)) - (1 - e^m)
        self.log_missed[cells] = missed + np.log1p(-p)
        rho = self._learn_density()
        before = self._v
        if rho == self.density:
            self._v = before.copy()
            self._v[cells] = _target_loglik(rho, self.log_bf[cells])
        else:
            self.density = rho
            self._v = _target_loglik(rho, self.log_bf)
        return self._v - before

    def _learn_density(self) -> float:
        """rho from a Gamma prior on the room's count of look-alikes, shape 1 (as uncertain as an
        exponential) and mean `expected_lookalikes`: after k look-alikes found in a fraction f of
        the room, the count's posterior mean is (1 + k) / (1 / expected + f). k counts the cells
        where an object has been seen (occupancy >= 0.5, as `FanSensor.known_lookalike_q`) less
        one, the target; f sums, over cells, the chance that an object there would have been seen."""
        rate = 1.0 / max(self.cfg.expected_lookalikes, 1e-6) + self.looked / self.free_cells
        rho = self.density
        for _ in range(2):  # occupancy depends on rho, and k on occupancy
            found = max(0, int((self.log_bf >= np.log1p(-rho) - np.log(rho)).sum()) - 1)
            rho = min(0.5, max(1e-6, (1 + found) / rate / self.free_cells))
        return rho


def _target_loglik(rho: float, log_bf: np.ndarray) -> np.ndarray:
    """V = log BF - log(1 + rho (BF - 1)), without overflow."""
    return log_bf - np.logaddexp(np.log1p(-rho), np.log(rho) + log_bf)


def _occupancy(rho: float, log_bf: np.ndarray) -> np.ndarray:
    """rho BF / (1 + rho (BF - 1)) for log BF, without overflow: the logistic of logit(rho) + log BF."""
    x = np.log(rho) - np.log1p(-rho) + log_bf
    return np.exp(x - np.logaddexp(0.0, x))


def object_probability(target_belief: float, occupancy: float) -> float:
    """P(an object of the sought kind stands at a cell) = b + (1 - b) occ: the target is there, or
    it is elsewhere and a look-alike is. It stays low after a false positive, where a real
    object's next detections would have followed."""
    return target_belief + (1.0 - target_belief) * occupancy


def lookalike_density(world: World, cfg: VisionConfig) -> float:
    """rho: the prior chance that a free cell holds a look-alike, from how many a scene is expected
    to have; scale-free, so a 5x5 room and a 50x50 hall expect the same number."""
    return min(0.5, cfg.expected_lookalikes / max(1, int((~world.obstacles).sum())))


def detection_probability(cfg: VisionConfig, theta_diff: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Eq. 4 inside the fan: Gaussian decay in angle (radians) and range (metres)."""
    sigma_theta = np.radians(cfg.sigma_theta_deg)
    return (
        cfg.p_max
        * np.exp(-(theta_diff**2) / (2 * sigma_theta**2))
        * np.exp(-((r - cfg.r0) ** 2) / (2 * cfg.sigma_r**2))
    )


def _fan_tables(world: World, cfg: VisionConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    reach = int(np.ceil(cfg.max_range / world.cell_size))
    offsets = np.array(
        [(dx, dy) for dy in range(-reach, reach + 1) for dx in range(-reach, reach + 1) if (dx, dy) != (0, 0)]
    )
    dist = np.hypot(offsets[:, 0], offsets[:, 1]) * world.cell_size
    offsets, dist = offsets[dist <= cfg.max_range], dist[dist <= cfg.max_range]
    bearing = np.arctan2(offsets[:, 1], offsets[:, 0])
    half_fov = np.radians(cfg.fov_deg) / 2
    los = _line_of_sight(world, offsets)  # (n_cells, n_offsets)
    xs = np.arange(world.n_cells) % world.width
    ys = np.arange(world.n_cells) // world.width

    counts, cell_chunks, p_chunks = [], [], []
    for cell in range(world.n_cells):
        tx, ty = xs[cell] + offsets[:, 0], ys[cell] + offsets[:, 1]
        visible = los[cell] & (tx >= 0) & (tx < world.width) & (ty >= 0) & (ty < world.height)
        visible[visible] &= ~world.obstacles[ty[visible], tx[visible]]
        for heading in range(4):
            theta_diff = np.abs(np.angle(np.exp(1j * (bearing - heading * np.pi / 2))))
            keep = visible & (theta_diff <= half_fov + 1e-9)
            cell_chunks.append((ty[keep] * world.width + tx[keep]).astype(np.int64))
            p_chunks.append(detection_probability(cfg, theta_diff[keep], dist[keep]))
            counts.append(int(keep.sum()))
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return start, np.concatenate(cell_chunks), np.concatenate(p_chunks)


def _line_of_sight(world: World, offsets: np.ndarray) -> np.ndarray:
    """(n_cells, n_offsets) True where no obstacle lies strictly between the two cell centres."""
    n_samples = int(np.abs(offsets).max()) * 4 + 1
    t = np.linspace(0.0, 1.0, n_samples + 2)[1:-1]  # exclude both end cells
    xs = np.arange(world.n_cells) % world.width
    ys = np.arange(world.n_cells) // world.width
    # sample points (n_offsets, n_samples) relative to the origin cell centre
    px = np.rint(offsets[:, None, 0] * t[None, :]).astype(np.int64)
    py = np.rint(offsets[:, None, 1] * t[None, :]).astype(np.int64)
    padded = np.pad(world.obstacles, 1, constant_values=False)
    sx = xs[:, None, None] + px[None] + 1
    sy = ys[:, None, None] + py[None] + 1
    sx = np.clip(sx, 0, world.width + 1)
    sy = np.clip(sy, 0, world.height + 1)
    end = (px == offsets[:, None, 0]) & (py == offsets[:, None, 1])
    start = (px == 0) & (py == 0)
    blocked = padded[sy, sx] & ~(end | start)[None]
    return ~blocked.any(axis=2)
