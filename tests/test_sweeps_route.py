"""The route check's corridor brackets: the fast check answers exactly as the one that computes
the exact corridor for every cell, and the coarse masks equal a brute force over the cells."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from app.sweeps.route import _coarse_masks, route_exists, route_exists_reference
from controllers.navigation.obstacles import Ellipse, Obstacle

T = np.linspace(0.0, 1.0, 4001)
PATHS = {
    "line": np.column_stack((5.0 * T, 0.0 * T)),
    "sine": np.column_stack((6.0 * T, 0.8 * np.sin(6.0 * T))),
    "arc": np.column_stack((3.0 * np.cos(3.0 * T) - 3.0, 3.0 * np.sin(3.0 * T))),
}


def _posts(rng: np.random.Generator) -> list[Obstacle]:
    return [
        Obstacle(
            Ellipse(
                (float(rng.uniform(0.5, 4.5)), float(rng.uniform(-1.5, 1.5))),
                (float(rng.uniform(0.1, 0.8)), float(rng.uniform(0.1, 0.8))),
                float(rng.uniform(0.0, math.pi)),
            )
        )
        for _ in range(int(rng.integers(2, 16)))
    ]


@pytest.mark.parametrize("name", sorted(PATHS))
def test_the_bracketed_check_answers_as_the_exact_corridor(name):
    rng = np.random.default_rng(11)
    answers = set()
    for _ in range(40):
        obstacles = _posts(rng)
        corridor = float(rng.choice([0.4, 0.8, 1.5, 2.0]))
        cell = float(rng.choice([0.04, 0.05, 0.08]))
        start = np.array([0.0, float(rng.uniform(-0.3, 0.3))])
        args = (PATHS[name], obstacles, start, 0.165)
        fast = route_exists(*args, corridor=corridor, cell=cell)
        assert fast == route_exists_reference(*args, corridor=corridor, cell=cell)
        answers.add(fast)
    assert answers == {True, False, None}  # every kind of answer was compared


def test_coarse_masks_equal_a_brute_force_over_the_cells():
    rng = np.random.default_rng(3)
    for name, points in PATHS.items():
        sub = np.vstack((points[::64], points[-1:]))
        lo = points.min(axis=0) - 1.0
        cell = 0.05
        shape = tuple(math.ceil(v) for v in (points.max(axis=0) + 1.0 - lo) / cell)
        ix, iy = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
        centres = lo + (np.stack((ix, iy), axis=-1) + 0.5) * cell
        brute = np.hypot(*(centres[:, :, None, :] - sub).transpose(3, 0, 1, 2)).min(axis=-1)
        for _ in range(3):
            t_in = float(rng.uniform(0.2, 0.9))
            t_out = t_in + float(rng.uniform(0.0, 0.1))
            inner, outer = _coarse_masks(cKDTree(sub), lo, shape, cell, t_in, t_out)
            assert (inner == (brute <= t_in)).all(), name
            assert (outer == (brute <= t_out)).all(), name
