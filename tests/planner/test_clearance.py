"""Clearance computed tile by tile is the whole raster's, near tile edges and off the field."""

import numpy as np

from planner import parse_text
from planner.clearance import REACH_M, SUPERSAMPLE, clearance_at, clearance_map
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


def test_depth_and_clearance_are_the_distance_to_the_edge_on_both_sides() -> None:
    """A single 1 m tree: a point d metres inside its cell is d deep, one d metres before
    it has d of clearance, to within half a raster pixel (the guard's and the cruise
    record's deepest point are read from this)."""
    tree = parse_text("\n".join(["ccccc", "ccccc", "cc#cc", "ccccc", "ccccc"]))
    half_pixel = tree.cell_size / SUPERSAMPLE / 2
    d = np.array([0.01, 0.05, 0.1, 0.2, 0.3, 0.45, 0.5])
    edge = 1.5  # the tree's cell (2, 2) covers rows [1.5, 2.5)
    inside = clearance_at(tree, edge + d, np.full(d.size, 2.0))
    before = clearance_at(tree, edge - d, np.full(d.size, 2.0))
    np.testing.assert_allclose(-inside, d, atol=half_pixel)
    np.testing.assert_allclose(before, d, atol=half_pixel)
    assert -inside.min() <= 0.5  # the deepest a rover can be in a lone tree's cell
