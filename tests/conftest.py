import numpy as np
import pytest

from legs_core.config import LegsConfig
from legs_core.world import World


def corridor(
    width: int = 6,
    height: int = 1,
    obstacles: tuple[tuple[int, int], ...] = (),
    objects: tuple[dict, ...] = (),
    robot: tuple[int, int, int] = (0, 0, 0),
) -> World:
    """A small scene built through the same validation as scene files."""
    return World.from_dict(
        {
            "name": "test",
            "size": [width, height],
            "cell_size": 1.0,
            "obstacles": [list(c) for c in obstacles],
            "objects": list(objects),
            "robot": {"x": robot[0], "y": robot[1], "heading": robot[2]},
        }
    )


@pytest.fixture
def config() -> LegsConfig:
    return LegsConfig()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)
