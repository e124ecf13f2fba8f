"""The irrigation day: the cells the balance says will be stressed, watered, and the rest said."""

from dataclasses import replace

import numpy as np
import pytest

from planner import ColonyParams, ParameterError, PlanParams, parse_text
from planner.balance import BalanceParams, SoilWater, start_balance
from planner.day import DayParams, plan_day

# A wet field (drought 0.2) with three dry patches; one crop cell walled in by trees.
FIELD = parse_text(
    """S.cccccccccccccccccc
..cccccccccccccccccc
..cccccccccccccccccc
..ccccccccccccc###cc
..ccccccccccccc#c#cc
..ccccccccccccc###cc
..cccccccccccccccccc
..cccccccccccccccccc"""
)
SOIL = SoilWater(taw_mm=1.0)
QUICK = PlanParams(colony=ColonyParams(ants=20, iterations=10))


def balance():  # type: ignore[no-untyped-def]
    b = start_balance(FIELD, SOIL, BalanceParams(prior=0.2, prior_sd=0.02))
    drought = b.drought.copy()
    drought[0:3, 4:9] = 0.5
    drought[4, 16] = 0.6  # behind the trees
    drought[6:8, 14:18] = 0.45
    return replace(b, drought=np.where(FIELD.traversable, drought, 0.0))


def test_the_day_waters_every_needy_cell_it_can_reach_and_says_which_it_cannot() -> None:
    day = plan_day(FIELD, balance(), SOIL, start=(0, 0), et0_mm=0.05, params=QUICK)
    dry = np.zeros(FIELD.shape, dtype=bool)
    dry[0:3, 4:9] = dry[6:8, 14:18] = True
    walled_in = np.zeros(FIELD.shape, dtype=bool)
    walled_in[4, 16] = True
    assert (day.needy == dry | walled_in).all()
    assert day.out_of_reach[4, 16] and int(day.out_of_reach.sum()) == 1
    assert (day.watered == dry).all() and not day.out_of_time.any()
    # Each is refilled to ``refill_to`` (0.35): 0.15 and 0.10 L on 1 m2 of 1 mm TAW.
    assert np.allclose(day.litres[0:3, 4:9], 0.15) and np.allclose(day.litres[6:8, 14:18], 0.10)
    assert day.total_litres == pytest.approx(15 * 0.15 + 8 * 0.10)
    # Cruise by cruise from where the last ended; the day ends where its last cruise did.
    assert day.cruises[0].start == (0, 0)
    assert all(a.target == b.start for a, b in zip(day.cruises, day.cruises[1:], strict=False))
    assert day.end == day.cruises[-1].target
    assert day.seconds == pytest.approx(sum(c.seconds for c in day.cruises)) and day.seconds > 0


def test_a_short_working_day_leaves_needy_cells_for_later_and_says_so() -> None:
    full = plan_day(FIELD, balance(), SOIL, start=(0, 0), et0_mm=0.05, params=QUICK)
    short = plan_day(
        FIELD, balance(), SOIL, start=(0, 0), et0_mm=0.05, params=QUICK,
        day=DayParams(working_s=full.seconds - 1.0),
    )
    assert len(short.cruises) < len(full.cruises) and short.seconds <= full.seconds - 1.0
    left = short.needy & ~short.watered & ~short.out_of_reach
    assert left.any() and (short.out_of_time == left).all()


def test_a_field_that_needs_nothing_gets_nothing_and_the_uncertain_count_as_dry() -> None:
    wet = start_balance(FIELD, SOIL, BalanceParams(prior=0.2, prior_sd=0.02))
    day = plan_day(FIELD, wet, SOIL, start=(0, 0), et0_mm=0.05, params=QUICK)
    assert not day.needy.any() and not day.cruises and day.total_litres == 0
    assert day.end == (0, 0)
    # The same mean with an sd of 0.25: at need_z = 1 it may be at 0.45, so it is watered.
    unsure = start_balance(FIELD, SOIL, BalanceParams(prior=0.2, prior_sd=0.25))
    assert plan_day(FIELD, unsure, SOIL, start=(0, 0), et0_mm=0.05, params=QUICK).needy.any()
    with pytest.raises(ParameterError, match="max_cruises"):
        DayParams(max_cruises=0)
