"""Lists in pages: a window (offset, limit) over an ordered query, and the total."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

Row = TypeVar("Row")


@dataclass(frozen=True)
class Window:
    offset: int = 0
    limit: int = 100


def page(session: Session, stmt: Select[Row], window: Window) -> tuple[Sequence[Row], int]:
    """The rows of ``stmt`` in ``window`` and how many there are in all.

    ``stmt`` must be ordered by a unique key, so that pages neither repeat nor skip rows
    while nothing is added."""
    total = session.scalar(select(func.count()).select_from(stmt.order_by(None).subquery()))
    rows = session.scalars(stmt.offset(window.offset).limit(window.limit)).all()
    return rows, int(total or 0)
