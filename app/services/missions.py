"""Missions: build a round's mission, record uploads, keep the track, store driven cruises."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import insert, select
from sqlalchemy.orm import Session

from app.config import Settings
from app.db import get_or_404, utcnow
from app.errors import Conflict, InvalidInput
from app.models import Cruise, Mission, MissionSample, Plan, Reading
from app.models.mission import ENDED, RUNNING, UPLOADED
from app.rover.builder import (
    BuiltMission,
    CrampedStart,
    MissionError,
    MissionSettings,
    Stop,
    build_mission,
    transit_mission,
)
from app.rover.geo import distance_m, frame_near
from app.rover.guard import KeepOut
from app.rover.protocol import NAV_WAYPOINT, MissionItemSpec, checksum
from app.rover.state import ActiveMission, Sample
from app.services import fields, plans
from app.services.fields import georef_of, grid_of
from app.services.paging import Window, page
from planner import FieldGrid, GeoReference, irrigated_mask, require_reachable, shortest_path
from planner.clearance import beyond_edge, clearance_at, clearance_map
from planner.vehicle import Vehicle

ROVER_SENSOR = "rover"
# Metres a rover with no room to turn where it stands may back out, shortest first.
BACK_OUT_M = (1.5, 2.5, 3.5)
# Gaps longer than this in the track (a lost link) deliver no water in the sums.
MAX_SAMPLE_GAP_S = 1.0


def mission_settings(settings: Settings) -> MissionSettings:
    return MissionSettings(
        pump_actuator_index=settings.pump_actuator_index,
        pump_on=settings.pump_on_value,
        pump_off=settings.pump_off_value,
        capacity=settings.mission_capacity,
        acceptance_radius_m=settings.acceptance_radius_m,
    )


def build_for_round(
    *,
    session: Session,
    settings: Settings,
    plan_id: int,
    number: int,
    vehicle: Vehicle | None = None,
    heading_deg: float | None = None,
    run: Callable[..., Any] | None = None,
    start_at: tuple[float, float] | None = None,
) -> tuple[Plan, BuiltMission]:
    """The mission of round ``number``, routed for a rover facing ``heading_deg`` (at
    ``start_at``, lat and lon, when it stands away from the round's first cell).

    ``run(fn, *args)`` runs the routing (CPU work) elsewhere, e.g. in `app.work.CpuPool`.
    A rover with no room to turn where it stands is `CrampedStart` (backing out may help).
    """
    plan = plans.get(session=session, plan_id=plan_id)
    result = plans.round_result(plan=plan, number=number)
    field = fields.get(session=session, field_id=plan.field_id)
    made_for = int(plan.params.get("history", {}).get("field_revision", 1))
    if made_for != field.revision:
        raise Conflict(
            f"plan {plan_id} was made before field {field.id} was last corrected (its cell "
            "size, corner, rotation or soil): its water and distances are out of date, plan "
            "again"
        )
    speed = float(plan.params.get("speed", settings.rover_speed_m_s))
    pump = float(plan.params.get("pump_l_per_s", settings.pump_l_per_s))
    edge_m = float(plan.params.get("edge_m", 0.0))  # as the plan's routes were made
    base = vehicle or Vehicle()
    args = (
        field.terrain,
        field.cell_size,
        (field.lat, field.lon, field.cell_size, field.rotation),
        result,
        mission_settings(settings),
        replace(base, speed=speed),
        pump,
        heading_deg,
        edge_m,
        start_at,
    )
    try:
        built = (run or _call)(_build, *args)
    except CrampedStart:
        raise
    except MissionError as exc:
        raise InvalidInput(f"plan {plan_id} round {number}: {exc}") from None
    return plan, built


def _call(fn: Callable[..., Any], *args: Any) -> Any:
    return fn(*args)


def _build(
    terrain: str,
    cell_size: float,
    georef: tuple[float, float, float, float],
    result: dict[str, Any],
    settings: MissionSettings,
    vehicle: Vehicle,
    pump: float,
    heading_deg: float | None,
    edge_m: float,
    start_at: tuple[float, float] | None = None,
) -> BuiltMission:
    """`build_mission` from plain data (it runs in a worker process)."""
    from planner import GeoReference, parse_text
    from planner.route import RouteParams

    return build_mission(
        parse_text(terrain, cell_size=cell_size),
        GeoReference(*georef),
        result,
        settings,
        vehicle=vehicle,
        pump_l_per_s=pump,
        heading_deg=heading_deg,
        route_params=RouteParams(edge_m=edge_m),
        start_at=start_at,
    )


def build_transit(
    *,
    session: Session,
    settings: Settings,
    field_id: int,
    rover: dict[str, Any],
    to: tuple[int, int],
    vehicle: Vehicle | None,
    run: Callable[..., Any] | None = None,
    start_at: tuple[float, float] | None = None,
) -> BuiltMission:
    """The transit mission from the rover's cell to ``to`` (`app.rover.builder`), set
    off from ``start_at`` (lat, lon) when given."""
    field = fields.get(session=session, field_id=field_id)
    grid, georef = grid_of(field), georef_of(field)
    if rover.get("lat") is None or rover.get("lon") is None:
        raise Conflict("the rover reports no position: it cannot be sent anywhere")
    here = fields.rover_cell(grid, georef, rover["lat"], rover["lon"])
    target = grid.check_cell(to, "to")
    if target == here:
        raise Conflict(f"the rover already stands on {target}")
    require_reachable(grid, here, target)
    _, path = shortest_path(grid, here, target)
    base = vehicle or Vehicle()
    args = (
        field.terrain,
        field.cell_size,
        (field.lat, field.lon, field.cell_size, field.rotation),
        path,
        mission_settings(settings),
        replace(base, speed=settings.rover_speed_m_s),
        rover.get("heading") if rover.get("connected") else None,
        settings.rover_edge_m,
        start_at,
    )
    try:
        built: BuiltMission = (run or _call)(_build_transit, *args)
    except CrampedStart:
        raise
    except MissionError as exc:
        raise InvalidInput(f"the way from {here} to {target}: {exc}") from None
    return built


def _build_transit(
    terrain: str,
    cell_size: float,
    georef: tuple[float, float, float, float],
    path: NDArray[np.int64],
    settings: MissionSettings,
    vehicle: Vehicle,
    heading_deg: float | None,
    edge_m: float,
    start_at: tuple[float, float] | None = None,
) -> BuiltMission:
    """`transit_mission` from plain data (it runs in a worker process)."""
    from planner import GeoReference, parse_text
    from planner.route import RouteParams

    return transit_mission(
        parse_text(terrain, cell_size=cell_size),
        GeoReference(*georef),
        path,
        settings,
        vehicle=vehicle,
        heading_deg=heading_deg,
        route_params=RouteParams(edge_m=edge_m),
        start_at=start_at,
    )


def back_out_room(
    *, session: Session, field_id: int, rover: dict[str, Any], settings: Settings
) -> list[tuple[float, tuple[float, float]]]:
    """How far the rover could back out where it stands: each of `BACK_OUT_M` whose
    straight way behind it (and half a metre more) keeps ``rover_keep_out_m`` clear of
    water and obstacles and within the headland, with the point it would reach."""
    field = fields.get(session=session, field_id=field_id)
    keep_out = KeepOut(grid_of(field), georef_of(field), edge_m=settings.rover_edge_m)
    lat, lon, heading = rover.get("lat"), rover.get("lon"), rover.get("heading")
    if lat is None or lon is None or heading is None:
        return []
    frame = frame_near(lat, lon)
    n0, e0 = frame.point(lat, lon)
    back = np.array([-np.cos(np.radians(heading)), -np.sin(np.radians(heading))])
    room = []
    for metres in BACK_OUT_M:
        along = np.arange(0.0, metres + 0.5, 0.1)
        lats, lons = frame.to_geo(n0 + back[0] * along, e0 + back[1] * along)
        if keep_out.least_clearance(lats, lons) >= settings.rover_keep_out_m:
            room.append((metres, frame.geo(n0 + back[0] * metres, e0 + back[1] * metres)))
    return room


def check_start(built: BuiltMission, rover: dict[str, Any], limit_m: float) -> None:
    """The route must begin where the rover stands."""
    if rover.get("lat") is None:
        return
    first = next(it for it in built.items if it.command == NAV_WAYPOINT)
    gap = distance_m((rover["lat"], rover["lon"]), first.latlon)
    if gap > limit_m:
        raise Conflict(
            f"the first waypoint is {gap:.1f} m from the rover (limit {limit_m:g} m): "
            "drive it to the start first"
        )


def record_upload(
    *,
    session: Session,
    plan: Plan | None,
    number: int,
    built: BuiltMission,
    url: str,
    seconds: float,
    field_id: int | None = None,
) -> Mission:
    """The uploaded mission of a plan's round ``number``, or a transit (no plan, round 0,
    on ``field_id``)."""
    items = built.items
    mission = Mission(
        field_id=plan.field_id if plan is not None else field_id,
        plan_id=plan.id if plan is not None else None,
        round=number,
        state=UPLOADED,
        items=[it.as_dict() for it in items],
        count=len(items),
        waypoints=built.waypoints,
        checksum=checksum(items),
        rover_url=url,
        upload_seconds=seconds,
        parts=[[it.as_dict() for it in part] for part in built.parts],
        stops=[s.as_dict() for s in built.stops],
        forecast=built.forecast(),
    )
    session.add(mission)
    session.flush()
    return mission


def get(*, session: Session, mission_id: int) -> Mission:
    return get_or_404(session, Mission, mission_id, "mission")


def active_of(*, session: Session, mission: Mission) -> ActiveMission:
    """What the rover link needs to know of a recorded mission (and of its field)."""
    field = fields.get(session=session, field_id=mission.field_id)
    grid = grid_of(field)
    clearance_map(grid, edge=False)  # computed here, not in the rover link's thread
    return ActiveMission(
        id=mission.id,
        parts=[[MissionItemSpec(**it) for it in part] for part in mission.parts],
        stops=[Stop(**s) for s in mission.stops],
        phase=mission.phase if mission.state in (UPLOADED, RUNNING) else mission.state,
        keep_out=KeepOut(grid, georef_of(field)),
        seconds=(mission.forecast or {}).get("seconds"),
        progress=mission.progress,
    )


def latest_live(*, session: Session) -> Mission | None:
    """The newest mission that is uploaded or running (what the rover should hold)."""
    return session.scalars(
        select(Mission).where(Mission.state.in_((UPLOADED, RUNNING))).order_by(Mission.id.desc())
    ).first()


def list_for_field(
    *, session: Session, field_id: int, window: Window
) -> tuple[Sequence[Mission], int]:
    stmt = select(Mission).where(Mission.field_id == field_id)
    return page(session, stmt.order_by(Mission.id), window)


def mark_running(*, session: Session, mission_id: int) -> Mission:
    mission = get(session=session, mission_id=mission_id)
    if mission.state == UPLOADED:
        mission.state, mission.started_at = RUNNING, utcnow()
    return mission


# Phases (`app.rover.machine.Phase`) in which a mission counts as running.
RUNNING_PHASES = frozenset(
    {"driving", "recovering", "spraying", "refilling", "advancing", "braking"}
)


def save_progress(*, session: Session, mission_id: int, progress: dict[str, Any]) -> None:
    """Where the rover's pilot says the mission is (its phase, part, item, a stop's
    seconds left): what a restarted server takes it up from. An ended mission keeps
    what its end stored."""
    mission = session.get(Mission, mission_id)
    if mission is None or mission.state in ENDED:
        return
    mission.phase, mission.progress = str(progress["phase"]), dict(progress)
    if mission.phase in RUNNING_PHASES and mission.state == UPLOADED:
        mission.state, mission.started_at = RUNNING, mission.started_at or utcnow()


def record_after_end(*, session: Session, mission_id: int, moved_m: float, held: bool) -> None:
    """A rover that moved after its mission ended: on the cruise, so the record says so."""
    mission = session.get(Mission, mission_id)
    cruise = session.get(Cruise, mission.cruise_id) if mission and mission.cruise_id else None
    if cruise is None:
        return
    cruise.extra = {**cruise.extra, "after_end": {"moved_m": moved_m, "held": held}}


def require_state(mission: Mission, *states: str) -> None:
    if mission.state not in states:
        if mission.state in ENDED:
            raise Conflict(f"mission {mission.id} has ended ({mission.state})")
        raise Conflict(f"mission {mission.id} is {mission.state}, not {' or '.join(states)}")


def save_samples(*, session: Session, mission_id: int, samples: list[Sample]) -> None:
    session.execute(
        insert(MissionSample),
        [
            {
                "mission_id": mission_id,
                "t": s.t,
                "lat": s.lat,
                "lon": s.lon,
                "flow": s.flow,
                "drought": s.drought,
            }
            for s in samples
        ],
    )


def track_of(*, session: Session, mission_id: int) -> NDArray[np.float64]:
    """``(k, 5)`` rows of t, lat, lon, flow, drought (NaN for position samples)."""
    rows = session.execute(
        select(
            MissionSample.t,
            MissionSample.lat,
            MissionSample.lon,
            MissionSample.flow,
            MissionSample.drought,
        )
        .where(MissionSample.mission_id == mission_id)
        .order_by(MissionSample.t, MissionSample.id)
    ).all()
    return np.array(
        [(t, a, b, f, np.nan if d is None else d) for t, a, b, f, d in rows], dtype=float
    ).reshape(-1, 5)


@dataclass(frozen=True)
class Driven:
    """What a recorded track did on its field: the cells it crossed, the water it gave
    (litres per sample and per crop cell, cells sprayed), how deep it went into water or
    obstacles and how far beyond the field's edge."""

    positions: NDArray[np.float64]
    path: list[list[int]]
    delivered: NDArray[np.float64]
    sprayed: NDArray[np.bool_]
    per_cell: NDArray[np.float64]
    incursion_m: float
    off_field_m: float


