"""The simulated rover over real MAVLink behaves as the PX4 SITL rover was measured to."""

from __future__ import annotations

import json
import math

import pytest
import shapely
from mavsdk.plugins.action import Action
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw, MissionRawError
from mavsdk.plugins.telemetry import Telemetry

from app.rover import exports
from app.rover.builder import MissionSettings, build_mission
from app.rover.protocol import MissionItemSpec, first_difference
from planner.vehicle import Vehicle
from tests.rovers import ground_station, sim_rover
from tests.waiting import wait_for

from .test_builder import GEO, STRIP, round_result

pytestmark = pytest.mark.slow

HOME = (20.0, 110.0)
M = 111_320.0


def raw(items: list[MissionItemSpec]) -> list[MissionItem]:
    return [MissionItem(**it.as_dict()) for it in items]


def spec(item: MissionItem) -> MissionItemSpec:
    return MissionItemSpec(**{k: getattr(item, k) for k in MissionItemSpec.__dataclass_fields__})


def item(seq: int, command: int, frame: int, north: float = 0.0, **kw: float) -> MissionItem:
    params = {"param1": 0.0, "param2": 0.5 if command == 16 else 0.0, "param3": 0.0, "param4": 0.0}
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=int(seq == 0),
        autocontinue=1,
        x=round((HOME[0] + north / M) * 1e7),
        y=round(HOME[1] * 1e7),
        z=0.0,
        mission_type=0,
        **{**params, **kw},
    )


class Vehicle_:
    """A ground station's view of the simulator: plugins and what it hears."""

    def __init__(self, system) -> None:  # type: ignore[no-untyped-def]
        self.mission, self.action = MissionRaw(system), Action(system)
        self.telemetry, self.direct = Telemetry(system), MavlinkDirect(system)
        self.texts: list[str] = []
        self.servo: list[int] = []
        self.current: list[dict] = []
        self.readings: list[tuple[int, float]] = []
        self.telemetry.subscribe_status_text(lambda t, _u: self.texts.append(t.text))
        self.direct.subscribe_message(
            "SERVO_OUTPUT_RAW",
            lambda m, _u: self.servo.append(json.loads(m.fields_json)["servo3_raw"]),
        )
        self.direct.subscribe_message(
            "MISSION_CURRENT", lambda m, _u: self.current.append(json.loads(m.fields_json))
        )
        self.direct.subscribe_message(
            "NAMED_VALUE_FLOAT",
            lambda m, _u: self.readings.append(
                (m.component_id, json.loads(m.fields_json)["value"])
            ),
        )


@pytest.fixture(scope="module")
def rover():  # type: ignore[no-untyped-def]
    with (
        sim_rover("--home", f"{HOME[0]},{HOME[1]}", speedup=10) as (port, _proc),
        ground_station(port) as system,
    ):
        yield Vehicle_(system)


@pytest.mark.parametrize(
    ("bad", "result"),
    [
        (item(1, 183, 2, param1=1, param2=1500), "UNSUPPORTED"),  # DO_SET_SERVO
        (item(1, 181, 2, param1=0, param2=1), "UNSUPPORTED"),  # DO_SET_RELAY
        # a waypoint in the mission frame: MAV_MISSION_UNSUPPORTED_FRAME, which MAVSDK reports
        # as UNSUPPORTED (the API test checks the MAVLink name the link reads off the ACK)
        (item(1, 16, 2), "UNSUPPORTED"),
        (item(1, 178, 6, param1=1, param2=0.5), "UNSUPPORTED"),  # DO_CHANGE_SPEED in a global frame
    ],
)
def test_refuses_what_px4_refuses(rover, bad: MissionItem, result: str) -> None:  # type: ignore[no-untyped-def]
    good = [item(0, 16, 6), item(1, 16, 6, north=5.0)]
    rover.mission.upload_mission(good)
    with pytest.raises(MissionRawError) as refused:
        rover.mission.upload_mission([item(0, 16, 6), bad])
    assert refused.value.result.name == result
    # A refused upload leaves the previous mission in place, as PX4 does.
    back = [spec(x) for x in rover.mission.download_mission()]
    assert first_difference([spec(x) for x in good], back) is None


def test_a_mission_px4_would_reject_is_stored_and_will_not_start(rover) -> None:  # type: ignore[no-untyped-def]
    rover.mission.upload_mission([item(0, 22, 6), item(1, 16, 6, north=5.0)])  # TAKEOFF
    # Stored (two items), but no valid mission: MISSION_CURRENT says so.
    wait_for(
        lambda: (
            rover.current
            and (rover.current[-1]["total"], rover.current[-1]["mission_state"]) == (2, 1)
        ),
        5,
        "the mission state",
    )
    rover.action.arm()
    with pytest.raises(MissionRawError):  # PX4 answers yes, then refuses to switch; MAVSDK's
        rover.mission.start_mission()  # action_server can only deny (docs/rover.md)
    wait_for(lambda: "Switching to Mission is currently not available" in rover.texts, 5, "refusal")
    wait_for(lambda: rover.telemetry.flight_mode().name == "HOLD", 5, "HOLD")
    rover.action.disarm()


