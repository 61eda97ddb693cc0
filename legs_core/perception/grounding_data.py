"""Labelled frames for fitting and measuring Set-of-Marks kappa: real frames and rendered rooms.

A `LabelledFrame` is an image, the things in it (`Item`: box, kind, noun, colour words) and
instructions, each naming the items it refers to (several when the words fit several). Marks are
labelled through the items: a mark is an item when their boxes overlap (`grounding_eval.overlaps`).

- `load_labels(path)`: a YAML file of real frames (tests/perception/data/grounding_labels/);
- `rendered_frames(seeds)`: rooms drawn with OpenCV (a wall and a floor in perspective, a door,
  a window, a cabinet, people, things on the walls, one to six objects of one category in colours
  that repeat, and up to two unnamed things of another shape that no instruction means) with
  instructions from a speaker model that says what picks the target out among the objects its
  noun phrase fits (`speak`): its colour, its place ("second from the left"), its distance to the
  door, or nothing more when the noun phrase already fits several (an ambiguous instruction).
  Objects in one room share a category on purpose: telling a cup from a bottle by its looks
  needs a vision model the offline grounder does not have.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .colour_terms import colour_word
from .referring import NOUN_KIND, parse_referring


class LabelError(ValueError):
    """A label file that does not follow the expected layout."""


@dataclass(frozen=True)
class Item:
    """A labelled thing in a frame: box (x0, y0, x1, y1) in pixels, kind, noun, colour terms."""

    box: tuple[float, float, float, float]
    kind: str
    noun: str | None = None
    colours: tuple[str, ...] = ()


@dataclass(frozen=True)
class Instruction:
    text: str
    referents: tuple[str, ...]  # item names

    @property
    def ambiguous(self) -> bool:
        return len(self.referents) > 1


@dataclass(frozen=True)
class LabelledFrame:
    name: str
    split: str  # "fit" or "held_out"
    source: str  # "real" or "rendered"
    items: dict[str, Item]
    instructions: tuple[Instruction, ...]
    image_path: Path | None = None
    pixels: np.ndarray | None = field(default=None, repr=False, compare=False)

    def rgb(self) -> np.ndarray:
        if self.pixels is not None:
            return self.pixels
        from .draw import read_rgb

        assert self.image_path is not None
        return read_rgb(self.image_path)


def fits_noun_phrase(item: Item, text: str) -> bool:
    """Whether an item fits an instruction's noun phrase: its kind (an object when the noun is
    generic), its noun when the instruction names one, and every colour term it names
    (lightness modifiers aside)."""
    referring = parse_referring(text)
    if item.kind != (referring.kind or "object"):
        return False
    if referring.kind is not None and referring.noun != item.noun and item.kind == "object":
        return False
    terms = {colour_word(c) for c in item.colours}
    return all(c in terms for c in referring.colours if c not in ("dark", "light", "pale", "bright"))


def load_labels(path: str | Path, image_root: str | Path | None = None) -> list[LabelledFrame]:
    """Real frames from a YAML label file; images are found under `image_root` (default: the
    file's `image_root` entry, relative to the file)."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
        root = Path(image_root) if image_root else (path.parent / data["image_root"]).resolve()
        shared = [_instruction(i) for i in data.get("instructions", [])]
        frames = []
        for entry in data["frames"]:
            items = {name: _item(spec) for name, spec in entry["items"].items()}
            own = [_instruction(i) for i in entry.get("instructions", [])]
            frame = LabelledFrame(
                entry["image"], entry["split"], "real", items, tuple(shared + own), root / entry["image"]
            )
            _check(frame, path)
            frames.append(frame)
        return frames
    except (KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        if isinstance(exc, LabelError):
            raise
        raise LabelError(
            f"{path}: expected image_root, instructions and frames [{{image, split, items}}] ({exc!r})"
        ) from None


def _item(spec: dict) -> Item:
    x0, y0, x1, y1 = (float(v) for v in spec["box"])
    return Item((x0, y0, x1, y1), str(spec["kind"]), spec.get("noun"), tuple(spec.get("colours", ())))


def _instruction(spec: dict) -> Instruction:
    return Instruction(str(spec["text"]), tuple(spec["referents"]))


def _check(frame: LabelledFrame, path: Path) -> None:
    if frame.split not in ("fit", "held_out"):
        raise LabelError(f"{path}: frame {frame.name}: split must be fit or held_out, got {frame.split!r}")
    for instruction in frame.instructions:
        missing = [r for r in instruction.referents if r not in frame.items]
        if missing:
            raise LabelError(
                f"{path}: frame {frame.name}: {instruction.text!r} names unknown items {missing}"
            )


# --- rendered rooms -------------------------------------------------------------------------------

PALETTE = {
    "red": (200, 30, 35),
    "green": (40, 150, 60),
    "blue": (35, 70, 200),
    "yellow": (230, 200, 40),
    "orange": (235, 130, 30),
    "purple": (120, 50, 160),
    "pink": (235, 120, 170),
    "white": (240, 240, 236),
    "black": (30, 30, 32),
    "brown": (110, 70, 40),
}
FLOORS = ((70, 100, 130), (150, 118, 85), (118, 118, 120), (176, 166, 146), (90, 115, 92), (60, 62, 70))
DOORS = {"brown": (150, 112, 72), "white": (232, 230, 224), "grey": (135, 135, 140), "blue": (70, 95, 160)}
CATEGORIES = ("cup", "ball", "box", "bottle")
SIZES_M = {"cup": (0.12, 0.15), "ball": (0.2, 0.2), "box": (0.25, 0.22), "bottle": (0.08, 0.26)}


@dataclass(frozen=True)
class _Camera:
    width: int
    height: int
    horizon: float
    focal: float
    height_m: float = 1.2

    def floor_pixel(self, x_m: float, depth_m: float) -> tuple[float, float]:
        return (
            self.width / 2 + self.focal * x_m / depth_m,
            self.horizon + self.focal * self.height_m / depth_m,
        )

    def scale(self, depth_m: float) -> float:
        return self.focal / depth_m


def rendered_frames(seeds: Sequence[int], split: str) -> list[LabelledFrame]:
    """One rendered room per seed (module docstring), with its instructions."""
    return [render_room(seed, split) for seed in seeds]


def render_room(seed: int, split: str) -> LabelledFrame:
    import cv2

    rng = np.random.default_rng(seed)
    width, height = ((960, 540), (640, 480), (1280, 720))[seed % 3]
    camera = _Camera(width, height, height * rng.uniform(0.3, 0.42), width * rng.uniform(0.7, 0.9))
    wall = np.array([rng.uniform(170, 235)] * 3) + rng.uniform(-8, 8, 3)
    floor = np.array(FLOORS[rng.integers(len(FLOORS))], float) + rng.uniform(-12, 12, 3)
    rgb = np.zeros((height, width, 3), float)
    rgb[:] = wall
    back_wall = rng.uniform(4.5, 8.0)
    y_floor = int(camera.floor_pixel(0, back_wall)[1])
    rows = np.linspace(0.85, 1.1, height - y_floor)[:, None, None]
    rgb[y_floor:] = floor * rows
    items: dict[str, Item] = {}
    back = back_wall  # near, a door reaches the frame's top
    taken: list[tuple[float, float]] = []
    for name, chance in (("door", 0.8), ("window", 0.7), ("cabinet", 0.5)):
        if rng.uniform() < chance:
            items[name] = _draw_fixture(rgb, name, camera, back, rng, taken)
    _draw_clutter(rgb, camera, back, rng)
    placed: list[tuple[float, float, float, float]] = []
    for k in range(int(rng.integers(0, 3))):
        person = _draw_person(rgb, camera, rng, placed)
        if person is not None:
            items[f"person_{k}"] = person
    category = CATEGORIES[rng.integers(len(CATEGORIES))]
    colours = [str(c) for c in rng.choice(list(PALETTE), size=rng.integers(1, 4), replace=False)]
    for k in range(int(rng.integers(1, 7))):
        box = _draw_object(rgb, category, colours[int(rng.integers(len(colours)))], camera, rng, placed)
        if box is not None:
            items[f"{category}_{k}"] = Item(placed[-1], "object", category, (box[1],))
    for k in range(int(rng.integers(0, 3))):  # things of another kind that no instruction means
        other = CATEGORIES[(CATEGORIES.index(category) + 1 + int(rng.integers(3))) % len(CATEGORIES)]
        drawn = _draw_object(rgb, other, str(rng.choice(list(PALETTE))), camera, rng, placed)
        if drawn is not None:
            items[f"other_{k}"] = Item(placed[-1], "object", None, (drawn[1],))  # unnamed: never meant
    noisy = np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8)
    image = cv2.GaussianBlur(noisy, (3, 3), 0)
    said = {i.text: i for i in speak(items, (width, height), rng)}  # one of each text
    instructions = tuple(said.values())
    return LabelledFrame(f"rendered-{seed}", split, "rendered", items, instructions, None, image)


def _draw_fixture(
    rgb: np.ndarray,
    name: str,
    camera: _Camera,
    depth: float,
    rng: np.random.Generator,
    taken: list[tuple[float, float]],
) -> Item:
    """A door, window or cabinet on the back wall, in a free stretch of it."""
    import cv2

    scale = camera.scale(depth)
    size = {"door": (0.9, 2.1, 0.0), "window": (1.3, 1.2, 0.9), "cabinet": (0.8, 1.8, 0.0)}[name]
    w, h, lift = (v * scale * rng.uniform(0.9, 1.15) for v in size)
    for _ in range(20):  # a door may stand at the frame's edge, partly out of view
        x0 = rng.uniform(0.0, 1.0) * camera.width - w / 2
        if all(x0 + w < a or x0 > b for a, b in taken):
            break
    taken.append((x0 - 5, x0 + w + 5))
    y1 = camera.floor_pixel(0, depth)[1] - lift
    box = (int(x0), int(y1 - h), int(x0 + w), int(y1))
    if name == "door" and rng.uniform() < 0.4:
        return _side_door(rgb, camera, depth, rng)
    if name == "door":
        colour_name = list(DOORS)[rng.integers(len(DOORS))]
        colour = np.array(DOORS[colour_name], float)
        cv2.rectangle(rgb, box[:2], box[2:], colour.tolist(), -1)
        cv2.rectangle(rgb, box[:2], box[2:], (colour * 0.7).tolist(), max(1, int(w / 40)))
        cv2.circle(rgb, (int(x0 + 0.85 * w), int(y1 - 0.48 * h)), max(2, int(w / 25)), (60, 60, 60), -1)
        return Item(_clip(box, camera), "door", "door", (colour_name,))
    if name == "window":
        sky = np.array((200, 222, 245), float) + rng.uniform(-20, 10, 3)
        cv2.rectangle(rgb, box[:2], box[2:], sky.tolist(), -1)
        frame = (250, 250, 250)
        t = max(2, int(w / 30))
        cv2.rectangle(rgb, box[:2], box[2:], frame, t)
        cv2.line(rgb, (int(x0 + w / 2), box[1]), (int(x0 + w / 2), box[3]), frame, t)
        cv2.line(rgb, (box[0], int(y1 - h / 2)), (box[2], int(y1 - h / 2)), frame, t)
        return Item(_clip(box, camera), "window", "window", ())
    colour_name = ("white", "grey", "brown")[rng.integers(3)]
    colour = np.array(
        {"white": (225, 225, 220), "grey": (150, 150, 155), "brown": (120, 85, 55)}[colour_name]
    )
    cv2.rectangle(rgb, box[:2], box[2:], colour.tolist(), -1)
    cv2.line(rgb, (int(x0 + w / 2), box[1]), (int(x0 + w / 2), box[3]), (colour * 0.75).tolist(), 2)
    return Item(_clip(box, camera), "furniture", "cabinet", (colour_name,))


def _side_door(rgb: np.ndarray, camera: _Camera, depth: float, rng: np.random.Generator) -> Item:
    """A door in a side wall seen at a slant: a tall quadrilateral at the frame's left or right
    edge, from the floor to above the frame's top."""
    import cv2

    colour_name = list(DOORS)[rng.integers(len(DOORS))]
    colour = np.array(DOORS[colour_name], float)
    width, height = camera.width, camera.height
    near_x = rng.uniform(0.85, 1.0) * width
    far_x = near_x - rng.uniform(0.1, 0.18) * width
    near_foot, far_foot = rng.uniform(0.6, 0.8) * height, camera.floor_pixel(0, depth)[1] + 0.03 * height
    points = np.array(
        [[far_x, far_foot], [near_x, near_foot], [near_x, -0.1 * height], [far_x, 0.05 * height]]
    )
    if rng.uniform() < 0.5:
        points[:, 0] = width - points[:, 0]
    cv2.fillPoly(rgb, [points.astype(np.int32)], colour.tolist())
    handle = points[:2].mean(axis=0) * 0.55 + points[2:].mean(axis=0) * 0.45
    cv2.circle(rgb, (int(handle[0]), int(handle[1])), max(3, width // 150), (70, 70, 70), -1)
    x0, y0 = points.min(axis=0)
    x1, y1 = points.max(axis=0)
    return Item(_clip((int(x0), int(y0), int(x1), int(y1)), camera), "door", "door", (colour_name,))


def _clip(box: tuple[int, int, int, int], camera: _Camera) -> tuple[int, int, int, int]:
    return (max(box[0], 0), max(box[1], 0), min(box[2], camera.width), min(box[3], camera.height))


def _draw_clutter(rgb: np.ndarray, camera: _Camera, depth: float, rng: np.random.Generator) -> None:
    """Switch plates, signs and wall cameras: small things on the wall that are not objects."""
    import cv2

    scale = camera.scale(depth)
    y_floor = camera.floor_pixel(0, depth)[1]
    for _ in range(int(rng.integers(0, 5))):
        w, h = rng.uniform(0.06, 0.35, 2) * scale
        x, lift = rng.uniform(0, camera.width - w), rng.uniform(0.9, 2.4) * scale
        shade = float(rng.choice([40.0, 110.0, 200.0, 245.0]))
        colour = (np.array([shade] * 3) + rng.uniform(-10, 10, 3)).tolist()
        cv2.rectangle(rgb, (int(x), int(y_floor - lift - h)), (int(x + w), int(y_floor - lift)), colour, -1)


def _draw_person(
    rgb: np.ndarray,
    camera: _Camera,
    rng: np.random.Generator,
    placed: list[tuple[float, float, float, float]],
) -> Item | None:
    """A person standing on the floor: legs, a coat, arms and a head."""
    import cv2

    depth = rng.uniform(2.5, 5.5)
    u, v = camera.floor_pixel(rng.uniform(-0.4, 0.4) * depth, depth)
    s = camera.scale(depth)
    coat = (np.array([rng.uniform(20, 90)] * 3) + rng.uniform(-15, 15, 3)).tolist()
    trousers = (np.array([rng.uniform(15, 60)] * 3) + rng.uniform(-10, 10, 3)).tolist()
    skin = (np.array((205, 160, 130)) * rng.uniform(0.6, 1.05)).tolist()
    box = (u - 0.3 * s, v - 1.72 * s, u + 0.3 * s, v)
    if box[0] < 0 or box[2] > camera.width or box[1] < 0 or v > camera.height:
        return None
    cv2.rectangle(rgb, (int(u - 0.17 * s), int(v - 0.85 * s)), (int(u - 0.02 * s), int(v)), trousers, -1)
    cv2.rectangle(rgb, (int(u + 0.02 * s), int(v - 0.85 * s)), (int(u + 0.17 * s), int(v)), trousers, -1)
    cv2.rectangle(rgb, (int(u - 0.22 * s), int(v - 1.5 * s)), (int(u + 0.22 * s), int(v - 0.8 * s)), coat, -1)
    cv2.rectangle(rgb, (int(u - 0.3 * s), int(v - 1.45 * s)), (int(u - 0.22 * s), int(v - 0.9 * s)), coat, -1)
    cv2.rectangle(rgb, (int(u + 0.22 * s), int(v - 1.45 * s)), (int(u + 0.3 * s), int(v - 0.9 * s)), coat, -1)
    cv2.circle(rgb, (int(u), int(v - 1.6 * s)), int(0.11 * s), skin, -1)
    placed.append(box)
    return Item(box, "person", "person", ())


def _draw_object(
    rgb: np.ndarray,
    category: str,
    colour_name: str,
    camera: _Camera,
    rng: np.random.Generator,
    placed: list[tuple[float, float, float, float]],
) -> tuple[str, str] | None:
    """An object on the floor, apart from the others; None when no free place was found."""
    import cv2

    for _ in range(30):
        depth = rng.uniform(1.8, 4.8)
        u, v = camera.floor_pixel(rng.uniform(-0.45, 0.45) * depth, depth)
        size = rng.uniform(0.8, 1.4)
        w, h = (s * size * camera.scale(depth) for s in SIZES_M[category])
        box = (u - w / 2, v - h, u + w / 2, v)
        if box[0] < 2 or box[2] > camera.width - 2 or box[3] > camera.height - 2:
            continue
        if all(
            box[2] + 8 < b[0] or box[0] > b[2] + 8 or box[3] + 8 < b[1] or box[1] > b[3] + 8 for b in placed
        ):
            break
    else:
        return None
    colour = np.array(PALETTE[colour_name], float) * rng.uniform(0.85, 1.1) + rng.uniform(-10, 10, 3)
    shadow = (int(u), int(v)), (int(w * 0.7), max(2, int(h * 0.12)))
    cv2.ellipse(rgb, shadow[0], shadow[1], 0, 0, 360, (rgb[int(v) - 1, int(u)] * 0.6).tolist(), -1)
    x0, y0, x1, y1 = (round(c) for c in box)
    mask = np.zeros(rgb.shape[:2], np.uint8)
    if category == "ball":
        cv2.circle(mask, (int(u), int(v - h / 2)), int(w / 2), 1, -1)
    elif category == "cup":
        top = w * 0.35
        points = np.array([[x0, y1], [x1, y1], [u + top, y0], [u - top, y0]], np.int32)
        cv2.fillPoly(mask, [points], 1)
    elif category == "bottle":
        cv2.rectangle(mask, (x0, int(y0 + h * 0.3)), (x1, y1), 1, -1)
        cv2.rectangle(mask, (int(u - w * 0.2), y0), (int(u + w * 0.2), y1), 1, -1)
    else:
        cv2.rectangle(mask, (x0, y0), (x1, y1), 1, -1)
    ys, xs = np.nonzero(mask)
    shade = 1.0 - 0.2 * (xs - x0) / max(x1 - x0, 1)  # lit from the left
    rgb[ys, xs] = np.clip(colour[None] * shade[:, None], 0, 255)
    placed.append((float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)))
    return category, colour_name


# --- the speaker ---------------------------------------------------------------------------------

PHRASES = {
    "left": ("the {np} on the left", "the leftmost {np}", "the left {np}", "the {np} furthest to the left"),
    "right": ("the {np} on the right", "the rightmost {np}", "the right {np}", "the {np} on the far right"),
    "near": ("the {np} closest to me", "the nearest {np}", "the {np} in front"),
    "far": ("the {np} furthest away", "the {np} at the back", "the farthest {np}"),
    "big": ("the biggest {np}", "the large {np}", "the largest {np}"),
    "small": ("the smallest {np}", "the small {np}", "the little {np}"),
    "middle": ("the {np} in the middle", "the middle {np}"),
    "landmark": (
        "the {np} nearest the {landmark}",
        "the {np} by the {landmark}",
        "the {np} closest to the {landmark}",
    ),
}
ORDINAL_WORDS = {2: "second", 3: "third"}


def speak(items: dict[str, Item], size: tuple[int, int], rng: np.random.Generator) -> list[Instruction]:
    """Instructions for the room's objects: each picks its target out by what it has that the
    others its noun phrase fits lack, or names a noun phrase several fit (ambiguous)."""
    objects = {n: i for n, i in items.items() if i.kind == "object" and i.noun is not None}
    out: list[Instruction] = []
    for name in rng.permutation(list(objects)).tolist():
        target = objects[name]
        for with_colour in (True, False):
            np_text = f"{target.colours[0]} {target.noun}" if with_colour else str(target.noun)
            fits = [
                n
                for n, i in objects.items()
                if i.noun == target.noun and (not with_colour or i.colours == target.colours)
            ]
            if len(fits) == 1:
                out.append(Instruction(f"the {np_text}", (name,)))
                continue
            if rng.uniform() < 0.3:
                out.append(Instruction(f"the {np_text}", tuple(fits)))
            relation = _distinguishing(name, fits, items, size, rng)
            if relation is not None:
                key, landmark, rank = relation
                text = _phrase(key, rank, np_text, str(target.noun), landmark, rng)
                out.append(Instruction(text, (name,)))
    return out


def _distinguishing(
    name: str, fits: list[str], items: dict[str, Item], size: tuple[int, int], rng: np.random.Generator
) -> tuple[str, str | None, int] | None:
    """A relation that holds for `name` alone among `fits`, by a clear margin, picked at random."""
    width, height = size
    boxes = {n: items[n].box for n in fits}
    x = {n: (b[0] + b[2]) / 2 / width for n, b in boxes.items()}
    foot = {n: b[3] / height for n, b in boxes.items()}
    area = {n: np.log((b[2] - b[0]) * (b[3] - b[1])) for n, b in boxes.items()}
    options: list[tuple[str, str | None, int]] = []
    order = sorted(fits, key=lambda n: x[n])
    gaps = np.diff([x[n] for n in order])
    i = order.index(name)
    clear = all(g > 0.05 for g in gaps)
    if clear:
        if i == 0:
            options.append(("left", None, 1))
        if i == len(order) - 1:
            options.append(("right", None, 1))
        if 1 <= i <= 2 and len(order) >= 3:
            options.append(("left", None, i + 1))
        if 1 <= len(order) - 1 - i <= 2 and len(order) >= 3:
            options.append(("right", None, len(order) - i))
        if len(order) % 2 == 1 and i == len(order) // 2:
            options.append(("middle", None, 1))
    for key, values, margin, sign in (
        ("near", foot, 0.04, 1),
        ("far", foot, 0.04, -1),
        ("big", area, 0.5, 1),
        ("small", area, 0.5, -1),
    ):
        others = [sign * values[n] for n in fits if n != name]
        if sign * values[name] > max(others) + margin:
            options.append((key, None, 1))
    for landmark in ("door", "window", "cabinet"):
        if landmark in items:
            d = {n: _distance(boxes[n], items[landmark].box) / np.hypot(width, height) for n in fits}
            if d[name] + 0.08 < min(v for n, v in d.items() if n != name):
                options.append(("landmark", landmark, 1))
    return options[int(rng.integers(len(options)))] if options else None


def _distance(box: Sequence[float], other: Sequence[float]) -> float:
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    dx = max(other[0] - cx, cx - other[2], 0.0)
    dy = max(other[1] - cy, cy - other[3], 0.0)
    return float(np.hypot(dx, dy))


def _phrase(
    key: str, rank: int, np_text: str, noun: str, landmark: str | None, rng: np.random.Generator
) -> str:
    if rank > 1:
        side = "left" if key == "left" else "right"
        return f"the {ORDINAL_WORDS[rank]} {np_text} from the {side}"
    templates = PHRASES[key]
    template = templates[int(rng.integers(len(templates)))]
    return template.format(np=np_text, noun=noun if noun in NOUN_KIND else np_text, landmark=landmark)


# --- marks of labelled frames ---------------------------------------------------------------------


def mark_is(region_box: Sequence[float], item: Item) -> bool:
    """Whether a mark is (on) the item: at least half its box lies inside the item's. A shaded
    part of a cup is the cup (its foot stands in the cup's map cell); a floor region around the
    cup is not."""
    return _overlap(region_box, item.box)[0] >= 0.5


def mark_touches(region_box: Sequence[float], item: Item) -> bool:
    """Whether a mark overlaps the item at all (then it is no clear 'other' mark either)."""
    return _overlap(region_box, item.box)[0] > 0.1


def _overlap(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    area_a = max((a[2] - a[0]) * (a[3] - a[1]), 1e-9)
    area_b = max((b[2] - b[0]) * (b[3] - b[1]), 1e-9)
    return ix * iy / area_a, ix * iy / area_b


@dataclass(frozen=True)
class FrameMarks:
    """A labelled frame's marks (proposed once, with OCR text) and its pixels."""

    frame: LabelledFrame
    rgb: np.ndarray = field(repr=False)
    regions: tuple  # tuple[Region, ...]

    def kind_labels(self) -> list[int]:
        """Per mark: the index in calibration.KIND_CLASSES of the item it is, background when it
        is none or a person (the pose model, not the kind model, finds people)."""
        from .calibration import KIND_CLASSES

        out: list[int] = []
        for region in self.regions:
            kinds = [item.kind for item in self.frame.items.values() if mark_is(region.box, item)]
            kind = "object" if "object" in kinds else (kinds[0] if kinds else "background")
            out.append(KIND_CLASSES.index("background" if kind == "person" else kind))
        return out

    def referent_labels(self, instruction: Instruction) -> np.ndarray:
        items = [self.frame.items[r] for r in instruction.referents]
        return np.array([any(mark_is(r.box, i) for i in items) for r in self.regions], dtype=bool)

    def noun_phrase_labels(self, instruction: Instruction) -> np.ndarray:
        items = [i for i in self.frame.items.values() if fits_noun_phrase(i, instruction.text)]
        return np.array([any(mark_is(r.box, i) for i in items) for r in self.regions], dtype=bool)


def frame_marks(frames: Sequence[LabelledFrame], max_regions: int = 20, ocr: bool = True) -> list[FrameMarks]:
    """Each frame's marks as `grounding.ground` proposes them."""
    from .regions import attach_text, propose_regions, read_text

    out = []
    for frame in frames:
        rgb = frame.rgb()
        regions = propose_regions(rgb, max_regions=max_regions)
        if ocr:
            regions = attach_text(regions, read_text(rgb), max_regions)
        out.append(FrameMarks(frame, rgb, tuple(regions)))
    return out