def driven_on_field(
    track: NDArray[np.float64],
    grid: FieldGrid,
    georef: GeoReference,
    radius: int,
    pump: float,
    clock_rate: float = 1.0,
) -> Driven:
    """Water comes from the pump flow the vehicle reported (full flow ``pump`` L/s, for
    the vehicle's seconds: ``clock_rate`` of them in each of ours, more than one for a
    simulator on a fast clock); each interval's litres go to the crop cells within
    ``radius`` of where the rover was."""
    rows, cols = grid.shape
    positions = track[np.isnan(track[:, 4])]
    gr, gc = georef.latlon_to_grid(positions[:, 1], positions[:, 2])
    r, c = np.floor(gr).astype(np.int64), np.floor(gc).astype(np.int64)
    inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
    cells = np.stack([r, c], axis=1)
    path = [
        cells[k].tolist()
        for k in np.flatnonzero(inside)
        if k == 0 or (cells[k] != cells[k - 1]).any()
    ]
    dt = np.minimum(np.diff(positions[:, 0], append=positions[-1:, 0]), MAX_SAMPLE_GAP_S)
    dt = dt * clock_rate
    delivered = positions[:, 3] * pump * dt if len(positions) else np.zeros(0)
    spraying = inside & (positions[:, 3] > 0.02) if len(positions) else inside
    sprayed = irrigated_mask(grid.shape, cells[spraying], radius) & grid.traversable
    per_cell = np.zeros(grid.shape)
    for k in np.flatnonzero(spraying):
        near = irrigated_mask(grid.shape, cells[k : k + 1], radius) & grid.crop
        if near.any():
            per_cell[near] += delivered[k] / near.sum()
    # How deep the rover went into obstacles or water, how far off the field.
    depth = -clearance_at(grid, gr - 0.5, gc - 0.5, edge=False) if len(positions) else np.zeros(1)
    beyond = beyond_edge(grid, gr - 0.5, gc - 0.5) if len(positions) else np.zeros(1)
    return Driven(
        positions,
        path,
        delivered,
        sprayed,
        per_cell,
        float(max(depth.max(initial=0.0), 0.0)),
        float(beyond.max(initial=0.0)),
    )


