"""The ``/api`` router: one module per resource."""

from fastapi import APIRouter

from app.api import (
    balance,
    campaigns,
    config,
    cruises,
    fields,
    jobs,
    missions,
    plans,
    readings,
    rover,
    schedules,
    seasons,
    token,
    water,
)

api_router = APIRouter(prefix="/api")
for module in (
    fields,
    readings,
    plans,
    jobs,
    cruises,
    missions,
    rover,
    water,
    balance,
    campaigns,
    schedules,
    seasons,
    token,
    config,
):
    api_router.include_router(module.router)
