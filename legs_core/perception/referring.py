"""Referring expressions parsed into what Set-of-Marks grounding can check on a frame's marks.

`parse_referring("the second blue cup from the left")` gives a `Referring`: the head noun and its
kind, the colour words, and the spatial relations, each one of three forms:
- `Ordinal(key, rank)`: the rank-th matching mark along an ordering key, counted from its end:
  "leftmost" / "the left one" / "on the left" (key left, rank 1), "second from the right" (right,
  2), "nearest the door" (landmark, 1, with the door as a `Referring`), "closest to me" (near, 1),
  "the biggest" (big, 1);
- `Middle()`: as many matching marks on its left as on its right ("the middle one");
- `Side(side, landmark)`: beside a landmark ("left of the person", "in front of the cabinet").
Words the parser does not know are left to the embedding score (`grounding`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .colour_terms import colour_word

# fmt: off
KINDS: dict[str, tuple[str, ...]] = {
    "object": (
        "cup", "mug", "glass", "bottle", "can", "ball", "box", "book", "toy", "bowl", "plate", "phone",
        "laptop", "bag", "shoe", "hat", "block", "cone", "jar", "vase", "plant", "pot", "remote",
        "container", "tumbler", "flask", "thermos", "pen", "marker", "cube", "bucket", "basket",
    ),
    "person": (
        "person", "man", "woman", "lady", "guy", "human", "kid", "child", "boy", "girl", "someone",
        "people", "men", "women", "persons",
    ),
    "door": ("door", "doorway", "exit", "entrance"),
    "window": ("window",),
    "furniture": (
        "cabinet", "cupboard", "shelf", "table", "chair", "desk", "couch", "sofa", "bed", "fridge",
        "wardrobe", "locker", "counter",
    ),
    "sign": ("sign", "poster", "label", "picture", "painting", "text"),
}
GENERIC = frozenset({"one", "thing", "object", "item", "stuff"})
ORDINALS = {
    "first": 1, "1st": 1, "second": 2, "2nd": 2, "third": 3, "3rd": 3, "fourth": 4, "4th": 4,
    "fifth": 5, "5th": 5,
}
CAMERA = r"(?:me|you|us|here|the camera|the robot|yourself|myself)"
SIDE_WORDS = {"left": "left", "right": "right", "top": "top", "upper": "top", "bottom": "bottom",
              "lower": "bottom", "front": "near", "back": "far", "rear": "far"}
OPPOSITE = {"left": "right", "right": "left", "top": "bottom", "bottom": "top", "near": "far",
            "far": "near", "big": "small", "small": "big", "landmark": "landmark_far",
            "landmark_far": "landmark"}
BIG = frozenset({"big", "biggest", "large", "largest", "bigger", "larger", "tall", "tallest", "taller"})
SMALL = frozenset({"small", "smallest", "little", "tiny", "smaller", "short", "shortest", "shorter"})
# fmt: on
NOUN_KIND = {noun: kind for kind, nouns in KINDS.items() for noun in nouns}
NEAR_WORDS = r"(?:nearest|closest|next|near|nearer|close|closer|by|beside|besides|alongside)"
FAR_WORDS = r"(?:farthest|furthest|far|farther|further)"


@dataclass(frozen=True)
class Referring:
    """What the words say about the referent (module docstring)."""

    text: str
    noun: str | None = None  # the head noun as said, singular ('cup'); None: 'the one', 'it'
    kind: str | None = None  # its coarse kind (KINDS); None when the noun is generic or unknown
    colours: tuple[str, ...] = ()  # colour terms and modifiers (colour_terms.TERMS / MODIFIERS)
    relations: tuple[Ordinal | Middle | Side, ...] = field(default=())


@dataclass(frozen=True)
class Ordinal:
    """The rank-th matching mark counted from the `key` end (keys: OPPOSITE's)."""

    key: str
    rank: int = 1
    landmark: Referring | None = None  # keys 'landmark' / 'landmark_far' only


@dataclass(frozen=True)
class Middle:
    """As many matching marks on the left as on the right."""


@dataclass(frozen=True)
class Side:
    """On the `side` (left, right, above, below, near (in front of), far (behind)) of a landmark."""

    side: str
    landmark: Referring


def parse_referring(text: str) -> Referring:
    """The noun, colours and relations of an instruction (module docstring)."""
    words = _normalise(text)
    relations: list[Ordinal | Middle | Side] = []
    words = _take_landmarks(words, relations)
    words = _take_ordinals(words, relations)
    words = _take_places(words, relations)
    noun, kind, colours = _noun_phrase(words)
    return Referring(text, noun, kind, colours, tuple(relations))


def _normalise(text: str) -> str:
    words = re.sub(r"[^a-z0-9 ]+", " ", text.lower().replace("-", " "))
    for old, new in (
        (r"\bcenter\b", "centre"),
        (r"\b(left|right) ?hand( side)?\b", r"\1"),
        (r"\b(left|right) side\b", r"\1"),
        (r"\b(left|right) most\b", r"\1most"),
        (r"\bnext to\b", "next"),
        (r"\bclose to\b", "close"),
        (r"\bin front of\b", "before"),
        (r"\bon top of\b", "above"),
        (r"\baway from\b", "far from"),
    ):
        words = re.sub(old, new, words)
    return " ".join(words.split())


def _take_landmarks(words: str, relations: list[Ordinal | Middle | Side]) -> str:
    """Relations to a named landmark, or to the camera ('closest to me'), removed from `words`."""

    def camera(match: re.Match[str]) -> str:
        relations.append(Ordinal("far" if re.match(FAR_WORDS, match.group(1)) else "near"))
        return " "

    words = re.sub(rf"\b({NEAR_WORDS}|{FAR_WORDS})(?: away)?(?: to| from)? {CAMERA}\b", camera, words)
    pattern = re.compile(
        rf"\b(?P<rel>(?:to the )?(?:left|right) of|above|below|over|under|before|behind|"
        rf"{FAR_WORDS} from|{NEAR_WORDS}(?: to)?) "
    )
    position = 0
    while match := pattern.search(words, position):
        landmark, length = _landmark(words[match.end() :].split())
        if landmark is None:
            position = match.end()
            continue
        relations.append(_landmark_relation(match.group("rel"), landmark))
        rest = words[match.end() :].split()[length:]
        words = " ".join([words[: match.start()].strip(), *rest])
        position = match.start()
    return words


def _landmark_relation(relation: str, landmark: Referring) -> Ordinal | Side:
    sides = {"before": "near", "behind": "far", "above": "above", "over": "above", "below": "below"}
    sides |= {"under": "below"}
    for word in ("left", "right"):
        if relation.endswith(f"{word} of"):
            return Side(word, landmark)
    if relation in sides:
        return Side(sides[relation], landmark)
    far = re.fullmatch(FAR_WORDS + " from", relation) is not None
    return Ordinal("landmark_far" if far else "landmark", 1, landmark)


def _landmark(tokens: list[str]) -> tuple[Referring | None, int]:
    """The landmark noun phrase at the start of `tokens` ('the brown door ...') and how many
    tokens it spans, or (None, 0) when no known noun comes within four words."""
    for length, token in enumerate(tokens[:4], 1):
        if _singular(token) in NOUN_KIND:
            np = " ".join(tokens[:length])
            noun, kind, colours = _noun_phrase(np)
            return Referring(np, noun, kind, colours), length
    return None, 0


def _take_ordinals(words: str, relations: list[Ordinal | Middle | Side]) -> str:
    """'second from the left', 'the third cup from the right', 'the last one on the left'."""
    ordinal = "|".join([*ORDINALS, "last"])
    pattern = (
        rf"\b(?P<ord>{ordinal}) (?P<mid>(?:[a-z]+ ){{0,3}}?)(?:from|on|at|to) the "
        r"(?P<side>left|right|top|bottom|front|back)\b"
    )

    def take(match: re.Match[str]) -> str:
        key = SIDE_WORDS[match.group("side")]
        word = match.group("ord")
        relations.append(Ordinal(key) if word == "last" else Ordinal(key, ORDINALS[word]))
        return " " + match.group("mid")

    return " ".join(re.sub(pattern, take, words).split())


def _take_places(words: str, relations: list[Ordinal | Middle | Side]) -> str:
    """Image-side and extreme words ('on the right', 'leftmost', 'the big one', 'in the middle')."""
    rules: list[tuple[str, Ordinal | Middle]] = []
    for word, key in SIDE_WORDS.items():
        rules.append(
            (
                rf"\b(?:(?:on|at|to|in) the (?:far |very )?{word}|{word}most|"
                rf"(?:far|farthest|furthest) {word}|(?:farthest|furthest|most) to the {word}|{word}(?!\w))",
                Ordinal(key),
            )
        )
    rules += [
        (rf"\b(?:{FAR_WORDS}(?: away)?|the back)\b", Ordinal("far")),
        (r"\b(?:nearest|closest|nearer|closer)\b", Ordinal("near")),
        (r"\b(?:in the )?(?:middle|centre|central|between)\b", Middle()),
        (rf"\b(?:{'|'.join(BIG)})\b", Ordinal("big")),
        (rf"\b(?:{'|'.join(SMALL)})\b", Ordinal("small")),
    ]
    for pattern, relation in rules:
        words, found = re.subn(pattern, " ", words)
        if found and relation not in relations:
            relations.append(relation)
    return " ".join(words.split())


def _noun_phrase(words: str) -> tuple[str | None, str | None, tuple[str, ...]]:
    """The last known noun (singular), its kind, and the colour words in `words`."""
    tokens = words.split()
    colours = tuple(dict.fromkeys(c for t in tokens if (c := colour_word(t)) is not None))
    noun = kind = None
    for token in tokens:
        singular = _singular(token)
        if singular in NOUN_KIND:
            noun, kind = singular, NOUN_KIND[singular]
        elif singular in GENERIC and noun is None:
            noun = singular
    return noun, kind, colours


def _singular(token: str) -> str:
    if token in NOUN_KIND:
        return token
    for suffix, replacement in (("ies", "y"), ("es", ""), ("s", "")):
        if token.endswith(suffix) and token[: len(token) - len(suffix)] + replacement in NOUN_KIND:
            return token[: len(token) - len(suffix)] + replacement
    return token
