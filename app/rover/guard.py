"""Keeping a PX4 rover on its route: how far it strayed, and the rest of a part to resend.

PX4's rover (SIH Ackermann, SITL) sometimes overshoots a waypoint outside its acceptance
radius and then drives straight on for good (a farm run ended 390 m off the field, an
orchard run drove through the pond). The link watches the distance from the rover to
the part it drives, and how deep it is inside water, obstacles or beyond the field's
edge (`KeepOut`); past either limit it holds the rover and sends the rest of the part
again, starting where the rover stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from app.rover.protocol import (
    DO_CHANGE_SPEED,
    DO_SET_ACTUATOR,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    NAV_WAYPOINT,
    MissionItemSpec,
)
from planner import FieldGrid, GeoReference
from planner.clearance import clearance_at

_M_PER_DEG = 111_320.0


@dataclass(frozen=True)
class KeepOut:
    """The field's non-drivable ground (water, obstacles, beyond the edge)."""

    field: FieldGrid
    georef: GeoReference

    def depth(self, lat: float, lon: float) -> float:
        """Metres inside non-drivable ground at ``lat, lon`` (0 on drivable ground)."""
        r, c = self.georef.latlon_to_grid([lat], [lon])
        clear = clearance_at(self.field, np.asarray(r) - 0.5, np.asarray(c) - 0.5)
        return float(max(-clear[0], 0.0))


def distance_to_route(lat: float, lon: float, items: list[MissionItemSpec]) -> float:
    """Metres from ``lat, lon`` to the polyline of the items' waypoints (inf without any).

    Local flat-earth metres around the point: parts are tens of metres long."""
    wps = [(it.x / 1e7, it.y / 1e7) for it in items if it.command == NAV_WAYPOINT]
    if not wps:
        return math.inf
    ll = np.array(wps)
    pts = np.stack(
        [
            (ll[:, 0] - lat) * _M_PER_DEG,
            (ll[:, 1] - lon) * _M_PER_DEG * math.cos(math.radians(lat)),
        ],
        axis=1,
    )
    if len(pts) == 1:
        return float(np.hypot(*pts[0]))
    a, b = pts[:-1], pts[1:]
    ab = b - a
    length2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    t = np.clip(-(a * ab).sum(axis=1) / length2, 0.0, 1.0)  # the point is the origin
    nearest = a + ab * t[:, None]
    return float(np.hypot(nearest[:, 0], nearest[:, 1]).min())


def rest_of_part(
    items: list[MissionItemSpec], seq: int, lat: float, lon: float
) -> list[MissionItemSpec]:
    """The part from item ``seq`` (where the vehicle was heading) on, starting at a
    waypoint where the rover stands, with the speed and pump settings then in force."""
    before = items[: max(seq, 0)]
    speed = next((it for it in reversed(before) if it.command == DO_CHANGE_SPEED), None)
    pump = next((it for it in reversed(before) if it.command == DO_SET_ACTUATOR), None)
    first = next(it for it in items if it.command == NAV_WAYPOINT)
    here = replace(
        first, frame=FRAME_GLOBAL_RELATIVE_ALT_INT, x=round(lat * 1e7), y=round(lon * 1e7)
    )
    rest = items[max(seq, 0) :]
    head = [it for it in (speed, here, pump) if it is not None]
    return [replace(it, seq=k, current=int(k == 0)) for k, it in enumerate([*head, *rest])]
