"""Mission files operators already use: QGroundControl .plan, Mission Planner .waypoints,
GeoJSON and KML."""

from __future__ import annotations

import json
import math
from typing import Any
from xml.sax.saxutils import escape

from app.rover.builder import BuiltMission, waypoints
from app.rover.protocol import MissionItemSpec

FORMATS = {
    "plan": ("application/json", "plan"),
    "waypoints": ("text/plain", "waypoints"),
    "geojson": ("application/geo+json", "geojson"),
    "kml": ("application/vnd.google-earth.kml+xml", "kml"),
}


def _param(value: float) -> float | None:
    return None if math.isnan(value) else value


def qgc_plan(items: list[MissionItemSpec], home: tuple[float, float], cruise_speed: float) -> str:
    """A QGroundControl plan file (PX4 firmware, ground rover)."""
    doc: dict[str, Any] = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "FieldAnt",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 10,
            "cruiseSpeed": cruise_speed,
            "hoverSpeed": cruise_speed,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [home[0], home[1], 0],
            "items": [
                {
                    "type": "SimpleItem",
                    "command": it.command,
                    "frame": it.frame,
                    "params": [
                        _param(it.param1),
                        _param(it.param2),
                        _param(it.param3),
                        _param(it.param4),
                        it.x / 1e7 if it.frame != 2 else 0,
                        it.y / 1e7 if it.frame != 2 else 0,
                        it.z,
                    ],
                    "autoContinue": bool(it.autocontinue),
                    "doJumpId": it.seq + 1,
                }
                for it in items
            ],
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }
    return json.dumps(doc, indent=2)


def mission_planner(items: list[MissionItemSpec]) -> str:
    """``QGC WPL 110``: one tab-separated line per item (PX4 does not treat row 0 as home)."""
    lines = ["QGC WPL 110"]
    for it in items:
        params = [0.0 if math.isnan(p) else p for p in (it.param1, it.param2, it.param3, it.param4)]
        lat, lon = (it.x / 1e7, it.y / 1e7) if it.frame != 2 else (0.0, 0.0)
        cols = [
            it.seq,
            it.current,
            it.frame,
            it.command,
            *params,
            f"{lat:.7f}",
            f"{lon:.7f}",
            it.z,
            it.autocontinue,
        ]
        lines.append("\t".join(str(c) for c in cols))
    return "\n".join(lines) + "\n"


def geojson(built: BuiltMission) -> str:
    """The route as a LineString and every stop as a Point with its seconds and pump value.

    Stops are made by the ground station between the parts of the mission, not by mission
    items: a vehicle driving the exported mission alone drives through them.
    """
    items = built.items
    route = [[it.y / 1e7, it.x / 1e7] for it in waypoints(items)]
    features: list[dict[str, Any]] = [
        {
            "type": "Feature",
            "properties": {
                "kind": "route",
                "waypoints": len(route),
                **built.forecast(),
            },
            "geometry": {"type": "LineString", "coordinates": route},
        },
    ]
    for stop in built.stops:
        it = waypoints(built.parts[stop.part])[-1]
        features.append(
            {
                "type": "Feature",
                "properties": {"kind": "refill" if stop.refill else "spray", **stop.as_dict()},
                "geometry": {"type": "Point", "coordinates": [it.y / 1e7, it.x / 1e7]},
            }
        )
    return json.dumps({"type": "FeatureCollection", "features": features})


def kml(items: list[MissionItemSpec], name: str) -> str:
    coords = " ".join(f"{it.y / 1e7:.7f},{it.x / 1e7:.7f},0" for it in waypoints(items))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<name>{escape(name)}</name>"
        f"<Placemark><name>{escape(name)} route</name><LineString><tessellate>1</tessellate>"
        f"<coordinates>{coords}</coordinates></LineString></Placemark>"
        "</Document></kml>\n"
    )


def render(format: str, built: BuiltMission, name: str) -> str:
    """The mission file of ``format`` (one of `FORMATS`)."""
    items = built.items
    if format == "plan":
        first = next(it for it in items if it.frame != 2)
        speed = next(it.param2 for it in items if it.command == 178)
        return qgc_plan(items, first.latlon, speed)
    if format == "waypoints":
        return mission_planner(items)
    if format == "geojson":
        return geojson(built)
    return kml(items, name)