def test_drives_to_the_end_then_loiters_armed_with_the_pump_as_told(rover) -> None:  # type: ignore[no-untyped-def]
    mission = [
        item(0, 178, 2, param1=1, param2=1.0, param3=-1),
        item(1, 187, 2, param1=0.5, param2=math.nan, param3=math.nan, param4=math.nan),
        item(2, 16, 6),
        item(3, 16, 6, north=6.0),
    ]
    rover.mission.upload_mission(mission)
    rover.action.arm()
    wait_for(lambda: rover.servo and rover.servo[-1] != 900, 5, "armed outputs")
    rover.mission.start_mission()
    wait_for(lambda: rover.current[-1]["mission_state"] == 5, 30, f"the end ({rover.texts[-5:]})")
    assert 1750 in rover.servo  # 1500 + 500 * 0.5: the pump at half flow
    end = rover.telemetry.position()
    assert abs((end.latitude_deg - HOME[0]) * M - 6.0) <= 0.6
    wait_for(lambda: rover.telemetry.flight_mode().name == "HOLD", 5, "HOLD")
    assert rover.telemetry.armed()
    assert rover.current[-1]["mission_state"] == 5
    ack = rover.direct.send_command(
        MavlinkMessage(
            message_name="COMMAND_LONG",
            system_id=0,
            component_id=0,
            target_system_id=1,
            target_component_id=1,
            fields_json=json.dumps(
                {
                    "target_system": 1,
                    "target_component": 1,
                    "command": 187,
                    "confirmation": 0,
                    "param1": -1.0,
                    "param2": None,
                    "param3": None,
                    "param4": None,
                    "param5": None,
                    "param6": None,
                    "param7": 0,
                }
            ),
        )
    )
    assert json.loads(ack.fields_json)["result"] == 0
    wait_for(lambda: rover.servo[-1] == 1000, 5, "the pump off")
    rover.action.disarm()
    wait_for(lambda: rover.servo[-1] == 900, 5, "disarmed outputs")


def test_the_sensor_is_its_own_component(rover) -> None:  # type: ignore[no-untyped-def]
    wait_for(lambda: len(rover.readings) > 3, 10, "sensor readings")
    assert {c for c, _ in rover.readings} == {158}  # the autopilot sends none itself
    assert all(0.0 <= v <= 1.0 for _, v in rover.readings)


def test_exports_read_back_with_mavsdk_importers_and_shapely(rover) -> None:  # type: ignore[no-untyped-def]
    result = round_result(STRIP, (4, 4), (4, 21), tank_litres=200.0)
    built = build_mission(
        STRIP, GEO, result, MissionSettings(), vehicle=Vehicle(), pump_l_per_s=0.2
    )
    items = built.items
    plan = rover.mission.import_qgroundcontrol_mission_from_string(
        exports.render("plan", built, "x")
    )
    assert first_difference(items, [spec(x) for x in plan.mission_items]) is None
    wpl = rover.mission.import_mission_planner_mission_from_string(exports.mission_planner(items))
    back = [spec(x) for x in wpl.mission_items]
    assert len(back) == len(items)
    for a, b in zip(items, back, strict=True):
        assert (a.command, a.frame, a.x, a.y) == (b.command, b.frame, b.x, b.y)
    doc = json.loads(exports.geojson(built))
    route = shapely.geometry.shape(doc["features"][0]["geometry"])
    assert isinstance(route, shapely.LineString) and len(route.coords) == built.waypoints
    stops = doc["features"][1:]
    assert len(stops) == len(built.stops) and all(f["properties"]["kind"] == "spray" for f in stops)
    assert all(route.distance(shapely.geometry.shape(f["geometry"])) < 1e-9 for f in stops)
    import xml.etree.ElementTree as ET

    kml = ET.fromstring(exports.kml(items, "North & plot"))
    coords = kml.find(".//{http://www.opengis.net/kml/2.2}coordinates")
    assert coords is not None and len(coords.text.split()) == built.waypoints  # type: ignore[union-attr]


def test_refuses_the_item_it_was_told_to_refuse() -> None:
    with (
        sim_rover("--refuse-item", "1", "--home", f"{HOME[0]},{HOME[1]}") as (port, _),
        ground_station(port) as system,
    ):
        with pytest.raises(MissionRawError) as refused:
            MissionRaw(system).upload_mission([item(0, 16, 6), item(1, 16, 6, north=3.0)])
        assert refused.value.result.name == "DENIED"
