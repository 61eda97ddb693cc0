"""kappa per mark as a calibrated probability that the mark is what the words refer to (Eq. 5).

A parsed instruction (`referring.Referring`) is checked against each mark in three steps, whose
weights `calibration.Calibration` holds (fitted on labelled frames, `calibration.yaml`):

1. Kind: P(kind | region) for the noun's kind (object, door, window, furniture, background) from
   a multinomial logistic model over the region's shape and colour (`region_features`); a person
   is the pose model's person box (`person_boxes`), a sign a region with OCR text.
2. Noun phrase: q_i = sigma(a . [log P(kind), sum log P(colour word), log lookalike] + b): how
   well mark i fits "the blue cup" (colour_terms gives P(word | colour); `lookalike` says whether
   another likely object has its shape, as the cups of a set do and a dog among them does not).
   Every mark that fits the words has a high q_i: four blue cups are four candidates, equally.
3. Relations, among the candidates: "the second from the left" holds for mark i when exactly one
   candidate lies left of it. With candidate j left of i with probability q_j sigma((s_i - s_j) / tau)
   along the relation's ordering key s, the count is Poisson-binomial and P(count = rank - 1) is
   exact (`ordinal_probability`). "Leftmost", "on the right", "nearest the door" and "the biggest"
   are rank 1 along x, x, the distance to the door, and the area. "The middle one" holds when the
   candidates on its two sides differ by at most one; "left of the person" is sigma along x from
   the person. A landmark that is not in view leaves its relation unchecked (probability 1).

kappa_i = sigma(c . [logit q_i, log P(relations_i), cos_i, text_i] + d), where cos_i is the MiniLM
cosine of the instruction with the mark's description and text_i that of the mark's OCR text.
When the words fit several marks equally, their kappas are equal: ambiguity is said, not guessed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .colour_terms import word_acceptability
from .referring import Middle, Ordinal, Referring, Side
from .regions import Region

LOG_FLOOR = np.log(1e-3)  # log-probabilities are clipped here: no single word vetoes a mark outright
TAU = {  # softness of "further along the key than" in each key's units
    "left": 0.02,  # fraction of the image width
    "right": 0.02,
    "top": 0.02,  # fraction of the image height
    "bottom": 0.02,
    "near": 0.01,  # foot height, fraction of the image height (lower in the image is nearer)
    "far": 0.01,
    "big": 0.15,  # log area
    "small": 0.15,
    "landmark": 0.02,  # distance to the landmark, fraction of the image diagonal
    "landmark_far": 0.02,
}
SIDE_TAU = 0.02  # "left of the person": fraction of the image width
FEATURES = (
    "log_area", "fill", "log_aspect", "contrast", "saturation", "value", "border", "foot_y", "on_floor",
    "brighter", "log_height", "top",
)  # fmt: skip
FLOOR_ROWS = 0.2  # the floor's colours are read off this bottom fraction of the frame
FLOOR_DE = 12.0  # a pixel within this CIE Lab distance of a floor colour is floor


@dataclass(frozen=True)
class MarkEvidence:
    """What the calibrated model combines for each of N marks (module docstring)."""

    log_kind: np.ndarray  # (N,)
    log_colour: np.ndarray  # (N,)
    log_lookalike: np.ndarray  # (N,)
    log_relations: np.ndarray  # (N,)
    cosine: np.ndarray  # (N,)
    text: np.ndarray  # (N,)


def region_features(rgb: np.ndarray, regions: Sequence[Region]) -> np.ndarray:
    """(N, len(FEATURES)) shape, colour and floor contact of each region, for the kind model."""
    from .colour_terms import hsv

    height, width = rgb.shape[:2]
    rows = []
    for r in regions:
        x0, y0, x1, y1 = r.box
        w, h = max(x1 - x0, 1), max(y1 - y0, 1)
        fill = min(r.area / (w * h), 1.0)
        border = float(x0 <= 1 or y0 <= 1 or x1 >= width - 1 or y1 >= height - 1)
        rows.append(
            [np.log10(max(r.area, 1.0) / (width * height)), fill, np.log(h / w), r.score / max(fill, 1e-3),
             0.0, 0.0, border, y1 / height, 0.0, 0.0, np.log(h / height), y0 / height]
        )  # fmt: skip
    features = np.array(rows, dtype=float).reshape(-1, len(FEATURES))
    if len(regions):
        features[:, 4:6] = hsv(np.array([r.mean_rgb for r in regions]))[:, 1:]
        features[:, 8] = floor_contact(rgb, regions)
        features[:, 9] = (
            features[:, 5] - np.median(rgb[::8, ::8].max(axis=2)) / 255.0
        )  # windows are brightest
    return features


def floor_contact(rgb: np.ndarray, regions: Sequence[Region]) -> np.ndarray:
    """(N,) fraction of a strip just below each region's box (a quarter of its height, at least
    3 pixels) that has one of the floor's colours: the three colour clusters of the frame's
    bottom FLOOR_ROWS. Things on the floor score high; things on a wall, and the floor itself
    (whose box reaches the frame's bottom), do not."""
    import cv2

    from .regions import quantise_colours

    height, width = rgb.shape[:2]
    step = max(1, round(max(height, width) / 320))
    small = np.ascontiguousarray(rgb[::step, ::step])
    lab = cv2.cvtColor(small.astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)
    bottom = lab[int(small.shape[0] * (1 - FLOOR_ROWS)) :].reshape(-1, 3)
    _, floor = quantise_colours(bottom.astype(np.float32), 3)
    out = np.zeros(len(regions))
    for i, r in enumerate(regions):
        x0, _, x1, y1 = (int(v) // step for v in r.box)
        y0 = max(int(r.box[1]) // step, 0)
        strip = lab[y1 : min(y1 + max(3, (y1 - y0) // 4), small.shape[0]), max(x0, 0) : x1 + 1]
        if strip.size:
            d2 = ((strip.reshape(-1, 1, 3) - floor[None]) ** 2).sum(axis=2).min(axis=1)
            out[i] = float((d2 <= FLOOR_DE**2).mean())
    return out


LOOKALIKE_SCALE = {"log_area": 0.3, "fill": 0.15, "log_aspect": 0.3}  # how far two of a kind differ


def lookalike(features: np.ndarray, p_object: np.ndarray) -> np.ndarray:
    """(N,) how well each mark's shape (area, fill, aspect) is matched by the other likely objects,
    if there are any: log((s_i + 0.05) / (o_i + 0.05)), where s_i = max over j != i of P(object_j)
    exp(-|f_i - f_j|^2 / 2) (on LOOKALIKE_SCALE units) and o_i = max over j != i of P(object_j).
    The cups of a set look alike (0), a dog among them does not (negative); a cup alone in view,
    with no other object to compare, is not marked down (0)."""
    columns = [FEATURES.index(name) for name in LOOKALIKE_SCALE]
    f = features[:, columns] / np.array(list(LOOKALIKE_SCALE.values()))
    d2 = ((f[:, None, :] - f[None]) ** 2).sum(axis=2)
    others = p_object[None, :] * (1 - np.eye(len(f)))
    support = (others * np.exp(-d2 / 2)).max(axis=1, initial=0.0)
    return np.log((support + 0.05) / (others.max(axis=1, initial=0.0) + 0.05))


def colour_log_probability(regions: Sequence[Region], colours: Sequence[str]) -> np.ndarray:
    """(N,) sum over the colour words of log P(word | region colour), clipped at LOG_FLOOR."""
    if not colours or not regions:
        return np.zeros(len(regions))
    accept = word_acceptability(np.array([r.mean_rgb for r in regions]), tuple(colours))
    return np.maximum(np.log(np.maximum(accept, 1e-12)), LOG_FLOOR).sum(axis=1)


def person_boxes(rgb: np.ndarray) -> list[tuple[float, float, float, float]]:
    """The box of the person the pose model finds (its visible landmarks, 10% margin), if any."""
    from .pose import pose_estimator

    skeleton = pose_estimator().detect(rgb)
    if skeleton is None:
        return []
    seen = skeleton.pixels[skeleton.visibility >= 0.5]
    if len(seen) < 4:
        return []
    (x0, y0), (x1, y1) = seen.min(axis=0), seen.max(axis=0)
    mx, my = 0.1 * (x1 - x0), 0.1 * (y1 - y0)
    return [(x0 - mx, y0 - my, x1 + mx, y1 + my)]


def inside_fraction(regions: Sequence[Region], boxes: Sequence[Sequence[float]]) -> np.ndarray:
    """(N,) the largest fraction of each region's box that lies inside one of `boxes`."""
    out = np.zeros(len(regions))
    for i, r in enumerate(regions):
        x0, y0, x1, y1 = r.box
        own = max((x1 - x0) * (y1 - y0), 1)
        for b in boxes:
            ix = max(0.0, min(x1, b[2]) - max(x0, b[0]))
            iy = max(0.0, min(y1, b[3]) - max(y0, b[1]))
            out[i] = max(out[i], ix * iy / own)
    return out


def ordinal_probability(q: np.ndarray, ahead: np.ndarray, rank: int, groups: np.ndarray) -> np.ndarray:
    """(N,) P(exactly rank - 1 candidates lie ahead of mark i). `q` (N,) are the candidate
    probabilities, `ahead[i, j]` the probability that j lies further along the key than i, and
    `groups` (N,) says which marks are parts of one thing (`touching_groups`): a thing counts
    once, when any of its marks is a candidate ahead, and i's own parts not at all. The count is
    a sum of independent Bernoullis (Poisson-binomial), its distribution computed exactly."""
    out = np.zeros(len(q))
    for i in range(len(q)):
        dist = np.zeros(rank)  # P(count = 0 .. rank-1); larger counts are not needed
        dist[0] = 1.0
        for pj in _group_probabilities(q * ahead[i], groups, groups[i]):
            dist[1:] = dist[1:] * (1 - pj) + dist[:-1] * pj
            dist[0] *= 1 - pj
        out[i] = dist[rank - 1]
    return out


def middle_probability(q: np.ndarray, right_of: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """(N,) P(|things right of i - things left of i| <= 1); right_of[i, j] = P(j right of i)."""
    n = len(q)
    out = np.zeros(n)
    for i in range(n):
        right = _group_probabilities(q * right_of[i], groups, groups[i])
        left = _group_probabilities(q * (1 - right_of[i]), groups, groups[i])
        dist = np.zeros(2 * n + 1)  # offset n: the difference right - left
        dist[n] = 1.0
        for r, le in zip(right, left, strict=True):
            scale = max(1.0, r + le)  # a thing with marks on both sides is on one of them
            r, le = r / scale, le / scale
            dist = dist * (1 - r - le) + np.roll(dist, 1) * r + np.roll(dist, -1) * le
        out[i] = dist[n - 1 : n + 2].sum()
    return out


def _group_probabilities(p: np.ndarray, groups: np.ndarray, own: int) -> list[float]:
    """P(some mark of each group other than `own` holds), marks independent."""
    return [1.0 - float(np.prod(1.0 - p[groups == g])) for g in np.unique(groups) if g != own]


def touching_groups(
    regions: Sequence[Region], image_size: tuple[int, int], gap: float = 0.004, size_ratio: float = 6.0
) -> np.ndarray:
    """(N,) group of each mark: marks of like size (box areas within `size_ratio`) whose boxes
    overlap or lie within `gap` of the image width of each other are parts of one thing (the lit
    and the shadowed side of a white cup); a floor region touching every cup joins none."""
    reach = gap * image_size[0]
    boxes = np.array([r.box for r in regions], dtype=float).reshape(-1, 4)
    log_area = np.log(np.maximum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]), 1.0))
    near = (
        (np.abs(log_area[:, None] - log_area[None, :]) <= np.log(size_ratio))
        & (boxes[:, None, 0] <= boxes[None, :, 2] + reach)
        & (boxes[None, :, 0] <= boxes[:, None, 2] + reach)
        & (boxes[:, None, 1] <= boxes[None, :, 3] + reach)
        & (boxes[None, :, 1] <= boxes[:, None, 3] + reach)
    )
    groups = np.arange(len(boxes))
    for _ in range(len(boxes)):  # propagate the smallest index through touching marks
        merged = np.where(near, groups[None, :], len(boxes)).min(axis=1)
        if (merged == groups).all():
            break
        groups = merged
    return groups


@dataclass(frozen=True)
class Frame:
    """The marks of one frame and what the relations need of them."""

    regions: tuple[Region, ...]
    image_size: tuple[int, int]

    @cached_property
    def groups(self) -> np.ndarray:
        return touching_groups(self.regions, self.image_size)

    @property
    def centres(self) -> np.ndarray:
        return np.array([r.centre for r in self.regions], dtype=float).reshape(-1, 2)

    def key_scores(self, key: str, landmark: np.ndarray | None = None) -> np.ndarray:
        """(N,) position along an ordering key; larger is further along it."""
        width, height = self.image_size
        centres = self.centres
        feet = np.array([r.foot[1] for r in self.regions], dtype=float) / height
        scores = {
            "left": lambda: -centres[:, 0] / width,
            "right": lambda: centres[:, 0] / width,
            "top": lambda: -centres[:, 1] / height,
            "bottom": lambda: centres[:, 1] / height,
            "near": lambda: feet,
            "far": lambda: -feet,
            "big": lambda: np.log([max(r.area, 1.0) for r in self.regions]),
            "small": lambda: -np.log([max(r.area, 1.0) for r in self.regions]),
        }
        if key in scores:
            return scores[key]()
        if landmark is None:
            raise ValueError(f"ordering key {key!r} needs a landmark")
        return -landmark if key == "landmark" else landmark

    def distances_to(self, boxes: np.ndarray) -> np.ndarray:
        """(N, M) distance from each mark's centre to each box, over the image diagonal."""
        c = self.centres
        dx = np.maximum(np.maximum(boxes[None, :, 0] - c[:, None, 0], c[:, None, 0] - boxes[None, :, 2]), 0)
        dy = np.maximum(np.maximum(boxes[None, :, 1] - c[:, None, 1], c[:, None, 1] - boxes[None, :, 3]), 0)
        return np.hypot(dx, dy) / np.hypot(*self.image_size)


@dataclass(frozen=True)
class Landmarks:
    """Where a named landmark may be: M candidate boxes, P(box is the landmark) for each, and
    which of the N marks is (mostly) that box, (N, M) bool."""

    boxes: np.ndarray  # (M, 4)
    p: np.ndarray  # (M,)
    same: np.ndarray  # (N, M)

    @property
    def present(self) -> float:
        return float(self.p.max()) if len(self.p) else 0.0


def relation_log_probability(
    frame: Frame,
    relations: Sequence[Ordinal | Middle | Side],
    q: np.ndarray,
    landmarks: dict[Referring, Landmarks],
) -> np.ndarray:
    """(N,) sum over the relations of log P(relation holds for mark i) (module docstring, step 3)."""
    total = np.zeros(len(frame.regions))
    for relation in relations:
        held = _relation(frame, relation, q, landmarks)
        total += np.maximum(np.log(np.maximum(held, 1e-12)), LOG_FLOOR)
    return total


def _relation(
    frame: Frame, relation: Ordinal | Middle | Side, q: np.ndarray, landmarks: dict[Referring, Landmarks]
) -> np.ndarray:
    if isinstance(relation, Middle):
        x = frame.key_scores("right")
        return middle_probability(q, _sigmoid((x[None, :] - x[:, None]) / TAU["right"]), frame.groups)
    if relation.landmark is None:
        assert isinstance(relation, Ordinal)
        s = frame.key_scores(relation.key)
        ahead = _sigmoid((s[None, :] - s[:, None]) / TAU[relation.key])
        return ordinal_probability(q, ahead, relation.rank, frame.groups)
    landmark = landmarks[relation.landmark]
    # the landmark is its likeliest box (a mark is not its own landmark): a weighted mean over
    # many half-likely boxes would put "the door" between the door and every wall panel
    likeliest = np.argmax(landmark.p[None, :] * ~landmark.same, axis=1)
    weights = np.eye(len(landmark.p))[likeliest] if len(landmark.p) else np.zeros((len(q), 0))
    if isinstance(relation, Side):
        held = _side(frame, relation.side, weights, landmark.boxes)
    else:
        distance = (frame.distances_to(landmark.boxes) * weights).sum(axis=1)
        s = frame.key_scores(relation.key, distance)
        ahead = _sigmoid((s[None, :] - s[:, None]) / TAU[relation.key])
        held = ordinal_probability(q, ahead, relation.rank, frame.groups)
    itself = (landmark.p[None, :] * landmark.same).max(axis=1, initial=0.0)
    return landmark.present * held * (1 - itself) + (1 - landmark.present)


def _side(frame: Frame, side: str, weights: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N,) P(mark i lies on `side` of the landmark), the landmark at its weighted place."""
    width, height = frame.image_size
    centres = frame.centres
    lx = weights @ ((boxes[:, 0] + boxes[:, 2]) / 2)
    ly = weights @ ((boxes[:, 1] + boxes[:, 3]) / 2)
    feet = np.array([r.foot[1] for r in frame.regions], dtype=float)
    landmark_foot = weights @ boxes[:, 3]
    offset = {
        "left": (lx - centres[:, 0]) / width,
        "right": (centres[:, 0] - lx) / width,
        "above": (ly - centres[:, 1]) / height,
        "below": (centres[:, 1] - ly) / height,
        "near": (feet - landmark_foot) / height,
        "far": (landmark_foot - feet) / height,
    }[side]
    return _sigmoid(offset / SIDE_TAU)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(x, -50, 50)))


def logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-6, 1 - 1e-6)
    return np.log(p / (1 - p))
