from __future__ import annotations

import re
from datetime import UTC, date, datetime
from typing import Annotated, Generic, TypeVar

from pydantic import AfterValidator, AwareDatetime, BaseModel, BeforeValidator, ConfigDict, Field
from pydantic import Strict as StrictMarker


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


_ISO_DATE = re.compile(r"\d{4}-\d{2}-\d{2}")


def _iso_text(value: object) -> object:
    # Pydantic also reads numbers (and numeric text) as Unix times: "until=0.5" would be
    # 1970. The schema says ISO 8601, so only that is accepted.
    if isinstance(value, datetime):
        return value
    if not (isinstance(value, str) and _ISO_DATE.match(value)):
        raise ValueError("expected an ISO 8601 time with its zone, like 2026-06-01T08:00:00Z")
    return value


def _iso_day(value: object) -> object:
    # As for times: pydantic would read 0 as 1970-01-01.
    if isinstance(value, date):
        return value
    if not (isinstance(value, str) and re.fullmatch(r"\d{4}-\d{2}-\d{2}", value)):
        raise ValueError("expected an ISO 8601 day, like 2026-06-01")
    return value


#: A calendar day (ISO 8601, ``2026-06-01``).
Day = Annotated[date, BeforeValidator(_iso_day)]

#: A point in time with its zone (ISO 8601), stored in UTC.
Instant = Annotated[AwareDatetime, BeforeValidator(_iso_text), AfterValidator(_in_utc)]

#: A JSON number in a request is a number: not ``true`` (lax pydantic reads it as 1) and
#: not ``"2"`` (the schema says number). CSV text goes through ``model_validate_strings``.
Number = StrictMarker()

CellIndex = Annotated[int, Number, Field(ge=0, le=100_000)]
Cell = tuple[CellIndex, CellIndex]
Latitude = Annotated[float, Number, Field(gt=-90, lt=90, description="degrees, WGS84")]
Longitude = Annotated[float, Number, Field(ge=-180, le=180, description="degrees, WGS84")]


# Fixed-length rows of response tables. Lists rather than tuples: the JSON Schema of a
# tuple (``prefixItems``) inside an array trips Schemathesis' schema loader, and clients
# read both alike.
#: ``[row, col]``
CellRow = Annotated[list[int], Field(min_length=2, max_length=2)]
#: ``[row, col]`` in a request's list of cells
CellItem = Annotated[list[CellIndex], Field(min_length=2, max_length=2)]
#: ``[lat, lon]``
LatLon = Annotated[list[float], Field(min_length=2, max_length=2)]
#: ``[Unix time s, lat, lon, pump flow]``
TrackPoint = Annotated[list[float], Field(min_length=4, max_length=4)]
#: ``[row, col, litres]``
CellLitres = Annotated[list[float], Field(min_length=3, max_length=3)]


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
