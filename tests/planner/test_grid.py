import io
import json

import numpy as np
import pytest
from PIL import Image

from planner import (
    CROP,
    GROUND,
    OBSTACLE,
    ROAD,
    WATER,
    CellError,
    FieldGrid,
    MapFormatError,
    ParameterError,
    load_map,
    parse_text,
)
from planner.grid import load_image, load_json

from .helpers import grid, png_of


def test_text_map_codes_and_marks() -> None:
    f = parse_text("S=c\n~#T\n...")
    assert f.shape == (3, 3)
    assert f.terrain.tolist() == [[GROUND, ROAD, CROP], [WATER, OBSTACLE, GROUND], [GROUND] * 3]
    assert f.start == (0, 0) and f.target == (1, 2)
    assert f.traversable.tolist() == [[True, True, True], [False, False, True], [True] * 3]


def test_text_map_round_trips() -> None:
    text = "#=c~.\n.....\nccccc"
    assert parse_text(text).to_text() == text


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("..x\n...", "unknown character 'x' at line 1, column 3"),
        ("...\n..\n...", "line 2 has 2 cells, expected 3"),
        ("", "the map is empty"),
        ("S.S", "'S' appears twice (line 1, column 3)"),
    ],
)
def test_bad_text_maps_name_the_place(text: str, message: str) -> None:
    with pytest.raises(MapFormatError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_text(text)


def test_moves_are_8_connected_without_corner_cutting() -> None:
    f = grid(
        """
        ...
        .#.
        ...
        """
    )
    nb = f.neighbours().reshape(3, 3, 8)
    # From the corner (0, 0): east (d=2) and south (d=4) are legal, the diagonal
    # south-east (d=3) would enter the obstacle.
    assert nb[0, 0, 2] == 1 and nb[0, 0, 4] == 3 and nb[0, 0, 3] == -1
    # From (0, 1) south-east to (1, 2) cuts past the obstacle at (1, 1): refused.
    assert nb[0, 1, 3] == -1
    # From (0, 1) east is fine; nothing leaves the grid.
    assert nb[0, 1, 2] == 2 and nb[0, 1, 0] == -1 and nb[0, 1, 7] == -1
    # The obstacle has no moves at all.
    assert (nb[1, 1] == -1).all()


def test_check_cell_errors() -> None:
    f = parse_text(".#\n..")
    assert f.check_cell((1, 0), "start") == (1, 0)
    with pytest.raises(CellError, match=r"start \(5, 0\) is outside the 2x2 grid"):
        f.check_cell((5, 0), "start")
    with pytest.raises(CellError, match=r"target \(0, 1\) is on obstacle"):
        f.check_cell((0, 1), "target")


def test_png_majority_vote_scales_to_requested_grid() -> None:
    classes = np.full((4, 6), GROUND)
    classes[:2, :3] = OBSTACLE  # top-left cell of a 2x2 grid: all obstacle
    classes[2:, 3:] = WATER
    classes[0, 3:] = (
        CROP  # top-right cell: 3 crop, 3 ground pixels -> tie goes to crop (lower code)
    )
    classes[2, 0] = ROAD  # bottom-left: 1 road, 5 ground -> ground
    f = load_image(png_of(classes), shape=(2, 2))
    assert f.terrain.tolist() == [[OBSTACLE, CROP], [GROUND, WATER]]


def test_image_nearest_colour_and_black() -> None:
    pixels = np.array(
        [[(0, 0, 0), (120, 135, 125), (250, 250, 240), (30, 80, 200)]], dtype=np.uint8
    )
    out = io.BytesIO()
    Image.fromarray(pixels, "RGB").save(out, format="PNG")
    f = load_image(out.getvalue())
    assert f.terrain.tolist() == [[OBSTACLE, OBSTACLE, GROUND, WATER]]


def test_jpeg_loads_through_load_map() -> None:
    classes = np.full((20, 20), CROP)
    classes[:, :10] = GROUND
    out = io.BytesIO()
    Image.fromarray(png_to_pixels(classes), "RGB").save(out, format="JPEG", quality=90)
    f = load_map(out.getvalue(), shape=(2, 2))
    assert f.terrain.tolist() == [[GROUND, CROP], [GROUND, CROP]]


def png_to_pixels(classes: np.ndarray) -> np.ndarray:
    from planner import TERRAIN_COLOURS

    return TERRAIN_COLOURS[classes].astype(np.uint8)


def test_truncated_png_is_a_clear_error() -> None:
    data = png_of(np.full((30, 30), CROP))
    with pytest.raises(MapFormatError, match="not a readable image"):
        load_map(data[: len(data) // 2])


def test_image_grid_larger_than_image_is_refused() -> None:
    with pytest.raises(
        ParameterError, match=r"grid size 10x10 must be between 1x1 and the image size 4x4"
    ):
        load_image(png_of(np.full((4, 4), GROUND)), shape=(10, 10))


def test_binary_garbage_is_not_a_map() -> None:
    with pytest.raises(MapFormatError, match="not a text map, JSON map or image"):
        load_map(b"\x00\xff\xfe garbage")


def test_json_map() -> None:
    doc = {"grid": ["..c", "#.."], "start": [0, 0], "target": [1, 2], "cell_size": 2.5}
    f = load_json(json.dumps(doc))
    assert f.shape == (2, 3) and f.start == (0, 0) and f.target == (1, 2) and f.cell_size == 2.5
    assert f.terrain[0, 2] == CROP


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ('{"grid": "..."}', '"grid" must be a list of strings'),
        ('{"rows": 3}', 'must be an object with a "grid"'),
        ('{"grid": ["..", "."]}', "line 2 has 1 cells, expected 2"),
        ('{"grid": [".."], "start": [0]}', r'"start" must be \[row, col\]'),
        ('{"grid": [".."],', "invalid JSON at line 1"),
    ],
)
def test_bad_json_maps(doc: str, message: str) -> None:
    with pytest.raises(MapFormatError, match=message):
        load_json(doc)


def test_load_map_reads_files(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "field.txt"
    path.write_text("S.\n.T\n")
    f = load_map(path)
    assert f.name == "field" and f.start == (0, 0) and f.target == (1, 1)
    with pytest.raises(MapFormatError, match="cannot read"):
        load_map(tmp_path / "missing.txt")


def test_field_grid_validates() -> None:
    with pytest.raises(MapFormatError, match="2-D"):
        FieldGrid(np.zeros(3, dtype=np.uint8))
    with pytest.raises(MapFormatError, match="unknown terrain code 9"):
        FieldGrid(np.full((2, 2), 9, dtype=np.uint8))
    with pytest.raises(ParameterError, match="cell_size"):
        FieldGrid(np.zeros((2, 2), dtype=np.uint8), cell_size=0)
