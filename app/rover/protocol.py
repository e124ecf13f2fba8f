"""MAVLink mission vocabulary shared by the builder, the link and the simulator.

Items are plain `MissionItemSpec` dataclasses; only the link and the simulator convert
them to MAVSDK's types, so the builder and the exports stay testable without a vehicle.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from dataclasses import asdict, dataclass, fields
from typing import Any

# MAV_CMD
NAV_WAYPOINT = 16
NAV_DELAY = 93
DO_JUMP = 177
DO_CHANGE_SPEED = 178
DO_SET_HOME = 179
DO_SET_RELAY = 181
DO_SET_SERVO = 183
DO_SET_ACTUATOR = 187
DO_SET_MISSION_CURRENT = 224
DO_REPOSITION = 192
NAV_TAKEOFF = 22
NAV_LAND = 21
NAV_RTL = 20
CONDITION_DELAY = 112

# MAV_FRAME
FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
GLOBAL_FRAMES = frozenset(
    {FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT}
)
FORBIDDEN_COMMANDS = frozenset({NAV_TAKEOFF, NAV_LAND, DO_SET_SERVO, DO_SET_RELAY})

# MAV_MISSION_RESULT
MISSION_RESULTS = {
    0: "MAV_MISSION_ACCEPTED",
    1: "MAV_MISSION_ERROR",
    2: "MAV_MISSION_UNSUPPORTED_FRAME",
    3: "MAV_MISSION_UNSUPPORTED",
    4: "MAV_MISSION_NO_SPACE",
    5: "MAV_MISSION_INVALID",
    6: "MAV_MISSION_INVALID_PARAM1",
    7: "MAV_MISSION_INVALID_PARAM2",
    8: "MAV_MISSION_INVALID_PARAM3",
    9: "MAV_MISSION_INVALID_PARAM4",
    10: "MAV_MISSION_INVALID_PARAM5_X",
    11: "MAV_MISSION_INVALID_PARAM6_Y",
    12: "MAV_MISSION_INVALID_PARAM7",
    13: "MAV_MISSION_INVALID_SEQUENCE",
    14: "MAV_MISSION_DENIED",
    15: "MAV_MISSION_OPERATION_CANCELLED",
}
COMMAND_NAMES = {
    NAV_WAYPOINT: "NAV_WAYPOINT",
    NAV_DELAY: "NAV_DELAY",
    DO_CHANGE_SPEED: "DO_CHANGE_SPEED",
    DO_SET_ACTUATOR: "DO_SET_ACTUATOR",
    DO_SET_SERVO: "DO_SET_SERVO",
    DO_SET_RELAY: "DO_SET_RELAY",
    NAV_TAKEOFF: "NAV_TAKEOFF",
    NAV_LAND: "NAV_LAND",
    DO_JUMP: "DO_JUMP",
    DO_SET_HOME: "DO_SET_HOME",
    NAV_RTL: "NAV_RTL",
    CONDITION_DELAY: "CONDITION_DELAY",
}


@dataclass(frozen=True)
class MissionItemSpec:
    """One MISSION_ITEM_INT: ``x``/``y`` are latitude/longitude in degrees x 1e7."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def name(self) -> str:
        return COMMAND_NAMES.get(self.command, f"command {self.command}")

    @property
    def latlon(self) -> tuple[float, float]:
        return self.x / 1e7, self.y / 1e7


def _f32(value: float) -> float:
    """``value`` as MAVLink carries it (float32)."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def _same(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return _f32(a) == _f32(b)


def first_difference(sent: list[MissionItemSpec], got: list[MissionItemSpec]) -> str | None:
    """Describe the first item that differs between two missions, or None if they match.

    ``current`` is not compared: vehicles report their own current item.
    """
    if len(sent) != len(got):
        return f"the vehicle holds {len(got)} items, {len(sent)} were sent"
    for a, b in zip(sent, got, strict=True):
        for f in fields(MissionItemSpec):
            if f.name == "current":
                continue
            va, vb = getattr(a, f.name), getattr(b, f.name)
            equal = _same(va, vb) if isinstance(va, float) or isinstance(vb, float) else va == vb
            if not equal:
                return f"item {a.seq} ({a.name}): {f.name} sent {va!r}, read back {vb!r}"
    return None


def checksum(items: list[MissionItemSpec]) -> str:
    """CRC-32 of the items as MAVLink carries them (float32 params), as 8 hex digits."""
    crc = 0
    for it in items:
        packed = struct.pack(
            "<HBHBffffiifB",
            it.seq,
            it.frame,
            it.command,
            it.autocontinue,
            *(_f32(p) for p in (it.param1, it.param2, it.param3, it.param4)),
            it.x,
            it.y,
            _f32(it.z),
            it.mission_type,
        )
        crc = zlib.crc32(packed, crc)
    return f"{crc:08x}"


def to_autopilot(name: str, sysid: int, **fields: Any) -> Any:
    """MAVLink message ``name`` for the vehicle's autopilot (component 1), for mavlink_direct."""
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    targets = {"target_system": sysid, "target_component": 1}
    return MavlinkMessage(
        message_name=name,
        system_id=0,
        component_id=0,
        target_system_id=sysid,
        target_component_id=1,
        fields_json=json.dumps({**targets, **fields}),
    )
