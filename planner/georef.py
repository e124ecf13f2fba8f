"""Geo-reference: cell centres to latitude/longitude and back.

The grid's north-west corner (the outer corner of cell (0, 0)) sits at ``(lat, lon)``;
``rotation`` turns the grid's "up" (decreasing row) clockwise from true north. Cells become
metres on a plane, and the plane becomes the WGS84 ellipsoid through an azimuthal
equidistant projection centred on the corner (PROJ, via pyproj): distances and bearings
from the corner are exact geodesics, so a 2 km field is placed to well under 1 cm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import Transformer

from planner.errors import ParameterError

__all__ = ["GeoReference", "Locator"]


@dataclass(frozen=True)
class Locator:
    """`GeoReference.latlon_to_grid` made linear about one point, for a client that has
    no projection library (the dashboard places the rover with it):
    ``row = row0 + drow_dlat * (lat - lat0) + drow_dlon * (lon - lon0)``, ``col`` alike.
    """

    lat0: float
    lon0: float
    row0: float
    drow_dlat: float
    drow_dlon: float
    col0: float
    dcol_dlat: float
    dcol_dlon: float


@dataclass(frozen=True)
class GeoReference:
    """Where a grid lies on Earth.

    Examples
    --------
    >>> g = GeoReference(lat=52.0, lon=5.0, cell_size=2.0)
    >>> lat, lon = g.cell_to_latlon([0], [0])
    >>> bool(abs(lat[0] - 52.0) < 1e-4 and lon[0] > 5.0)
    True
    >>> [round(float(v[0]), 6) for v in g.latlon_to_grid(lat, lon)]
    [0.5, 0.5]
    >>> [int(v[0]) for v in g.latlon_to_cell(lat, lon)]
    [0, 0]
    """

    lat: float
    lon: float
    cell_size: float = 1.0
    rotation: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat) and -90.0 < self.lat < 90.0):
            raise ParameterError(f"latitude must be inside (-90, 90) degrees, got {self.lat}")
        if not (math.isfinite(self.lon) and -180.0 <= self.lon <= 180.0):
            raise ParameterError(f"longitude must be inside [-180, 180] degrees, got {self.lon}")
        if not (math.isfinite(self.cell_size) and self.cell_size > 0):
            raise ParameterError(f"cell_size must be positive metres, got {self.cell_size}")
        if not math.isfinite(self.rotation):
            raise ParameterError(f"rotation must be a finite angle, got {self.rotation}")

    @cached_property
    def _to_geo(self) -> Transformer:
        proj = f"+proj=aeqd +lat_0={self.lat!r} +lon_0={self.lon!r} +ellps=WGS84 +units=m"
        return Transformer.from_crs(proj, "EPSG:4326", always_xy=True)

    def cell_to_metres(
        self, rows: ArrayLike, cols: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """East and north offsets (metres) of cell centres from the north-west corner."""
        grid_east = (np.asarray(cols, dtype=np.float64) + 0.5) * self.cell_size
        grid_north = -(np.asarray(rows, dtype=np.float64) + 0.5) * self.cell_size
        theta = math.radians(self.rotation)
        east = grid_east * math.cos(theta) + grid_north * math.sin(theta)
        north = -grid_east * math.sin(theta) + grid_north * math.cos(theta)
        return east, north

    def cell_to_latlon(
        self, rows: ArrayLike, cols: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Latitude and longitude (degrees) of cell centres; fractional cells are allowed."""
        east, north = self.cell_to_metres(rows, cols)
        lon, lat = self._to_geo.transform(east, north)
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def latlon_to_grid(
        self, lat: ArrayLike, lon: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fractional grid coordinates of points: cell (r, c) covers [r, r+1) x [c, c+1)."""
        east, north = self._to_geo.transform(
            np.asarray(lon, dtype=np.float64),
            np.asarray(lat, dtype=np.float64),
            direction="INVERSE",
        )
        east, north = np.asarray(east), np.asarray(north)
        theta = math.radians(self.rotation)
        grid_east = east * math.cos(theta) - north * math.sin(theta)
        grid_north = east * math.sin(theta) + north * math.cos(theta)
        return -grid_north / self.cell_size, grid_east / self.cell_size

    def latlon_to_cell(
        self, lat: ArrayLike, lon: ArrayLike
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The (row, col) of the cell each point falls in (may lie outside the grid)."""
        rows, cols = self.latlon_to_grid(lat, lon)
        return np.floor(rows).astype(np.int64), np.floor(cols).astype(np.int64)

    def locator(self, row: float, col: float) -> Locator:
        """`latlon_to_grid` linearised at grid point ``(row, col)`` (fractional cells).

        Parameters
        ----------
        row, col : float
            Where the linear map is exact: a field's centre keeps it within a few
            centimetres of the projection across a kilometre.

        Returns
        -------
        Locator
            The point's latitude and longitude and the map's coefficients.
        """
        lat0, lon0 = (float(v[0]) for v in self.cell_to_latlon([row - 0.5], [col - 0.5]))
        step = 1e-5  # degrees: about a metre, far above the projection's rounding
        rows, cols = self.latlon_to_grid([lat0, lat0 + step, lat0], [lon0, lon0, lon0 + step])
        return Locator(
            lat0=lat0,
            lon0=lon0,
            row0=float(rows[0]),
            drow_dlat=float(rows[1] - rows[0]) / step,
            drow_dlon=float(rows[2] - rows[0]) / step,
            col0=float(cols[0]),
            dcol_dlat=float(cols[1] - cols[0]) / step,
            dcol_dlon=float(cols[2] - cols[0]) / step,
        )
