"""Campaigns: plan a round, upload it, start it, wait for its cruise, and again.

The runner is a task in the server's event loop (`CampaignRunner`); every step goes
through the same services as the HTTP routes (`app.services.plans`, `driving`). A
campaign never outlives its server silently: at start-up one left running is marked
interrupted, naming the cruise and step it was at (its mission, if the rover was
driving, is taken up by the rover link as any mission is).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any

from anyio.to_thread import run_sync as in_thread
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db import get_or_404, session_scope, utcnow
from app.errors import AppError, Conflict, RoverUnavailable
from app.jobs import JobBackend
from app.models import Campaign, Field, Job, Mission, Plan
from app.models.campaign import CANCELLED, COMPLETE, FAILED, FINAL, INTERRUPTED, RUNNING, STOPPED
from app.models.job import DONE
from app.models.job import FINAL as JOB_FINAL
from app.models.mission import COMPLETE as MISSION_COMPLETE
from app.models.mission import ENDED
from app.models.mission import RUNNING as MISSION_RUNNING
from app.models.mission import STOPPED as MISSION_STOPPED
from app.models.mission import UPLOADED as MISSION_UPLOADED
from app.rover.control import RoverControl
from app.rover.geo import distance_m
from app.schemas.campaign import CampaignCreate
from app.schemas.plan import PlanCreate
from app.services import balance, driving, fields, history, jobs, plans
from app.work import CpuPool
from planner import Cell, PlannerError, PlanParams, choose_target

log = logging.getLogger("fieldant.campaigns")
Factory = sessionmaker[Session]
POLL_S = 0.25
# Metres from a cruise's start beyond which the campaign drives the rover there first (a
# transit, pump off): a cruise sets off from its start cell, where the rover stands.
AWAY_M = 2.0


def create(
    *, session: Session, field: Field, data: CampaignCreate, settings: Settings, link: Any
) -> Campaign:
    """Check what can be checked before the first cruise (cells, reachability, a rover)."""
    if data.chosen_ends:
        plans.check_work(grid=fields.grid_of(field), data=data.plan, settings=settings)
    else:
        plans.check(
            field=field, data=PlanCreate.model_validate(data.plan.model_dump()), settings=settings
        )
    driving.require_link(link)
    request = data.plan.model_dump(mode="json")
    if data.day is not None:
        request |= {"dose_from": "balance", "day": data.day.model_dump(mode="json")}
    campaign = Campaign(
        field_id=field.id,
        cruises=data.cruises,
        request=request,
        plan_ids=[],
        mission_ids=[],
    )
    session.add(campaign)
    session.flush()
    return campaign


def get(*, session: Session, campaign_id: int) -> Campaign:
    return get_or_404(session, Campaign, campaign_id, "campaign")


def cancel(*, session: Session, campaign_id: int) -> Campaign:
    """Stop before the next step (a cruise being driven is finished first)."""
    campaign = get(session=session, campaign_id=campaign_id)
    if campaign.state in FINAL:
        raise Conflict(f"campaign {campaign_id} has ended ({campaign.state})")
    campaign.cancel_requested = True
    return campaign


def interrupt_orphans(*, session: Session) -> int:
    """At start-up: campaigns left running by a stopped server are interrupted."""
    orphans = session.scalars(select(Campaign).where(Campaign.state == RUNNING)).all()
    for c in orphans:
        c.state, c.updated_at = INTERRUPTED, utcnow()
        c.error = (
            f"the server stopped during cruise {c.done + 1} of {c.cruises} "
            f"({c.step or 'between cruises'}); start a new campaign to carry on"
        )
    return len(orphans)


class _Stop(Exception):
    pass


class _DayDone(Exception):
    """The irrigation day has nothing more to do today: the campaign ends complete."""


class _Stopped(Exception):
    """The campaign's mission was stopped: the campaign ends stopped, saying so."""


