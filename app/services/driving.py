"""Driving a mission: the steps between the database and the rover link, in order.

Every check that needs no rover comes first (a missing plan is a 404, not a 503); the
rover's work runs in the rover link's own thread (`RoverControl.call`), database work in a worker
thread (anyio's, as Starlette's own thread pool is), so neither waits on the other's
loop; nothing here imports the web framework.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any, TypeVar

from anyio.to_thread import run_sync as in_thread
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db import session_scope
from app.errors import Conflict, InvalidInput, RoverUnavailable
from app.models import Mission
from app.models.mission import RUNNING, UPLOADED
from app.rover import exports
from app.rover.builder import BuiltMission, CrampedStart
from app.rover.control import RoverControl
from app.rover.state import ActiveMission
from app.services import fields, missions, plans
from app.work import CpuPool

Factory = sessionmaker[Session]
T = TypeVar("T")


@dataclass(frozen=True)
class Sent:
    """An uploaded mission: its record, what was built, and whether the vehicle's
    read-back had the checksum of what was sent."""

    mission: Mission
    built: BuiltMission
    verified: bool


def require_link(link: RoverControl | None) -> RoverControl:
    if link is None:
        raise RoverUnavailable("no rover link is configured (set FIELDANT_ROVER_URL)")
    return link


async def _round_exists(factory: Factory, plan_id: int, number: int) -> None:
    def check() -> None:
        with factory() as s:
            plans.round_result(plan=plans.get(session=s, plan_id=plan_id), number=number)

    await in_thread(check)


async def build(
    *,
    factory: Factory,
    settings: Settings,
    link: RoverControl | None,
    plan_id: int,
    number: int,
    cpu: CpuPool | None = None,
) -> tuple[Any, BuiltMission]:
    """The round's mission for the rover as it stands (its parameters, its heading).

    The routing runs in ``cpu`` (worker processes) when given: see `app.work`."""
    await _round_exists(factory, plan_id, number)
    try:
        return await _build(
            factory=factory, settings=settings, link=link, plan_id=plan_id, number=number, cpu=cpu
        )
    except CrampedStart as exc:
        raise Conflict(f"{exc}: an upload backs the rover out first, if it has room") from None


async def _build(
    *,
    factory: Factory,
    settings: Settings,
    link: RoverControl | None,
    plan_id: int,
    number: int,
    cpu: CpuPool | None,
    start_at: tuple[float, float] | None = None,
) -> tuple[Any, BuiltMission]:
    """`build` once the round is known to exist."""
    state = link.snapshot() if link is not None else {}
    vehicle = link.vehicle if link is not None else None

    def make() -> tuple[Any, BuiltMission]:
        with factory() as s:
            return missions.build_for_round(
                session=s,
                settings=settings,
                plan_id=plan_id,
                number=number,
                vehicle=vehicle,
                heading_deg=state.get("heading") if state.get("connected") else None,
                run=cpu.run if cpu is not None else None,
                start_at=start_at,
            )

    return await in_thread(make)


#: times the rover is backed out before the operator is asked to turn it by hand
BACK_OUT_TRIES = 3


async def _unstranded(
    factory: Factory,
    settings: Settings,
    link: RoverControl,
    field_id: int,
    build: Callable[[tuple[float, float] | None], Awaitable[T]],
) -> T:
    """``build(start_at)`` for the rover where it stands; when it has no room to turn
    there (`CrampedStart`), it backs out first, as far as needed (the shortest of
    `missions.BACK_OUT_M` whose way behind it is clear and from whose end the route
    fits), and the mission sets off from where it then stands. Only with no such room
    is the operator asked to turn the rover by hand."""
    try:
        return await build(None)
    except CrampedStart as cramped:
        reason = str(cramped)

    def room(rover: dict[str, Any]) -> list[tuple[float, tuple[float, float]]]:
        with factory() as s:
            return missions.back_out_room(
                session=s, field_id=field_id, rover=rover, settings=settings
            )

    # Backed out, the rover stands where it stopped, not where it was sent (PX4 drifts,
    # a loaded machine stops it short or long): route from there, and if that is still
    # cramped, back out again from there.
    for _ in range(BACK_OUT_TRIES):
        backed = False
        for metres, there in await in_thread(room, link.snapshot()):
            try:
                await build(there)  # the route from there fits: back out, route again
            except (CrampedStart, InvalidInput):  # no turn from there either
                continue
            await link.call(link.back_out(metres))
            backed = True
            break
        if not backed:
            break
        after = link.snapshot()
        try:
            return await build((after["lat"], after["lon"]))
        except CrampedStart as again:
            reason = f"{again} (after backing out)"
    raise Conflict(
        f"{reason}, nor room to back out (up to {missions.BACK_OUT_M[-1]:g} m clear behind "
        "it): turn the rover by hand"
    )


async def export(
    *,
    factory: Factory,
    settings: Settings,
    plan_id: int,
    number: int,
    format: str,
    cpu: CpuPool | None = None,
) -> tuple[str, str, str]:
    """The round as a mission file of ``format`` (`app.rover.exports.FORMATS`): its text,
    media type and file name. Built for a rover at rest, as a ground station would load
    it."""
    plan, built = await build(
        factory=factory, settings=settings, link=None, plan_id=plan_id, number=number, cpu=cpu
    )

    def field_name() -> str:
        with factory() as s:
            return fields.get(session=s, field_id=plan.field_id).name

    name = f"{await in_thread(field_name)} plan {plan_id} round {number}"
    media, ext = exports.FORMATS[format]
    return exports.render(format, built, name), media, f"fieldant-plan{plan_id}-round{number}.{ext}"


async def upload(
    *,
    factory: Factory,
    settings: Settings,
    link: RoverControl | None,
    plan_id: int,
    number: int,
    cpu: CpuPool | None = None,
) -> Sent:
    await _round_exists(factory, plan_id, number)
    link = require_link(link)

    async def make(start_at: tuple[float, float] | None) -> tuple[Any, BuiltMission]:
        return await _build(
            factory=factory,
            settings=settings,
            link=link,
            plan_id=plan_id,
            number=number,
            cpu=cpu,
            start_at=start_at,
        )

    plan, built = await _unstranded(
        factory, settings, link, await _field_of(factory, plan_id), make
    )
    rover = link.snapshot()
    missions.check_start(built, rover, settings.max_first_waypoint_m)
    if rover.get("lat") is not None and rover.get("lon") is not None:
        built = built.starting_at(rover["lat"], rover["lon"])
    return await _send(factory, link, built, plan=plan, number=number, field_id=plan.field_id)


async def transit(
    *,
    factory: Factory,
    settings: Settings,
    link: RoverControl | None,
    field_id: int,
    to: tuple[int, int],
    cpu: CpuPool | None = None,
) -> Sent:
    """Upload a transit: from where the rover stands to cell ``to``, pump off (start it
    as any mission). For a rover parked away from where the next cruise starts."""
    link = require_link(link)
    if link.snapshot().get("recording"):
        raise Conflict("a mission is running: stop it first")

    async def make(start_at: tuple[float, float] | None) -> BuiltMission:
        rover = link.snapshot()

        def route() -> BuiltMission:
            with factory() as s:
                return missions.build_transit(
                    session=s,
                    settings=settings,
                    field_id=field_id,
                    rover=rover,
                    to=to,
                    vehicle=link.vehicle,
                    run=cpu.run if cpu is not None else None,
                    start_at=start_at,
                )

        return await in_thread(route)

    built = await _unstranded(factory, settings, link, field_id, make)
    rover = link.snapshot()
    built = built.starting_at(rover["lat"], rover["lon"])
    return await _send(factory, link, built, plan=None, number=0, field_id=field_id)


async def _send(
    factory: Factory,
    link: RoverControl,
    built: BuiltMission,
    *,
    plan: Any,
    number: int,
    field_id: int,
) -> Sent:
    """Upload the mission's first part, record it and give the control what it needs."""
    report = await link.call(link.upload(built.parts[0]))

    def record() -> tuple[Mission, ActiveMission]:
        with session_scope(factory) as s:
            mission = missions.record_upload(
                session=s,
                plan=plan,
                number=number,
                built=built,
                url=link.url,
                seconds=report.seconds,
                field_id=field_id,
            )
            return mission, missions.active_of(session=s, mission=mission)

    mission, active = await in_thread(record)
    link.load(active)
    return Sent(mission, built, report.verified)


