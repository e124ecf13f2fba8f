"""The water report of a field over a date range."""

from __future__ import annotations

from datetime import datetime

from pydantic import Field

from app.schemas.common import Read


class CruiseWater(Read):
    """One cruise's water: litres, cells watered, and how many of those were dry."""

    cruise_id: int
    mode: str
    status: str
    ended_at: datetime
    litres: float
    cells_watered: int
    dry_cells_watered: int = Field(description="watered crop cells that are dry (see dry_cells)")


class WaterReport(Read):
    """Litres per cruise, per cell and in all, in ``[since, until]`` (cruise end times).

    ``dry_cells``: crop cells whose best drought estimate now is at least the dry
    threshold (0.2); ``farmer_litres``: what the farmer's schedule without FieldAnt
    would have given over the report's ``farmer_days`` (every crop cell the field's crop
    ET less rain, daily: `app.services.weather.farmer_litres`), which ``water_saved`` is
    against; ``uniform_litres``: a full root zone on every crop cell at every cruise (a
    reference for the most water, not a comparison); ``litres_per_cell``: a grid of
    litres (a cruise recorded before per-cell litres were kept has its litres spread
    evenly over its cells)."""

    field_id: int
    since: datetime | None
    until: datetime | None
    cruises: list[CruiseWater]
    total_litres: float
    uniform_litres: float
    farmer_litres: float
    farmer_days: int
    water_saved: float | None = Field(
        description="1 - total_litres / farmer_litres, negative when more; null when the "
        "farmer would have given nothing (no cruises, or rain covered the crop's use)"
    )
    dry_cells: int
    dry_cells_served: int
    dry_share_served: float
    litres_per_cell: list[list[float]]
