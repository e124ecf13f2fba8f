from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated

from pydantic import AfterValidator, AwareDatetime, BaseModel, ConfigDict, Field


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", from_attributes=True)


def _in_utc(value: datetime) -> datetime:
    try:
        return value.astimezone(UTC)
    except OverflowError:
        raise ValueError("the time is out of range once converted to UTC") from None


#: A point in time with its zone (ISO 8601), stored in UTC.
Instant = Annotated[AwareDatetime, AfterValidator(_in_utc)]

CellIndex = Annotated[int, Field(ge=0, le=100_000)]
Cell = tuple[CellIndex, CellIndex]
Latitude = Annotated[float, Field(gt=-90, lt=90, description="degrees, WGS84")]
Longitude = Annotated[float, Field(ge=-180, le=180, description="degrees, WGS84")]

# Hainan University's teaching farm, where the paper's robot was tested.
DEFAULT_LAT = 20.0586
DEFAULT_LON = 110.3238
