"""``/api/token``: whether a token opens the write endpoints, without writing anything
(the dashboard checks the operator's token when it is saved)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.contract import errors
from app.deps import SettingsDep, WriteAccess
from app.schemas.common import Read

router = APIRouter(prefix="/token", tags=["token"])


class TokenCheck(Read):
    valid: bool
    required: bool


@router.get("", dependencies=[WriteAccess], responses=errors(401))
def check_token(settings: SettingsDep) -> TokenCheck:
    """200 when the request's ``Authorization: Bearer`` token may write; 401 when not."""
    return TokenCheck(valid=True, required=settings.auth)