async def _field_of(factory: Factory, plan_id: int) -> int:
    def read() -> int:
        with factory() as s:
            return plans.get(session=s, plan_id=plan_id).field_id

    return await in_thread(read)


async def _mission(factory: Factory, mission_id: int, *states: str) -> Mission:
    def read() -> Mission:
        with factory() as s:
            mission = missions.get(session=s, mission_id=mission_id)
            if states:
                missions.require_state(mission, *states)
            return mission

    return await in_thread(read)


async def start(*, factory: Factory, link: RoverControl | None, mission_id: int) -> Mission:
    """Arm the rover and start the uploaded mission; recorded as it drives."""
    await _mission(factory, mission_id, UPLOADED)
    link = require_link(link)
    await link.call(link.start_mission(mission_id))

    def mark() -> Mission:
        with session_scope(factory) as s:
            return missions.mark_running(session=s, mission_id=mission_id)

    return await in_thread(mark)


async def stop(
    *, factory: Factory, settings: Settings, link: RoverControl | None, mission_id: int
) -> Mission:
    """Stop the mission in whatever phase it is (`app.rover.pilot.MissionPilot.stop`):
    braked in HOLD, pump off, disarmed, closed as stopped with the cruise driven so far.

    Works whatever the control remembers (a restarted server, say): if it was not
    piloting this mission, the rover is stopped all the same and the mission closed
    here from its stored track.
    """
    await _mission(factory, mission_id, UPLOADED, RUNNING)
    link = require_link(link)
    how = await link.call(link.stop_mission(mission_id))

    def close() -> Mission:
        with session_scope(factory) as s:
            mission = missions.get(session=s, mission_id=mission_id)
            if mission.state == UPLOADED:
                missions.end_undriven(
                    session=s,
                    mission_id=mission_id,
                    status="stopped",
                    reason="stopped before it started",
                )
            elif mission.state == RUNNING:
                missions.store_cruise(
                    session=s,
                    settings=settings,
                    mission_id=mission_id,
                    status="stopped",
                    reason="stopped by the operator",
                )
            mission.stop_method = how
            return mission

    return await in_thread(close)