def end_undriven(*, session: Session, mission_id: int, status: str, reason: str | None) -> None:
    """A mission that ended before it was started (stopped while uploaded): no cruise."""
    mission = session.get(Mission, mission_id)
    if mission is None or mission.state in ENDED:
        return
    mission.state = mission.phase = status
    mission.reason, mission.ended_at = reason, utcnow()


def store_cruise(
    *, session: Session, settings: Settings, mission_id: int, status: str, reason: str | None
) -> Cruise | None:
    """The cruise the rover really drove, from the mission's recorded track (see
    `driven_on_field`); the sensor's readings become one reading per cell (their mean and count).
    """
    mission = session.get(Mission, mission_id)
    if mission is None or mission.state in ENDED:
        return None
    plan = session.get(Plan, mission.plan_id) if mission.plan_id is not None else None
    field = fields.get(session=session, field_id=mission.field_id)
    grid, georef = fields.grid_of(field), fields.georef_of(field)
    params = plan.params if plan else {}
    track = track_of(session=session, mission_id=mission_id)
    rate = float((mission.progress or {}).get("rate") or 1.0)
    driven = driven_on_field(
        track,
        grid,
        georef,
        radius=int(params.get("spray_radius", 1)),
        pump=float(params.get("pump_l_per_s", settings.pump_l_per_s)),
        clock_rate=rate,
    )
    started = datetime.fromtimestamp(track[0, 0], UTC) if len(track) else utcnow()
    ended = datetime.fromtimestamp(track[-1, 0], UTC) if len(track) else utcnow()
    cruise = Cruise(
        field_id=field.id,
        plan_id=mission.plan_id,
        round=mission.round,
        mode="driven",
        status=status,
        path=driven.path,
        irrigated=np.argwhere(driven.sprayed).tolist(),
        litres=round(float(driven.delivered.sum()), 3),
        readings_taken=0,
        started_at=mission.started_at or started,
        ended_at=ended,
        extra={
            "mission_id": mission.id,
            "track_points": len(driven.positions),
            "metres": round(metres_driven(driven.positions), 2),
            "seconds": round(float(track[-1, 0] - track[0, 0]) * rate, 1) if len(track) else 0.0,
            "clock_rate": rate,
            "incursion_m": round(driven.incursion_m, 3),
            "off_field_m": round(driven.off_field_m, 3),
            "forecast": mission.forecast,
            "track": _decimated(driven.positions),
            "litres_per_cell": [
                [int(a), int(b), round(float(driven.per_cell[a, b]), 4)]
                for a, b in np.argwhere(driven.per_cell > 0)
            ],
            "reason": reason,
        },
    )
    session.add(cruise)
    session.flush()
    cruise.readings_taken = _store_readings(session, field.id, cruise.id, track, georef, grid.shape)
    mission.state = mission.phase = status
    mission.reason = reason
    mission.ended_at = utcnow()
    mission.cruise_id = cruise.id
    session.flush()
    return cruise