class CampaignRunner:
    """Runs each campaign as a task in the server's loop; see the module docstring."""

    def __init__(
        self,
        factory: Factory,
        settings: Settings,
        link: RoverControl | None,
        jobs: JobBackend,
        cpu: CpuPool,
    ) -> None:
        self.factory, self.settings, self.link, self.jobs, self.cpu = (
            factory,
            settings,
            link,
            jobs,
            cpu,
        )
        self._tasks: dict[int, asyncio.Task[None]] = {}
        self._stopping: dict[int, str] = {}  # campaigns being stopped, and why (`stop_campaign`)
        self._loop: asyncio.AbstractEventLoop | None = None

    def start(self) -> None:
        """In the lifespan: remember the server's loop, interrupt orphans."""
        self._loop = asyncio.get_running_loop()
        with session_scope(self.factory) as s:
            if interrupt_orphans(session=s):
                log.warning("campaigns left running by a stopped server marked interrupted")

    def launch(self, campaign_id: int) -> None:
        """Run a stored campaign (from any thread: routes run in the thread pool)."""
        assert self._loop is not None, "start() the runner first"
        self._loop.call_soon_threadsafe(self._spawn, campaign_id)

    def _spawn(self, campaign_id: int) -> None:
        assert self._loop is not None
        self._tasks[campaign_id] = self._loop.create_task(
            self._run(campaign_id), name=f"fieldant-campaign-{campaign_id}"
        )

    async def stop(self) -> None:
        tasks = list(self._tasks.values())  # each task removes itself as it ends
        for task in tasks:
            task.cancel()
        for task in tasks:
            try:
                await task
            except (asyncio.CancelledError, Exception):
                pass
        self._tasks.clear()

    async def _update(self, campaign_id: int, **values: Any) -> Campaign:
        def write() -> Campaign:
            with session_scope(self.factory) as s:
                c = get(session=s, campaign_id=campaign_id)
                for k, v in values.items():
                    setattr(c, k, v)
                c.updated_at = utcnow()
                s.flush()
                s.expunge(c)
                return c

        return await in_thread(write)

    async def _run(self, campaign_id: int) -> None:
        c = await self._update(campaign_id)
        try:
            for k in range(c.done, c.cruises):
                c = await self._update(campaign_id)
                if c.cancel_requested:
                    raise _Stop
                await self._cruise(c, k)
            outcome = f"all {c.cruises} cruises driven"
            await self._update(campaign_id, state=COMPLETE, step=None, outcome=outcome)
        except _DayDone as done:
            await self._update(campaign_id, state=COMPLETE, step=None, outcome=str(done))
        except _Stop:
            await self._update(campaign_id, state=CANCELLED, step=None)
        except _Stopped as stopped:
            await self._update(campaign_id, state=STOPPED, error=str(stopped))
        except asyncio.CancelledError:
            if campaign_id in self._stopping:  # `stop_campaign` says how it ended
                raise
            await self._update(
                campaign_id, state=INTERRUPTED, error="the server stopped during the campaign"
            )
            raise
        except (AppError, PlannerError) as exc:
            c = await self._update(campaign_id)
            await self._update(
                campaign_id,
                state=FAILED,
                error=f"cruise {c.done + 1} of {c.cruises}, {c.step}: {exc}",
            )
        except Exception as exc:  # a bug: say so, keep serving
            log.exception("campaign %s failed", campaign_id)
            await self._update(
                campaign_id, state=FAILED, error=f"internal error: {type(exc).__name__}: {exc}"
            )
        finally:
            self._tasks.pop(campaign_id, None)

    async def _cruise(self, c: Campaign, k: int) -> None:
        request = dict(c.request)
        day = request.pop("day", None)
        await self._update(c.id, step="planning")
        if day is not None:
            request["start"], request["target"] = await in_thread(self._day_ends, c, k, day)
        elif request.get("start") is None:
            request["start"], request["target"] = await in_thread(self._chosen_ends, c.field_id)
        elif k % 2:  # every other cruise comes back
            request["start"], request["target"] = request["target"], request["start"]

        def queue() -> tuple[int, int]:
            with session_scope(self.factory) as s:
                field = s.get(Field, c.field_id)
                if field is None:
                    raise Conflict(f"field {c.field_id} was deleted")
                plan, job = plans.create(
                    session=s, field=field, data=PlanCreate(**request), settings=self.settings
                )
                s.flush()
                return plan.id, job.id

        plan_id, job_id = await in_thread(queue)
        await self._update(c.id, plan_ids=[*c.plan_ids, plan_id])
        self.jobs.notify()
        job = await self._until(lambda s: _final_job(s, job_id))
        if job.state != DONE:
            raise Conflict(f"plan {plan_id} ended {job.state}: {job.error or 'no reason given'}")
        if await in_thread(self._away_from, c.field_id, tuple(request["start"])):
            await self._update(c.id, step="driving to the start")
            await self._drive(c, k, await self._transit(c.field_id, tuple(request["start"])))
        await self._update(c.id, step="uploading")
        sent = await driving.upload(
            factory=self.factory,
            settings=self.settings,
            link=self.link,
            plan_id=plan_id,
            number=1,
            cpu=self.cpu,
        )
        c = await self._update(c.id, step="starting")
        await self._drive(c, k, sent.mission)
        await self._update(c.id, done=k + 1, step=None)

    async def _drive(self, c: Campaign, k: int, mission: Mission) -> None:
        """Start ``mission`` (listed with the campaign's) and wait for its end: complete,
        or the campaign ends stopped (a Stop) or failed, saying why."""
        c = await self._update(c.id, mission_ids=[*c.mission_ids, mission.id])
        await driving.start(factory=self.factory, link=self.link, mission_id=mission.id)
        step = "driving" if mission.plan_id is not None else "driving to the start"
        await self._update(c.id, step=step)
        ended = await self._until(lambda s: _ended_mission(s, mission.id))
        if ended.state == MISSION_STOPPED:
            c = await self._update(c.id)
            raise _Stopped(
                f"cruise {k + 1} of {c.cruises}: mission {mission.id} was stopped "
                f"({ended.reason or 'no reason given'})"
            )
        if ended.state != MISSION_COMPLETE:
            raise RoverUnavailable(
                f"mission {mission.id} ended {ended.state}: {ended.reason or 'no reason given'}"
            )

    def _away_from(self, field_id: int, cell: tuple[int, int]) -> bool:
        """Whether the rover stands farther than `AWAY_M` from ``cell``'s centre."""
        rover = self.link.snapshot() if self.link is not None else {}
        if rover.get("lat") is None or rover.get("lon") is None:
            return False  # the upload says what is wrong
        with self.factory() as s:
            georef = fields.georef_of(fields.get(session=s, field_id=field_id))
        lat, lon = georef.cell_to_latlon([cell[0]], [cell[1]])
        return distance_m((rover["lat"], rover["lon"]), (float(lat[0]), float(lon[0]))) > AWAY_M

    async def _transit(self, field_id: int, to: tuple[int, int]) -> Mission:
        """The rover's drivable way to the cruise's start (`driving.transit`), uploaded."""
        sent = await driving.transit(
            factory=self.factory,
            settings=self.settings,
            link=self.link,
            field_id=field_id,
            to=(int(to[0]), int(to[1])),
            cpu=self.cpu,
        )
        return sent.mission

    async def stop_campaign(self, campaign_id: int) -> Campaign:
        """Stop the campaign now, whatever its step: its task cancelled, its planning job
        cancelled, its mission stopped as any Stop stops one (absolute); it ends
        "stopped", saying at which cruise and step."""

        def read() -> Campaign:
            with self.factory() as s:
                c = get(session=s, campaign_id=campaign_id)
                s.expunge(c)
                return c

        c = await in_thread(read)
        if c.state in FINAL:
            raise Conflict(f"campaign {campaign_id} has ended ({c.state})")
        reason = (
            f"stopped by the operator during cruise {c.done + 1} of {c.cruises} "
            f"({c.step or 'between cruises'})"
        )
        self._stopping[campaign_id] = reason
        try:
            task = self._tasks.get(campaign_id)
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
            c = await in_thread(read)
            if c.mission_ids:
                await self._stop_mission(c.mission_ids[-1])
            if c.plan_ids:
                await in_thread(self._cancel_job, c.plan_ids[-1])
            return await self._update(campaign_id, state=STOPPED, step=None, error=reason)
        finally:
            self._stopping.pop(campaign_id, None)

    async def _stop_mission(self, mission_id: int) -> None:
        def state() -> str:
            with self.factory() as s:
                return str(s.get(Mission, mission_id).state)  # type: ignore[union-attr]

        if await in_thread(state) in (MISSION_UPLOADED, MISSION_RUNNING):
            await driving.stop(
                factory=self.factory, settings=self.settings, link=self.link, mission_id=mission_id
            )

    def _cancel_job(self, plan_id: int) -> None:
        with session_scope(self.factory) as s:
            job = s.scalars(select(Job).where(Job.plan_id == plan_id)).first()
            if job is not None and job.state not in JOB_FINAL:
                jobs.cancel(session=s, job_id=job.id)

    def _chosen_ends(self, field_id: int) -> tuple[Cell, Cell]:
        """Start where the rover stands; target inside the crop the field needs most."""
        start = self._rover_cell(field_id)
        with self.factory() as s:
            field = fields.get(session=s, field_id=field_id)
            grid = fields.grid_of(field)
            state = history.field_state(session=s, field=field, grid=grid, params=PlanParams())
            target, why = choose_target(grid, state, start)
        log.info("campaign cruise from the rover's cell %s to %s (%s crop)", start, target, why)
        return start, target

    def _day_ends(self, c: Campaign, k: int, day: dict[str, Any]) -> tuple[Cell, Cell]:
        """The irrigation day's next cruise: from the rover's cell into the neediest crop
        the balance names now (it counts the cruises already driven), or `_DayDone`."""
        minutes = (utcnow() - c.created_at).total_seconds() / 60
        if minutes >= float(day["working_minutes"]):
            raise _DayDone(
                f"the working time ran out ({day['working_minutes']:g} min) after {k} cruises"
            )
        start = self._rover_cell(c.field_id)
        with self.factory() as s:
            field = fields.get(session=s, field_id=c.field_id)
            # Each needy cell gets one cruise a day, as the preview plans it: a cell an
            # earlier cruise was planned to water (or ended on) is done for the day, and
            # a dose that fell short is the next day's, not a cruise back to it.
            done: set[tuple[int, int]] = set()
            for plan in s.scalars(select(Plan).where(Plan.id.in_(c.plan_ids))):
                for r in plan.result or []:
                    done |= {(w["row"], w["col"]) for w in r.get("watered", [])}
                done.add((plan.target_row, plan.target_col))
            target = balance.next_day_end(session=s, field=field, start=start, done=done)
        if target is None:
            raise _DayDone(f"no crop the rover can reach needs water: {k} cruises today")
        log.info("irrigation day %s: cruise %s from %s to %s", c.id, k + 1, start, target)
        return start, target

    def _rover_cell(self, field_id: int) -> Cell:
        rover = self.link.snapshot() if self.link is not None else {}
        if rover.get("lat") is None or rover.get("lon") is None:
            raise RoverUnavailable("the rover reports no position: the cruise cannot start there")
        with self.factory() as s:
            field = fields.get(session=s, field_id=field_id)
            grid, georef = fields.grid_of(field), fields.georef_of(field)
            return fields.rover_cell(grid, georef, rover["lat"], rover["lon"])

    async def _until(self, probe: Any) -> Any:
        while True:

            def read() -> Any:
                with self.factory() as s:
                    found = probe(s)
                    if found is not None:
                        s.expunge(found)
                    return found

            found = await in_thread(read)
            if found is not None:
                return found
            await asyncio.sleep(POLL_S)


def _final_job(s: Session, job_id: int) -> Job | None:
    job = s.get(Job, job_id)
    return job if job is not None and job.state in JOB_FINAL else None


def _ended_mission(s: Session, mission_id: int) -> Mission | None:
    mission = s.get(Mission, mission_id)
    return mission if mission is not None and mission.state in ENDED else None
