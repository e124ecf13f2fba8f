"""Rasterise a GeoJSON field description into a terrain grid (shapely).

The FeatureCollection holds one ``boundary`` polygon and any number of ``crop``,
``water``, ``obstacle`` and ``road`` features (``properties.kind``; roads may be lines,
widened to one cell). Cells outside the boundary become obstacles. Later kinds win:
crop, then road, then water, then obstacle.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from pyproj import Transformer
from shapely.geometry import shape
from shapely.geometry.base import BaseGeometry

from app.errors import InvalidInput
from app.limits import LIMITS
from planner import CROP, GROUND, OBSTACLE, ROAD, WATER

KINDS = {"crop": CROP, "road": ROAD, "water": WATER, "obstacle": OBSTACLE}
MAX_CELLS = LIMITS.side  # a field's rows or columns
# Bounds on the work one upload may ask for (shapely parses and unions them all).
MAX_FEATURES = 10_000
MAX_VERTICES = 200_000


def _features(doc: Any) -> list[dict[str, Any]]:
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InvalidInput('GeoJSON must be a FeatureCollection with "features"')
    features = doc.get("features")
    if not isinstance(features, list) or not features:
        raise InvalidInput("GeoJSON FeatureCollection has no features")
    return features


def rasterise(text: str, cell_size: float) -> tuple[NDArray[np.uint8], float, float]:
    """Terrain grid plus the latitude and longitude of its north-west corner."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"invalid GeoJSON at line {exc.lineno}: {exc.msg}") from None
    boundary: BaseGeometry | None = None
    layers: list[tuple[int, BaseGeometry]] = []
    features = _features(doc)
    if len(features) > MAX_FEATURES:
        raise InvalidInput(f"the GeoJSON has {len(features)} features; at most {MAX_FEATURES}")
    vertices = 0
    for k, feature in enumerate(features):
        if not isinstance(feature, dict) or not isinstance(feature.get("properties") or {}, dict):
            raise InvalidInput(f"features[{k}]: a feature must be an object with properties")
        kind = (feature.get("properties") or {}).get("kind")
        try:
            geom = shape(feature["geometry"])
            valid = geom.is_valid and not geom.is_empty
        except (
            KeyError,
            TypeError,
            ValueError,
            AttributeError,
            IndexError,
            shapely.errors.GEOSException,
        ) as exc:
            raise InvalidInput(f"features[{k}]: not a valid geometry ({exc})") from None
        if not valid:
            raise InvalidInput(f"features[{k}]: the geometry is empty or self-intersecting")
        vertices += int(shapely.get_num_coordinates(geom))
        if vertices > MAX_VERTICES:
            raise InvalidInput(f"the GeoJSON has over {MAX_VERTICES} vertices (at features[{k}])")
        if kind == "boundary":
            if not isinstance(geom, shapely.Polygon | shapely.MultiPolygon):
                raise InvalidInput(f"features[{k}]: the boundary must be a polygon")
            boundary = geom
        elif kind in KINDS:
            layers.append((KINDS[kind], geom))
        else:
            raise InvalidInput(
                f"features[{k}]: properties.kind must be boundary, {', '.join(KINDS)}; got {kind!r}"
            )
    if boundary is None:
        raise InvalidInput('GeoJSON needs one feature with properties.kind = "boundary"')
    west, south, east, north = boundary.bounds
    if not (-90.0 < south <= north < 90.0 and -180.0 <= west <= east <= 180.0):
        raise InvalidInput(
            f"the boundary spans latitudes {south:g}..{north:g} and longitudes {west:g}..{east:g}: "
            "GeoJSON coordinates are [longitude, latitude] in degrees, latitude inside (-90, 90)"
        )
    # Local metres around the north-west corner (azimuthal equidistant: exact distances).
    to_m = Transformer.from_crs(
        "EPSG:4326",
        f"+proj=aeqd +lat_0={north!r} +lon_0={west!r} +ellps=WGS84 +units=m",
        always_xy=True,
    )
    x_east, _ = to_m.transform(east, north)
    _, y_south = to_m.transform(west, south)
    # A boundary drawn by hand is rarely a whole number of cells: 1 % over does not
    # earn a whole extra row or column of obstacle.
    cols = max(math.ceil(float(x_east) / cell_size - 0.01), 1)
    rows = max(math.ceil(-float(y_south) / cell_size - 0.01), 1)
    if rows > MAX_CELLS or cols > MAX_CELLS:
        raise InvalidInput(
            f"the boundary is {rows}x{cols} cells at {cell_size} m; at most "
            f"{MAX_CELLS}x{MAX_CELLS}: use a larger cell_size"
        )
    # Cell centres back to lon/lat, then point-in-geometry tests for every cell at once.
    cc, rr = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    lon, lat = to_m.transform(cc * cell_size, -rr * cell_size, direction="INVERSE")
    lon, lat = np.asarray(lon), np.asarray(lat)
    terrain = np.full((rows, cols), OBSTACLE, dtype=np.uint8)
    terrain[shapely.contains_xy(boundary, lon, lat)] = GROUND
    inside = terrain == GROUND
    # Half a cell in degrees of latitude there: points and lines get that much of a buffer.
    _, lat0 = to_m.transform(0.0, 0.0, direction="INVERSE")
    _, lat1 = to_m.transform(0.0, cell_size / 2, direction="INVERSE")
    half_cell_deg = abs(float(lat1) - float(lat0))
    # One union per kind: thousands of small polygons cost one containment test, not
    # one each over the whole grid. Later kinds (in KINDS order) win where they overlap.
    for code in KINDS.values():
        areas = [g if g.area > 0 else g.buffer(half_cell_deg) for c, g in layers if c == code]
        if areas:
            terrain[inside & shapely.contains_xy(shapely.union_all(areas), lon, lat)] = code
    return terrain, north, west