def _decimated(positions: NDArray[np.float64], most: int = 3000) -> list[list[float]]:
    """``[t, lat, lon, flow]`` rows of the driven track, at most ``most`` of them."""
    step = max(1, -(-len(positions) // most))
    return [
        [round(t, 2), round(lat, 8), round(lon, 8), round(flow, 3)]
        for t, lat, lon, flow, _ in positions[::step].tolist()
    ]


def metres_driven(positions: NDArray[np.float64], step_m: float = 0.3) -> float:
    """Distance driven: the position estimate wanders a few centimetres while the rover
    stands, so only moves of ``step_m`` from the last counted point count."""
    if len(positions) < 2:
        return 0.0
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    total, last = 0.0, positions[0]
    for row in positions[1:]:
        _, _, d = geod.inv(last[2], last[1], row[2], row[1])
        if d >= step_m:
            total, last = total + d, row
    return float(total)


def _store_readings(
    session: Session,
    field_id: int,
    cruise_id: int,
    track: NDArray[np.float64],
    georef: Any,
    shape: tuple[int, int],
) -> int:
    """One reading per cell the sensor read: the mean of its readings, at the last one."""
    readings = track[~np.isnan(track[:, 4])]
    if not len(readings):
        return 0
    r, c = georef.latlon_to_cell(readings[:, 1], readings[:, 2])
    inside = (r >= 0) & (r < shape[0]) & (c >= 0) & (c < shape[1])
    flat = r[inside] * shape[1] + c[inside]
    values = np.clip(readings[inside, 4], 0.0, 1.0)
    rows = []
    for cell in np.unique(flat):
        pick = np.flatnonzero(flat == cell)
        last = pick[-1]
        mean = float(values[pick].mean())
        sub = readings[inside][last]
        rows.append(
            Reading(
                field_id=field_id,
                cruise_id=cruise_id,
                sensor_id=ROVER_SENSOR,
                measured_at=datetime.fromtimestamp(sub[0], UTC),
                lat=float(sub[1]),
                lon=float(sub[2]),
                row=int(cell // shape[1]),
                col=int(cell % shape[1]),
                kind="drought",
                value=round(mean, 4),
                drought=round(mean, 4),
                samples=len(pick),
            )
        )
    session.add_all(rows)
    return len(rows)
