"""Geodesy for the rover: distances on the WGS84 ellipsoid and metric frames about a point.

Every distance and every conversion between latitude/longitude and metres in the rover
package comes from here (pyproj): geodesics for distances, an azimuthal equidistant
projection about an origin for the flat geometry of routes, turns and the guard (exact
distances and bearings from the origin; over a field of a few hundred metres the
distortion elsewhere is far below a GPS fix's noise).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import Geod, Proj

__all__ = ["LocalFrame", "distance_m", "frame_near"]

_WGS84 = Geod(ellps="WGS84")


def distance_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Geodesic distance in metres between two ``(lat, lon)`` points."""
    _, _, metres = _WGS84.inv(a[1], a[0], b[1], b[0])
    return float(metres)


@dataclass(frozen=True)
class LocalFrame:
    """Metres north and east of ``(lat, lon)``.

    Examples
    --------
    >>> f = LocalFrame(20.0, 110.0)
    >>> north, east = f.to_local([20.0001], [110.0])
    >>> round(float(north[0]), 2), round(float(east[0]), 2)
    (11.07, 0.0)
    >>> lat, lon = f.to_geo([11.07], [0.0])
    >>> round(float(lat[0]), 6), round(float(lon[0]), 6)
    (20.0001, 110.0)
    """

    lat: float
    lon: float

    @cached_property
    def _proj(self) -> Proj:
        return Proj(proj="aeqd", lat_0=self.lat, lon_0=self.lon, ellps="WGS84", units="m")

    def to_local(
        self, lat: ArrayLike, lon: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """North and east metres of the points ``lat, lon``."""
        east, north = self._proj(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
        return np.asarray(north, dtype=float), np.asarray(east, dtype=float)

    def to_geo(
        self, north: ArrayLike, east: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Latitudes and longitudes of the points ``north, east`` metres."""
        lon, lat = self._proj(
            np.asarray(east, dtype=float), np.asarray(north, dtype=float), inverse=True
        )
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)

    def point(self, lat: float, lon: float) -> tuple[float, float]:
        """``(north, east)`` of one point."""
        north, east = self.to_local([lat], [lon])
        return float(north[0]), float(east[0])

    def geo(self, north: float, east: float) -> tuple[float, float]:
        """``(lat, lon)`` of one point."""
        lat, lon = self.to_geo([north], [east])
        return float(lat[0]), float(lon[0])


@lru_cache(maxsize=64)
def _frame(lat: float, lon: float) -> LocalFrame:
    return LocalFrame(lat, lon)


def frame_near(lat: float, lon: float) -> LocalFrame:
    """A frame whose origin is within about 100 m of ``lat, lon`` (one per 0.001 degree,
    cached: the geometry of a field's parts shares a handful of them)."""
    return _frame(round(lat, 3), round(lon, 3))
