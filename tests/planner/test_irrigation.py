"""Water per cell, tank refills, pump flow and stops on a hand-made strip of field."""

import numpy as np
import pytest

from planner import FieldGrid, IrrigationParams, ParameterError, parse_text
from planner.irrigation import DETOUR, REFILL, RETURN, SPRAY, irrigation_plan

STRIP = parse_text("~.ccc\n~....", cell_size=2.0)
PATH = np.array([[1, 1], [1, 2], [1, 3], [1, 4]])
DROUGHT = np.zeros(STRIP.shape)
DROUGHT[0, 2:] = [0.1, 0.5, 1.0]  # 0.1 is below the dry threshold


def test_volumes_follow_drought_and_the_pump_delivers_them() -> None:
    params = IrrigationParams(tank_litres=100.0, pump_l_per_s=1.5, speed=1.0)
    p = irrigation_plan(STRIP, PATH, DROUGHT, params)
    # Cells of 4 m2 at 1 L/m2: (0,3) gets 4 * 0.5, (0,4) gets 4 * 1.0, (0,2) nothing (too wet).
    assert p.litres.tolist() == [0.0, 2.0, 4.0, 0.0]
    assert p.cells.tolist() == PATH.tolist() and (p.action == SPRAY).all()
    assert p.metres.tolist() == [0.0, 2.0, 4.0, 6.0]
    # Crossing 2 m at 1 m/s takes 2 s: full flow gives 3 L. 2 L: two thirds of the flow;
    # 4 L: full flow and a stop of (4 - 3) / 1.5 s on the cell; dry steps: pump off.
    assert p.flow.tolist() == pytest.approx([0.0, 2 / 3, 1.0, 0.0])
    assert p.dwell.tolist() == pytest.approx([0.0, 0.0, 2 / 3, 0.0])
    assert p.seconds == pytest.approx(6.0 + 2 / 3)
    assert p.uniform_litres == 12.0 and p.total_litres == 6.0
    assert p.water_saved == pytest.approx(0.5)
    assert p.refills == 0 and p.shortfall_litres == 0.0


def test_a_small_pump_makes_the_rover_stop_to_spray() -> None:
    slow = irrigation_plan(
        STRIP, PATH, DROUGHT, IrrigationParams(tank_litres=100, pump_l_per_s=0.1)
    )
    # 0.2 L while crossing; the rest standing: (2 - 0.2) / 0.1 and (4 - 0.2) / 0.1 s.
    assert slow.flow[1:3].tolist() == [1.0, 1.0]
    assert slow.dwell.tolist() == pytest.approx([0.0, 18.0, 38.0, 0.0])


def test_refill_detour_when_the_tank_runs_short() -> None:
    # (The strip is too narrow to turn round in: the room check is off for these tests.)
    p = irrigation_plan(
        STRIP, PATH, DROUGHT, IrrigationParams(tank_litres=3.0, pump_l_per_s=0.5, turn_room=0)
    )
    # Step (1,2) uses 2 of 3 L; (1,3) needs 4: spray the last 1 L, drive to (1,1) beside
    # the water, refill, come back and spray the remaining 3 L.
    assert p.cells.tolist() == [[1, 1], [1, 2], [1, 3], [1, 2], [1, 1], [1, 2], [1, 3], [1, 4]]
    assert p.action.tolist() == [SPRAY, SPRAY, SPRAY, DETOUR, REFILL, RETURN, SPRAY, SPRAY]
    assert p.litres.tolist() == [0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 3.0, 0.0]
    assert p.metres.tolist() == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0]
    assert p.refills == 1 and p.total_litres == 6.0
    assert p.dwell[4] == IrrigationParams().refill_seconds  # the refill stop, pump off
    assert p.flow[3:6].tolist() == [0.0, 0.0, 0.0]


def test_a_cell_needing_more_than_a_tank_refills_several_times() -> None:
    p = irrigation_plan(STRIP, PATH, DROUGHT, IrrigationParams(tank_litres=1.5, turn_room=0))
    assert p.total_litres == pytest.approx(6.0) and p.shortfall_litres == 0.0
    assert p.refills == 3  # 6 L from a 1.5 L tank: the first fill and three refills
    assert (p.litres <= 1.5 + 1e-12).all()
    assert all(tuple(p.cells[k]) in {(1, 1), (0, 1)} for k in np.flatnonzero(p.action == REFILL))
    steps = np.abs(np.diff(p.cells, axis=0)).max(axis=1)
    assert set(steps.tolist()) <= {0, 1}


def test_no_water_means_a_shortfall_not_a_detour() -> None:
    dry = FieldGrid(np.where(STRIP.terrain == 3, 4, STRIP.terrain).astype(np.uint8), 2.0)
    p = irrigation_plan(dry, PATH, DROUGHT, IrrigationParams(tank_litres=3.0, turn_room=0))
    assert p.refills == 0 and p.total_litres == 3.0 and p.shortfall_litres == 3.0


def test_irrigation_parameters_are_validated() -> None:
    with pytest.raises(ParameterError, match="dry_threshold must be in"):
        IrrigationParams(dry_threshold=1.5)
    with pytest.raises(ParameterError, match="pump_l_per_s must be in"):
        IrrigationParams(pump_l_per_s=0.0)


def test_refill_points_need_room_to_turn_round() -> None:
    # Beside the water of the strip a rover cannot turn in a 2.25 m circle: no detour,
    # the missing water is reported instead.
    p = irrigation_plan(STRIP, PATH, DROUGHT, IrrigationParams(tank_litres=3.0))
    assert p.refills == 0 and p.shortfall_litres == 3.0
