"""The limits and defaults a plan request has, the same for the API and the CLI.

The planner checks its own (wider) ranges; these are what the product accepts, sized so a
plan on the largest field stays within a working day on a farm computer.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    #: cruises one plan holds
    rounds: int = 20
    ants: int = 1000
    iterations: int = 1000
    #: largest seed (a 31-bit integer, so every language's client can hold it)
    seed: int = 2**31 - 1
    #: cells either side of the route the rover sprays
    spray_radius: int = 5
    #: a field's rows or columns
    side: int = 1000


LIMITS = Limits()


def random_seed() -> int:
    """The seed of a request that gives none (API and CLI alike): a random one, which the
    plan reports, so that any plan can be made again."""
    return secrets.randbelow(LIMITS.seed + 1)
