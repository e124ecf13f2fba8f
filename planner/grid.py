"""Field grids: terrain classes, 8-connected moves and the map loaders.

A field is a ``rows x cols`` array of terrain codes (``uint8``). Row ``r`` grows southwards
and column ``c`` eastwards. Loaders read three formats:

* text: one character a cell (``#`` obstacle, ``=`` road, ``c`` crop, ``~`` water,
  ``.`` ground, ``S``/``T`` start/target on ground);
* images (PNG, JPEG...): every pixel is classified by the nearest legend colour and each
  cell takes the majority class of its pixels (ties go to the lower code, obstacle first,
  so that a doubtful cell is never driven on);
* JSON: ``{"grid": ["#..c", ...], "start": [r, c], "target": [r, c], "cell_size": 1.0}``.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from planner.errors import CellError, MapFormatError, ParameterError

__all__ = [
    "CROP",
    "DIRECTIONS",
    "GROUND",
    "OBSTACLE",
    "ROAD",
    "STEP_LENGTHS",
    "TERRAIN_CHARS",
    "TERRAIN_COLOURS",
    "TERRAIN_NAMES",
    "WATER",
    "Cell",
    "FieldGrid",
    "load_image",
    "load_json",
    "load_map",
    "parse_text",
]

Cell = tuple[int, int]

OBSTACLE, ROAD, CROP, WATER, GROUND = 0, 1, 2, 3, 4
TERRAIN_NAMES = ("obstacle", "road", "crop", "water", "ground")
TERRAIN_CHARS = "#=c~."
TERRAIN_COLOURS = np.array(
    [(128, 128, 128), (220, 40, 40), (40, 170, 60), (40, 90, 220), (255, 255, 255)],
    dtype=np.int32,
)
_TRAVERSABLE = np.array([False, True, True, False, True])

# Clockwise from north; index d is used for pheromone edges and factor arrays everywhere.
DIRECTIONS = np.array(
    [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)], dtype=np.int64
)
STEP_LENGTHS = np.hypot(DIRECTIONS[:, 0], DIRECTIONS[:, 1])


@dataclass(frozen=True)
class FieldGrid:
    """A field map: terrain codes plus optional start and target marks.

    Parameters
    ----------
    terrain : (rows, cols) uint8 array of terrain codes (``OBSTACLE`` .. ``GROUND``).
    cell_size : edge of a cell in metres.
    start, target : cells marked on the map (``S``/``T`` in text maps), if any.

    Examples
    --------
    >>> f = parse_text("S..\\n.#.\\n..T")
    >>> f.shape, f.start, f.target, int(f.traversable.sum())
    ((3, 3), (0, 0), (2, 2), 8)
    """

    terrain: NDArray[np.uint8]
    cell_size: float = 1.0
    start: Cell | None = None
    target: Cell | None = None
    name: str = ""
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.terrain)
        if t.ndim != 2 or t.shape[0] < 1 or t.shape[1] < 1:
            raise MapFormatError(f"a field grid must be 2-D and non-empty, got shape {t.shape}")
        if t.size and int(t.max()) > GROUND:
            raise MapFormatError(f"unknown terrain code {int(t.max())}; codes are 0..{GROUND}")
        if not (math.isfinite(self.cell_size) and self.cell_size > 0):
            raise ParameterError(
                f"cell_size must be a positive number of metres, got {self.cell_size}"
            )
        t = np.ascontiguousarray(t, dtype=np.uint8)
        t.setflags(write=False)
        object.__setattr__(self, "terrain", t)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.terrain.shape[0]), int(self.terrain.shape[1]))

    @property
    def traversable(self) -> NDArray[np.bool_]:
        """Cells a rover may drive on (road, crop, ground)."""
        mask: NDArray[np.bool_] = _TRAVERSABLE[self.terrain]
        return mask

    @property
    def crop(self) -> NDArray[np.bool_]:
        mask: NDArray[np.bool_] = self.terrain == CROP
        return mask

    def ends(self) -> tuple[Cell, Cell]:
        """The marked start and target; `CellError` when the map marks none."""
        if self.start is None or self.target is None:
            raise CellError("the map marks no start (S) and target (T); give them explicitly")
        return self.start, self.target

    def check_cell(self, cell: Cell, what: str) -> Cell:
        """Return ``cell`` as ints, or raise `CellError` naming ``what`` and the problem."""
        r, c = int(cell[0]), int(cell[1])
        rows, cols = self.shape
        if not (0 <= r < rows and 0 <= c < cols):
            raise CellError(f"{what} ({r}, {c}) is outside the {rows}x{cols} grid")
        if not self.traversable[r, c]:
            kind = TERRAIN_NAMES[int(self.terrain[r, c])]
            raise CellError(f"{what} ({r}, {c}) is on {kind}, which the rover cannot enter")
        return (r, c)

    def neighbours(self) -> NDArray[np.int32]:
        """``(rows*cols, 8)`` flat index of the cell reached by each legal move, or -1.

        A move is legal when both cells are traversable and, for a diagonal, both cells it
        cuts past are traversable too (no corner cutting).
        """
        if "neighbours" not in self._cache:
            self._cache["neighbours"] = _neighbour_table(self.traversable)
        result: NDArray[np.int32] = self._cache["neighbours"]
        return result

    def to_text(self, marks: dict[Cell, str] | None = None) -> str:
        """The map in the text format, with optional one-character marks on cells."""
        chars = np.array(list(TERRAIN_CHARS))[self.terrain]
        for (r, c), ch in (marks or {}).items():
            chars[r, c] = ch
        return "\n".join("".join(row) for row in chars)


def _neighbour_table(traversable: NDArray[np.bool_]) -> NDArray[np.int32]:
    rows, cols = traversable.shape
    padded = np.zeros((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = traversable
    flat = np.arange(rows * cols, dtype=np.int32).reshape(rows, cols)
    table = np.full((rows, cols, 8), -1, dtype=np.int32)
    for d, (dr, dc) in enumerate(DIRECTIONS):
        # Shifted views of the padded mask: is the destination (and each cut corner) free?
        ok = traversable & padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        if dr and dc:
            ok &= padded[1 + dr : 1 + dr + rows, 1 : 1 + cols]
            ok &= padded[1 : 1 + rows, 1 + dc : 1 + dc + cols]
        dest = flat + int(dr * cols + dc)
        table[:, :, d] = np.where(ok, dest, -1)
    return table.reshape(rows * cols, 8)


_LOOKUP = np.full(256, 255, dtype=np.uint8)
for _code, _ch in enumerate(TERRAIN_CHARS):
    _LOOKUP[ord(_ch)] = _code
_LOOKUP[ord("S")] = _LOOKUP[ord("T")] = GROUND


def parse_text(text: str, *, cell_size: float = 1.0, name: str = "") -> FieldGrid:
    """A field from the text format (one character a cell, a line a row; docs/specification.md).

    Parameters
    ----------
    text : str
        The map; ``S`` and ``T`` mark the start and target (crop underneath).
    cell_size : float, optional
        Metres a cell.
    name : str, optional

    Returns
    -------
    FieldGrid

    Raises
    ------
    MapFormatError
        Naming the line and column of a bad cell, or lines of different lengths.
    """
    lines = [ln.rstrip("\r") for ln in text.splitlines()]
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise MapFormatError("the map is empty")
    width = len(lines[0])
    for r, line in enumerate(lines):
        if len(line) != width:
            raise MapFormatError(
                f"line {r + 1} has {len(line)} cells, expected {width} like line 1"
            )
    flat = "".join(lines)
    # One byte a cell when the map is ASCII; any other character is unknown anyway.
    raw = np.frombuffer(flat.encode("ascii", "replace"), dtype=np.uint8)
    terrain = _LOOKUP[raw].reshape(len(lines), width)
    bad = np.flatnonzero(terrain.ravel() == 255)
    if bad.size:
        r, c = divmod(int(bad[0]), width)
        raise MapFormatError(
            f"unknown character {flat[bad[0]]!r} at line {r + 1}, column {c + 1}; "
            f"use one of {TERRAIN_CHARS!r} or S/T"
        )
    marks: dict[str, Cell] = {}
    for ch in "ST":
        where = np.flatnonzero(raw == ord(ch))
        if where.size > 1:
            r, c = divmod(int(where[1]), width)
            raise MapFormatError(f"{ch!r} appears twice (line {r + 1}, column {c + 1})")
        if where.size:
            r, c = divmod(int(where[0]), width)
            marks[ch] = (r, c)
    return FieldGrid(terrain, cell_size, marks.get("S"), marks.get("T"), name)


#: Decoding costs about 50 bytes a pixel; a field has at most 1000 x 1000 cells anyway.
MAX_IMAGE_PIXELS = 2048 * 2048


def load_image(
    data: bytes, *, shape: tuple[int, int] | None = None, cell_size: float = 1.0, name: str = ""
) -> FieldGrid:
    """Classify an image by the legend colours and scale it to ``shape`` (rows, cols).

    Every pixel takes the class of the nearest legend colour (black counts as obstacle);
    every cell takes the majority class of the pixels that fall in it.
    """
    try:
        with Image.open(io.BytesIO(data)) as im:
            width, height = im.size  # from the header: nothing is decoded yet
            if width * height > MAX_IMAGE_PIXELS:
                raise MapFormatError(
                    f"the image is {width}x{height} pixels, over the limit of "
                    f"{MAX_IMAGE_PIXELS:,} pixels (2048x2048): scale it down first"
                )
            pixels = np.asarray(im.convert("RGB"), dtype=np.int32)
    except (
        UnidentifiedImageError,
        Image.DecompressionBombError,
        OSError,
        SyntaxError,
        ValueError,
    ) as exc:
        raise MapFormatError(f"not a readable image: {exc}") from exc
    height, width = pixels.shape[:2]
    rows, cols = shape if shape is not None else (height, width)
    if not (1 <= rows <= height and 1 <= cols <= width):
        raise ParameterError(
            f"grid size {rows}x{cols} must be between 1x1 and the image size {height}x{width}"
        )
    # Nearest legend colour per pixel; black joins the obstacle class.
    palette = np.vstack([TERRAIN_COLOURS, [(0, 0, 0)]])
    palette_class = np.array([OBSTACLE, ROAD, CROP, WATER, GROUND, OBSTACLE])
    # (one colour at a time: a (H, W, 6, 3) difference array would not fit for large photos)
    best = np.full((height, width), np.iinfo(np.int32).max, dtype=np.int32)
    classes = np.zeros((height, width), dtype=np.int64)
    for colour, cls in zip(palette, palette_class, strict=True):
        dist = ((pixels - colour) ** 2).sum(axis=-1, dtype=np.int32)
        closer = dist < best
        best[closer] = dist[closer]
        classes[closer] = cls
    # Majority vote of the pixels that fall in each cell.
    cell_r = np.arange(height) * rows // height
    cell_c = np.arange(width) * cols // width
    cell = cell_r[:, None] * cols + cell_c[None, :]
    votes = np.bincount((cell * 5 + classes).ravel(), minlength=rows * cols * 5)
    terrain = votes.reshape(rows, cols, 5).argmax(axis=-1).astype(np.uint8)
    return FieldGrid(terrain, cell_size, name=name)


def load_json(text: str, *, cell_size: float | None = None, name: str = "") -> FieldGrid:
    """Read ``{"grid": [row strings], "start"?, "target"?, "cell_size"?}``."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapFormatError(
            f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    if not isinstance(doc, dict) or "grid" not in doc:
        raise MapFormatError('a JSON map must be an object with a "grid" list of row strings')
    grid = doc["grid"]
    if not isinstance(grid, list) or not all(isinstance(row, str) for row in grid):
        raise MapFormatError('"grid" must be a list of strings, one character a cell')
    size = cell_size if cell_size is not None else doc.get("cell_size", 1.0)
    if not isinstance(size, int | float):
        raise MapFormatError('"cell_size" must be a number of metres')
    parsed = parse_text("\n".join(grid), cell_size=float(size), name=name)
    start = _json_cell(doc, "start") or parsed.start
    target = _json_cell(doc, "target") or parsed.target
    return FieldGrid(parsed.terrain, parsed.cell_size, start, target, name)


