"""Clearance computed tile by tile is the whole raster's, near tile edges and off the field."""

import numpy as np

from planner.clearance import REACH_M, clearance_at, clearance_map
from planner.maps import generate


def test_tiles_give_the_whole_rasters_values_everywhere() -> None:
    lazy, whole = generate("farm-large", 80, seed=0), generate("farm-large", 80, seed=0)
    rng = np.random.default_rng(0)
    rows, cols = rng.uniform(-3, 83, 50_000), rng.uniform(-3, 83, 50_000)
    # Tile edges fall every 32 cells (of the padded grid): sample across them densely too.
    edge = np.repeat(np.arange(29.0, 34.0, 0.05), 50)
    rows, cols = (
        np.concatenate([rows, edge, rng.uniform(0, 80, edge.size)]),
        np.concatenate([cols, rng.uniform(0, 80, edge.size), edge]),
    )
    asked = clearance_at(lazy, rows, cols)
    clearance_map(whole)
    np.testing.assert_array_equal(asked, clearance_at(whole, rows, cols))
    assert asked.min() < -1 and asked.max() > 3  # water, obstacles and open crop alike
    assert np.abs(asked).max() <= REACH_M


def test_only_the_tiles_asked_about_are_computed() -> None:
    f = generate("farm-large", 400, seed=0)
    clearance_at(f, np.array([5.0, 6.0]), np.array([5.0, 390.0]))
    assert len(f._cache["clearance tiles"]) == 2 and "clearance" not in f._cache
