"""Exceptions raised by the planner.

Every error names the cell, value or line at fault, so that a caller (the CLI, the web
service) can show the message to a person as it is.
"""

from __future__ import annotations

__all__ = [
    "CellError",
    "CrampedStartError",
    "MapFormatError",
    "NoPathError",
    "ParameterError",
    "PlanCancelled",
    "PlannerError",
    "SearchError",
    "TurnError",
]


class PlannerError(Exception):
    """Base class of every error the planner raises on bad input."""


class MapFormatError(PlannerError):
    """A map file or grid cannot be read: unknown character, ragged rows, not an image."""


class ParameterError(PlannerError, ValueError):
    """A parameter is out of its documented range."""


class CellError(PlannerError):
    """A cell (start, target, reading position) is outside the grid or not traversable."""


class NoPathError(PlannerError):
    """The target cannot be reached from the start."""


class TurnError(NoPathError):
    """The rover cannot turn where the route needs it to; ``cell`` is where."""

    def __init__(self, message: str, cell: tuple[int, int]) -> None:
        super().__init__(message)
        self.cell = cell


class CrampedStartError(NoPathError):
    """The rover faces away from its route where it stands, with no room to turn onto it
    driving forwards: backing out first may make the room (`app.rover.control`)."""


class SearchError(PlannerError):
    """The colony found no path although one exists: not bad input, too little search
    (raise ants or iterations)."""


class PlanCancelled(PlannerError):
    """The progress callback asked the planner to stop."""
