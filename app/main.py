"""The FastAPI application: ``create_app()`` wires settings, database, jobs and routes."""

from __future__ import annotations

import gc
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from sqlalchemy.orm import Session, sessionmaker

from app.api import api_router
from app.api.contract import openapi_with_errors
from app.config import Settings, get_settings
from app.db import make_engine, session_factory, session_scope
from app.handlers import BodyLimit, install_fallback, install_handlers
from app.jobs.runner import LocalWorkerPool
from app.migrate import upgrade_to_head
from app.rover.control import ControlHooks, RoverControl
from app.rover.link import PumpWiring
from app.rover.pilot import PilotLimits
from app.rover.state import Sample
from app.services import missions
from app.services.campaigns import CampaignRunner
from app.services.schedules import Scheduler
from app.timing import ServerTiming
from app.work import CpuPool

log = logging.getLogger("fieldant")
STATIC_DIR = Path(__file__).resolve().parents[1] / "static"


def _demo_field(settings: Settings, factory: object) -> None:
    from app.schemas.field import FieldBase
    from app.services import fields
    from planner.maps import bundled_map

    with session_scope(factory) as s:  # type: ignore[arg-type]
        if fields.count(session=s) == 0:
            demo = bundled_map("farm")
            fields.create_from_upload(
                session=s,
                meta=FieldBase(name="Demo farm", cell_size=1.0),
                filename="farm.txt",
                content=demo.to_text().encode(),
            )
            log.info("created the demo field")


def _rover_control(settings: Settings, factory: sessionmaker[Session]) -> RoverControl:
    """The rover control with hooks that store its progress, track and cruise, and the
    mission to take up."""

    def save_samples(mission_id: int, samples: list[Sample]) -> None:
        with session_scope(factory) as s:
            missions.save_samples(session=s, mission_id=mission_id, samples=samples)

    def save_progress(mission_id: int, progress: dict[str, Any]) -> None:
        with session_scope(factory) as s:
            missions.save_progress(session=s, mission_id=mission_id, progress=progress)

    def finish(mission_id: int, status: str, reason: str | None, driven: bool) -> None:
        with session_scope(factory) as s:
            if not driven:
                missions.end_undriven(
                    session=s, mission_id=mission_id, status=status, reason=reason
                )
                return
            cruise = missions.store_cruise(
                session=s, settings=settings, mission_id=mission_id, status=status, reason=reason
            )
            log.info(
                "recorded cruise %s of mission %s (%s)", cruise and cruise.id, mission_id, status
            )

    def after_end(mission_id: int, moved_m: float, held: bool) -> None:
        with session_scope(factory) as s:
            missions.record_after_end(session=s, mission_id=mission_id, moved_m=moved_m, held=held)

    with factory() as s:
        live = missions.latest_live(session=s)
        resume = missions.active_of(session=s, mission=live) if live is not None else None
    assert settings.rover_url is not None
    return RoverControl(
        settings.rover_url,
        ControlHooks(
            save_samples=save_samples,
            save_progress=save_progress,
            finish=finish,
            after_end=after_end,
        ),
        limits=PilotLimits(
            lost_timeout_s=settings.rover_lost_timeout_s,
            off_route_m=settings.rover_off_route_m,
            keep_out_m=settings.rover_keep_out_m,
            rejoin_clearance_m=settings.rover_rejoin_clearance_m,
            stall_timeout_s=settings.rover_stall_timeout_s,
            brake_timeout_s=settings.rover_brake_timeout_s,
        ),
        connect_timeout_s=settings.rover_timeout_s,
        arm_wait_s=settings.rover_arm_wait_s,
        edge_m=settings.rover_edge_m,
        watch_s=settings.rover_watch_s,
        watch_limit_m=settings.rover_watch_limit_m,
        pump=PumpWiring(
            servo=settings.pump_servo,
            pwm_off=settings.pump_pwm_off,
            pwm_full=settings.pump_pwm_full,
            actuator_index=settings.pump_actuator_index,
            off_value=settings.pump_off_value,
        ),
        resume=resume,
    )


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app; nothing happens until its lifespan starts (no work at import time)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if settings.auth and not (settings.api_token or "").strip():
            # Writes would be refused, and a missing token must never mean an open door.
            raise RuntimeError("auth is on but no API token is set (see app.serve.ensure_token)")
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        upgrade_to_head(settings.sqlalchemy_url)
        engine = make_engine(settings.sqlalchemy_url)
        factory = session_factory(engine)
        if settings.demo_field:
            _demo_field(settings, factory)
        pool = LocalWorkerPool(
            settings.sqlalchemy_url,
            factory,
            settings.workers,
            settings.progress_interval_s,
            timeout_s=settings.job_timeout_s,
            memory_mb=settings.job_memory_mb,
        )
        pool.start()
        cpu = CpuPool(settings.cpu_workers)
        rover = None
        if settings.rover_url:
            rover = _rover_control(settings, factory)
            rover.start()
        campaigns = CampaignRunner(factory, settings, rover, pool, cpu)
        campaigns.start()
        scheduler = Scheduler(factory, settings, campaigns, rover)
        scheduler.start()
        app.state.campaigns = campaigns
        app.state.rover = rover
        app.state.settings = settings
        app.state.engine = engine
        app.state.session_factory = factory
        app.state.jobs = pool
        app.state.cpu = cpu
        # What exists now (modules, the app, pools, the link) lives as long as the server:
        # kept out of the collector's sight, a full collection stalls every request in
        # flight for less (measured under the load test: up to 64 ms a collection).
        gc.collect()
        gc.freeze()
        try:
            yield
        finally:
            await scheduler.stop()
            await campaigns.stop()
            if rover is not None:
                rover.stop()
            cpu.stop()
            pool.stop()
            engine.dispose()

    # Swagger UI and ReDoc from the package's own copies: a farm office may be offline.
    app = FastAPIOffline(
        title="FieldAnt",
        summary="Precision-irrigation planning for small farm rovers",
        version="0.1.0",
        lifespan=lifespan,
        # Operation ids are the route functions' names (unique): a generated client
        # calls `list_fields`, not `list_fields_api_fields_get`.
        generate_unique_id_function=lambda route: route.name,
    )
    install_handlers(app)
    form_room = 64 * 1024  # multipart headers and form fields around the file
    app.add_middleware(BodyLimit, limit_bytes=int(settings.max_upload_mb * 2**20) + form_room)
    app.add_middleware(ServerTiming)  # outermost: the whole of the server's time
    app.include_router(api_router)
    install_fallback(app)
    app.openapi = lambda: openapi_with_errors(app)  # type: ignore[method-assign]
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="dashboard")
    return app
