"""How acceptable a colour word is for a region's colour: P(word | RGB) in [0, 1].

The basic colour terms (Berlin and Kay's eleven, plus cyan) as fuzzy sets over HSV, the same bins
as `regions.colour_name` with soft edges, so a colour near a boundary is partly both words (a
blue-green is 0.5 blue and 0.5 green) and a washed-out colour is partly grey. Lightness
modifiers ("dark", "light", "pale", "bright") are fuzzy sets over value and saturation. Words are
acceptabilities, not a distribution: several can hold at once.
"""

from __future__ import annotations

import numpy as np

EDGE_DEG = 6.0  # width of a soft hue boundary
EDGE = 0.05  # width of a soft saturation / value boundary
# (term, lower hue, upper hue) in degrees; red wraps around 0
HUE_BINS = (
    ("red", -15.0, 15.0),
    ("orange", 15.0, 40.0),
    ("yellow", 40.0, 70.0),
    ("green", 70.0, 165.0),
    ("cyan", 165.0, 195.0),
    ("blue", 195.0, 255.0),
    ("purple", 255.0, 290.0),
    ("pink", 290.0, 345.0),
)
SYNONYMS = {
    "gray": "grey",
    "violet": "purple",
    "navy": "blue",
    "turquoise": "cyan",
    "teal": "cyan",
    "aqua": "cyan",
    "magenta": "pink",
    "crimson": "red",
    "scarlet": "red",
    "maroon": "red",
    "golden": "yellow",
    "gold": "yellow",
    "tan": "brown",
    "beige": "brown",
    "silver": "grey",
    "lime": "green",
    "olive": "green",
    "dim": "dark",
    "pastel": "pale",
}
TERMS = (*(t for t, _, _ in HUE_BINS), "brown", "black", "grey", "white")
MODIFIERS = ("dark", "light", "pale", "bright")


def colour_word(token: str) -> str | None:
    """The term a token names ('gray' -> 'grey', 'navy' -> 'blue'), or None if it names none."""
    token = SYNONYMS.get(token, token)
    return token if token in TERMS or token in MODIFIERS else None


def _above(x: np.ndarray, edge: float, width: float = EDGE) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-(x - edge) / width))


def hsv(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) sRGB 0..255 -> hue in degrees [0, 360), saturation and value in [0, 1]."""
    c = np.asarray(rgb, dtype=float).reshape(-1, 3) / 255.0
    v, lo = c.max(axis=1), c.min(axis=1)
    chroma = v - lo
    s = np.where(v > 0, chroma / np.maximum(v, 1e-9), 0.0)
    r, g, b = c.T
    safe = np.maximum(chroma, 1e-9)
    h = np.select(
        [v == r, v == g],
        [((g - b) / safe) % 6, (b - r) / safe + 2],
        (r - g) / safe + 4,
    )
    return np.stack([np.where(chroma > 0, 60.0 * h, 0.0) % 360, s, v], axis=1)


def word_acceptability(rgb: np.ndarray, words: tuple[str, ...]) -> np.ndarray:
    """(N, len(words)) P(word | colour) for N sRGB colours (module docstring); unknown words raise."""
    h, s, v = hsv(rgb).T
    dark = 1.0 - _above(v, 0.2)  # too dark to show a hue: black
    grey = (1.0 - _above(s, 0.2)) * (1.0 - dark)
    chromatic = (1.0 - dark) * (1.0 - grey)
    brownish = (1.0 - _above(v, 0.55)) * chromatic
    memberships = {"black": dark, "grey": grey * (1.0 - _above(v, 0.8)), "white": grey * _above(v, 0.8)}
    for term, lo, hi in HUE_BINS:
        centre = (lo + hi) / 2
        offset = (h - centre + 180.0) % 360.0 - 180.0  # signed hue distance to the bin's centre
        half = (hi - lo) / 2
        memberships[term] = (
            _above(offset, -half, EDGE_DEG) * (1.0 - _above(offset, half, EDGE_DEG)) * chromatic
        )
    orange_red = memberships["orange"] + memberships["red"] * (1.0 - _above(s, 0.6))
    memberships["brown"] = np.clip(orange_red, 0.0, 1.0) * brownish / np.maximum(chromatic, 1e-9)
    for term in ("orange", "red"):  # a dark orange is brown, not orange
        memberships[term] = memberships[term] * (1.0 - memberships["brown"])
    memberships |= {
        "dark": 1.0 - _above(v, 0.45, 0.08),
        "light": _above(v, 0.7, 0.08) * (1.0 - _above(s, 0.6, 0.1)),
        "pale": _above(v, 0.6, 0.08) * (1.0 - _above(s, 0.45, 0.1)),
        "bright": _above(s, 0.6, 0.1) * _above(v, 0.6, 0.08),
    }
    try:
        return np.stack([memberships[SYNONYMS.get(w, w)] for w in words], axis=1).reshape(len(h), len(words))
    except KeyError as exc:
        raise ValueError(
            f"colour word {exc.args[0]!r}: expected one of {', '.join(TERMS + MODIFIERS)}"
        ) from None