def _json_cell(doc: dict[str, Any], key: str) -> Cell | None:
    value = doc.get(key)
    if value is None:
        return None
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise MapFormatError(f'"{key}" must be [row, col] with two integers, got {value!r}')
    return (value[0], value[1])


def load_map(
    source: str | Path | bytes,
    *,
    shape: tuple[int, int] | None = None,
    cell_size: float | None = None,
    name: str = "",
) -> FieldGrid:
    """A field from a file or its bytes: text, PNG/JPEG image, or JSON grid, told apart by
    their content.

    Parameters
    ----------
    source : str, Path or bytes
        A path, or the file's bytes.
    shape : tuple of int, optional
        ``(rows, cols)`` an image is resampled to (default: a cell a pixel).
    cell_size : float, optional
        Metres a cell (default: the file's own, or 1).
    name : str, optional

    Returns
    -------
    FieldGrid

    Raises
    ------
    MapFormatError
        If the file cannot be read or is in none of the formats.
    """
    if isinstance(source, bytes):
        data = source
    else:
        path = Path(source)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise MapFormatError(f"cannot read {path}: {exc.strerror}") from exc
        name = name or path.stem
    size = 1.0 if cell_size is None else cell_size
    if data[:8] == b"\x89PNG\r\n\x1a\n" or data[:3] == b"\xff\xd8\xff" or data[:2] == b"BM":
        return load_image(data, shape=shape, cell_size=size, name=name)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MapFormatError(
            f"not a text map, JSON map or image (byte {exc.start} is not UTF-8)"
        ) from exc
    if text.lstrip().startswith("{"):
        return load_json(text, cell_size=cell_size, name=name)
    return parse_text(text, cell_size=size, name=name)
