"""Keeping the rover on the part it drives: from each position, what to do about it.

`RouteKeeper` decides, the pilot acts (`app.rover.pilot`): nothing here talks to the
vehicle, so the rules can be read, and tested, on their own. The geometry is in
`app.rover.guard`; what PX4 was measured to do, and why each rule exists, in
docs/rover.md. From a position while a part runs (PX4 active in MISSION mode):

* off the part by more than ``off_route_m``, or deeper into water or obstacles than
  ``keep_out_m``, or past the headland beyond the field's edge: `Resend` the rest of the
  part from where the rover stands (the fourth time in a part: `GiveUp`);
* a waypoint passed wide of PX4's acceptance radius (PX4 would circle it, or chase its
  leg's extension for good): `MoveOn` past it, or, where the model of PX4's way from
  there onto the next leg comes near no-go ground, `Resend` from the next waypoint (a
  rejoin, not counted as a recovery); a part's last waypoint passed wide: `PartDone`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from app.rover.geo import distance_m
from app.rover.guard import KeepOut, clearance_onto_next_leg, distance_to_route, past_waypoint
from app.rover.protocol import DO_SET_ACTUATOR, NAV_WAYPOINT, MissionItemSpec
from planner.vehicle import Vehicle

# Metres beyond a waypoint, along the leg into it, at which it is taken as passed.
PASSED_M = 0.3
# Metres from a stop within which a rover beyond it is taken to have reached it.
STOP_PASSED_M = 1.5
# Metres deeper than where it was held that a recovery may take the rover on its way out.
ESCAPE_SLACK_M = 0.2
# Past the field's edge, as much as a turn back takes: held there facing out, a forward-only
# rover with 1.5 m turns goes that much further before it heads back in.
EDGE_ESCAPE_M = 1.5
# Metres beyond the routes' headland (FIELDANT_ROVER_EDGE_M) at which the guard holds: PX4
# strays up to 0.9 m from the curves routes keep 0.75 m inside that line (a SITL campaign
# turning out of a corner was held at 1.5 m four times).
EDGE_SLACK_M = 1.0
# Turns back onto a leg after a waypoint passed wide, per part; each moves the rover on
# by at least one waypoint, and a turn's own corners can be missed.
MAX_REJOINS = 3
# Recoveries a part may have; the next one ends the mission.
MAX_RECOVERIES = 3


@dataclass(frozen=True)
class Resend:
    """Hold the rover and send the part from item ``seq`` on, from where it stands
    (``rejoin``: onto the leg after a waypoint passed wide, before it strays)."""

    seq: int
    why: str
    rejoin: bool = False


@dataclass(frozen=True)
class MoveOn:
    """Tell PX4 to go on to item ``seq`` (one MISSION_SET_CURRENT)."""

    seq: int


@dataclass(frozen=True)
class PartDone:
    """The part's last waypoint passed wide: end the part here, pump as its closing item
    sets it (``closing_pump``, the actuator's value; None: as it is)."""

    closing_pump: float | None


@dataclass(frozen=True)
class GiveUp:
    """The rover cannot be kept on this part: end the mission, saying why."""

    reason: str


Decision = Resend | MoveOn | PartDone | GiveUp


@dataclass
class RouteKeeper:
    """The guard's state for the part on the vehicle, and its rules."""

    keep_out: KeepOut | None
    off_route_m: float
    keep_out_m: float
    rejoin_clearance_m: float
    part: list[MissionItemSpec]
    #: transfers of the mission so far: which one the vehicle holds
    upload: int = 0
    recoveries: int = 0
    rejoins: int = 0
    #: the least depth into water or obstacles, and beyond the field's edge, since the
    #: part set off (`set_off`)
    escape: tuple[float, float] = (0.0, 0.0)
    #: the last waypoint taken as passed: (upload, seq)
    moved_on: tuple[int, int] | None = None

    def holds(self, part: list[MissionItemSpec], *, new_part: bool) -> None:
        """The vehicle holds ``part`` now (a resend, or ``new_part``: the mission's next)."""
        self.part, self.upload = part, self.upload + 1
        if new_part:
            self.recoveries = self.rejoins = 0  # the limits are per part

    def set_off(self, where: tuple[float, float] | None) -> None:
        """A part sets off where the rover stands: if that is inside water or obstacles,
        or past the field's edge, the rover can only drive out from there, so it may go
        no deeper than that (plus slack) for the rest of the part. Held 0.7 m past the
        edge, a farm run's every recovery set it off again at once."""
        if self.keep_out is None or where is None:
            self.escape = (0.0, 0.0)
            return
        self.escape = (self.keep_out.depth(*where), self.keep_out.beyond(*where))

    def decide(
        self, lat: float, lon: float, seq: int, heading: float | None, vehicle: Vehicle
    ) -> Decision | None:
        """What to do with a rover at ``lat, lon`` heading for item ``seq``."""
        return self._off_route(lat, lon, seq) or self._passed_wide(lat, lon, seq, heading, vehicle)

    def _off_route(self, lat: float, lon: float, seq: int) -> Decision | None:
        off = distance_to_route(lat, lon, self.part)
        ko = self.keep_out
        deep = ko.depth(lat, lon) if ko is not None else 0.0
        out = ko.beyond(lat, lon) if ko is not None else 0.0
        # A part that set off from inside may drive out, not deeper (`set_off`).
        self.escape = (min(self.escape[0], deep), min(self.escape[1], out))
        deep_ok = max(self.keep_out_m, self.escape[0] + ESCAPE_SLACK_M)
        edge_m = ko.edge_m if ko is not None else 0.0
        out_ok = max(edge_m + EDGE_SLACK_M, self.escape[1] + EDGE_ESCAPE_M)
        if off <= self.off_route_m and deep <= deep_ok and out <= out_ok:
            return None
        self.recoveries += 1
        why = (
            f"{off:.0f} m off, {deep:.1f} m into water or obstacles, {out:.1f} m beyond "
            "the field's edge"
        )
        if self.recoveries > MAX_RECOVERIES:
            return GiveUp(f"the rover left its route {self.recoveries} times ({why})")
        return Resend(seq, why)

    def _passed_wide(
        self, lat: float, lon: float, seq: int, heading: float | None, vehicle: Vehicle
    ) -> Decision | None:
        if self.moved_on is not None and self.moved_on >= (self.upload, seq):
            return None  # once, and never back: PX4 may be past the item it last reported
        beyond = past_waypoint(self.part, seq, lat, lon)
        if beyond is None or beyond < PASSED_M:
            return None
        self.moved_on = (self.upload, seq)
        if all(it.command != NAV_WAYPOINT for it in self.part[seq + 1 :]):
            if distance_m((lat, lon), self.part[seq].latlon) > STOP_PASSED_M:
                return None  # far off to the side: the guard brings it back
            closing = self.part[-1] if self.part[-1].command == DO_SET_ACTUATOR else None
            return PartDone(closing.param1 if closing is not None else None)
        if self.keep_out is not None and heading is not None and self.rejoins < MAX_REJOINS:
            clear = clearance_onto_next_leg(
                self.part, seq, lat, lon, heading, self.keep_out, vehicle
            )
            if clear < self.rejoin_clearance_m and math.isfinite(clear):
                self.rejoins += 1  # not counted as a recovery
                return Resend(
                    seq + 1,
                    f"passed item {seq} wide, and PX4's way onto the next leg comes "
                    f"{clear:.2f} m from water, obstacles or the field's edge",
                    rejoin=True,
                )
        return MoveOn(seq + 1)
