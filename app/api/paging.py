"""Page parameters and the page a list endpoint answers with (`app.schemas.common.Page`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any
from urllib.parse import urlencode

from fastapi import Depends, Query, Request

from app.services.paging import Window

MAX_LIMIT = 1000


async def window(
    offset: Annotated[int, Query(ge=0, le=2**31 - 1, description="items to skip")] = 0,
    limit: Annotated[int, Query(ge=1, le=MAX_LIMIT, description="items in the page")] = 100,
) -> Window:
    return Window(offset=offset, limit=limit)


WindowDep = Annotated[Window, Depends(window)]


def page_body(request: Request, items: Sequence[Any], total: int, win: Window) -> dict[str, Any]:
    """``items`` with the total and the address of the next page (same filters)."""
    following = None
    if win.offset + len(items) < total:
        query = request.query_params.multi_items()
        kept = [(k, v) for k, v in query if k not in ("offset", "limit")]
        params = [*kept, ("offset", str(win.offset + win.limit)), ("limit", str(win.limit))]
        following = f"{request.url.path}?{urlencode(params)}"
    return {
        "items": list(items),
        "total": total,
        "offset": win.offset,
        "limit": win.limit,
        "next": following,
    }
