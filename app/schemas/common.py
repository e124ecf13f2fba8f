from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Generic, TypeVar

from pydantic import AfterValidator, AwareDatetime, BaseModel, ConfigDict, Field


class Strict(BaseModel):
    """Request bodies: an unknown key is an error, not ignored."""

    model_config = ConfigDict(extra="forbid", from_attributes=True)


class Read(BaseModel):
    """Response bodies: built from models or stored JSON; keys they lack are not sent."""

    model_config = ConfigDict(from_attributes=True)


Item = TypeVar("Item")


class Page(Read, Generic[Item]):
    """One page of a list: ``items`` from ``offset`` on, ``total`` in all, ``next`` the
    address of the following page (null on the last)."""

    items: list[Item]
    total: int
    offset: int
    limit: int
    next: str | None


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


class ErrorItem(BaseModel):
    """One invalid value: where (``loc``), what is wrong (``msg``) and pydantic's ``type``."""

    loc: list[str | int]
    msg: str
    type: str


class ErrorBody(BaseModel):
    """The body of every 4xx and 503 response.

    ``type`` is one word a client can branch on: ``bad_request``, ``unauthorized``,
    ``not_found``, ``method_not_allowed``, ``conflict``, ``too_large``, ``invalid_input``,
    ``no_path``, ``bad_cell``, ``search_failed`` or ``rover_unavailable``; ``detail`` says
    what and where in words; ``errors`` lists each invalid value of a rejected request.
    """

    type: str
    detail: str
    errors: list[ErrorItem] | None = None
