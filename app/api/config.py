"""``/api/config``: what the dashboard needs to know of the server's settings."""

from __future__ import annotations

from fastapi import APIRouter

from app.deps import SettingsDep
from app.schemas.common import Read

router = APIRouter(prefix="/config", tags=["config"])


class DashboardConfig(Read):
    tile_url: str
    tile_attribution: str


@router.get("")
def dashboard_config(settings: SettingsDep) -> DashboardConfig:
    """The basemap's tile URL template and attribution (empty: no basemap tiles)."""
    return DashboardConfig(tile_url=settings.tile_url, tile_attribution=settings.tile_attribution)
