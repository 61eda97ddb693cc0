"""Referring expressions parsed (referring.py) and colour words checked against colours (colour_terms.py)."""

import numpy as np
import pytest

from legs_core.perception.colour_terms import colour_word, word_acceptability
from legs_core.perception.referring import Middle, Ordinal, Side, parse_referring


@pytest.mark.parametrize(
    ("text", "noun", "colours", "relation"),
    [
        ("the blue cup on the right", "cup", ("blue",), Ordinal("right")),
        ("the left one", "one", (), Ordinal("left")),
        ("the leftmost cup", "cup", (), Ordinal("left")),
        ("the cup on the far right", "cup", (), Ordinal("right")),
        ("the second from the left", None, (), Ordinal("left", 2)),
        ("the third blue cup from the right", "cup", ("blue",), Ordinal("right", 3)),
        ("the last mug on the left", "mug", (), Ordinal("left")),
        ("the cup closest to me", "cup", (), Ordinal("near")),
        ("the bottle furthest away", "bottle", (), Ordinal("far")),
        ("the biggest red ball", "ball", ("red",), Ordinal("big")),
        ("the cup in the middle", "cup", (), Middle()),
        ("the grey mug", "mug", ("grey",), None),
        ("the gray mug", "mug", ("grey",), None),
    ],
)
def test_place_words_and_colours_are_read(text: str, noun, colours, relation) -> None:
    referring = parse_referring(text)
    assert referring.noun == noun
    assert referring.colours == colours
    assert referring.relations == ((relation,) if relation else ())


@pytest.mark.parametrize(
    ("text", "key", "landmark"),
    [
        ("the cup nearest the door", "landmark", "door"),
        ("the cup by the window", "landmark", "window"),
        ("a mug next to the brown door", "landmark", "door"),
        ("the one farthest from the window", "landmark_far", "window"),
    ],
)
def test_landmarks_are_noun_phrases_of_their_own(text: str, key: str, landmark: str) -> None:
    (relation,) = parse_referring(text).relations
    assert isinstance(relation, Ordinal) and relation.key == key
    assert relation.landmark is not None and relation.landmark.noun == landmark
    assert relation.landmark.kind == landmark


def test_a_landmark_keeps_its_own_colour_and_the_target_its_own() -> None:
    referring = parse_referring("the red cup next to the brown door")
    assert referring.colours == ("red",)
    (relation,) = referring.relations
    assert relation.landmark.colours == ("brown",)


def test_sides_of_a_landmark() -> None:
    (left,) = parse_referring("the cup left of the person").relations
    assert left == Side("left", parse_referring("the person"))
    (front,) = parse_referring("the cup in front of the cabinet").relations
    assert isinstance(front, Side) and front.side == "near" and front.landmark.kind == "furniture"


def test_a_relation_to_an_unknown_thing_is_not_a_landmark() -> None:
    referring = parse_referring("the cup near the zorblax")
    assert referring.noun == "cup"
    assert all(getattr(r, "landmark", None) is None for r in referring.relations)


def test_plural_and_generic_nouns() -> None:
    assert parse_referring("bring me the cups").noun == "cup"
    generic = parse_referring("the blue one")
    assert generic.noun == "one" and generic.kind is None and generic.colours == ("blue",)


def test_colour_words_fit_colours_as_speakers_use_them() -> None:
    vivid_blue, slate, white, red = (2, 51, 136), (62, 92, 111), (245, 245, 245), (210, 35, 35)
    accept = word_acceptability(np.array([vivid_blue, slate, white, red]), ("blue", "grey", "white", "red"))
    assert accept[0, 0] > 0.9 and accept[0, 1] < 0.05  # a cup's blue
    assert 0.3 < accept[1, 0] < accept[0, 0]  # a slate floor is less surely blue
    assert accept[2, 2] > 0.9 and accept[2, 0] < 0.05
    assert accept[3, 3] > 0.8 and accept[3, 0] < 0.01
    assert np.all((accept >= 0) & (accept <= 1))


def test_a_colour_on_a_hue_boundary_is_partly_both_words() -> None:
    (blue, green) = word_acceptability(np.array([(0, 200, 200)]), ("blue", "green"))[0]
    cyan = word_acceptability(np.array([(0, 200, 200)]), ("cyan",))[0, 0]
    assert cyan > 0.8 and blue < 0.2 and green < 0.2
    between = word_acceptability(np.array([(0, 190, 255)]), ("blue", "cyan"))[0]  # hue 195: the boundary
    assert 0.3 < between[0] < 0.7 and 0.3 < between[1] < 0.7


def test_synonyms_and_unknown_colour_words() -> None:
    assert colour_word("gray") == "grey" and colour_word("navy") == "blue" and colour_word("cup") is None
    with pytest.raises(ValueError, match="'mauvish'"):
        word_acceptability(np.array([(1, 2, 3)]), ("mauvish",))
