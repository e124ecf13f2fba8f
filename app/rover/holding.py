"""Holding the rover still: at a stop between parts, and braking at an end.

PX4's rover in HOLD drives back to its hold point when it coasted past it, in a loop at
cruise speed (SITL: coasting 0.5 m at 0.6 m/s with the throttle at 0, then a circle at
1.4 m/s), and a disarmed SIH rover coasts on almost without friction (13 m and 41.6 m
after two missions that ended at speed). So the hold point follows a coasting rover
(DO_REPOSITION to where it stands), a rover that moves anyway during a stop is disarmed
(`keep_still`), and an end waits for a standstill in HOLD before it disarms (`brake`).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any

from mavsdk.plugins.mission_raw import MissionRawError

from app.rover.geo import distance_m
from app.rover.guard import KeepOut
from app.rover.link import RoverLink

log = logging.getLogger("fieldant.rover")

# Metres a held rover may coast from PX4's hold point before the point is moved to it.
RECENTRE_M = 0.25
# A braking rover stands still once it has moved less than STILL_M in STILL_FOR_S.
STILL_M, STILL_FOR_S = 0.1, 1.0


@dataclass
class HoldWatch:
    """Where the rover stood when it was held, where PX4 holds it now, and whether it
    was disarmed since."""

    at: tuple[float, float] | None
    disarmed: bool = False
    held_at: tuple[float, float] | None = None
    moved_at: float = 0.0

    def __post_init__(self) -> None:
        self.held_at = self.at

    def drift_m(self, lat: float, lon: float) -> float:
        return 0.0 if self.at is None else distance_m(self.at, (lat, lon))

    def off_hold_m(self, lat: float, lon: float) -> float:
        return 0.0 if self.held_at is None else distance_m(self.held_at, (lat, lon))


async def keep_still(
    link: RoverLink,
    watch: HoldWatch,
    keep_out: KeepOut | None,
    *,
    drift_m: float,
    keep_out_m: float,
    send: Callable[[Coroutine[Any, Any, None]], None],
) -> None:
    """One look at a rover held at a stop: the hold point moved to a coasting rover
    (sent with ``send``), the rover disarmed (motors and pump off at once: that stop's
    water is lost; the next part arms it) once it moved ``drift_m`` from where it
    stopped or ``keep_out_m`` into water or obstacles (once 5 m into the orchard's pond
    from a refill point, before this)."""
    where = link.position
    if watch.disarmed or where is None or not link.get("armed"):
        return
    if watch.off_hold_m(*where) > RECENTRE_M and time.monotonic() - watch.moved_at > 0.2:
        watch.held_at, watch.moved_at = where, time.monotonic()
        log.info("rover coasting while held: its hold point moved to where it stands")
        send(link.hold_at(*where))
    drift = watch.drift_m(*where)
    deep = keep_out.depth(*where) if keep_out is not None else 0.0
    if drift <= drift_m and deep <= keep_out_m:
        return
    watch.disarmed = True
    log.warning(
        "rover moving during a stop (%.1f m from where it stopped, %.1f m into water or "
        "obstacles): disarming it until the next part",
        drift,
        deep,
    )
    await link.disarm()


async def brake(link: RoverLink, timeout_s: float) -> str:
    """Pump off, HOLD, and wait for a standstill (the hold point following a coasting
    rover) before disarming, ``timeout_s`` at most. Returns how it was held ("hold", or
    "clear" when the vehicle would not hold and its mission was cleared).

    Standing still is told by position, not by the reported speed: in HOLD PX4's rover
    reports 0.1-0.45 m/s for 10 s and more while it steers to and fro on the spot (SITL,
    after a mission ended at 1 m/s: 0.1 m of movement in that time, and 0.1 m in the 10 s
    after the disarm)."""
    if link.lost_at is not None:
        return "hold"
    await link.pump_off()
    how = "hold"
    if not await link.hold():
        try:
            await link.clear_mission()
        except MissionRawError as exc:
            log.warning("the rover would neither hold nor clear its mission: %s", exc)
        how = "clear"
    watch = HoldWatch(link.position)
    deadline = time.monotonic() + timeout_s
    recent: list[tuple[float, tuple[float, float]]] = []
    while link.lost_at is None:
        now, where = time.monotonic(), link.position
        if now > deadline:
            log.warning("the rover still moves after %.0f s of braking: disarming it", timeout_s)
            break
        if where is not None:
            recent = [(t, p) for t, p in recent if now - t <= STILL_FOR_S] + [(now, where)]
            settled = now - recent[0][0] >= STILL_FOR_S - 0.15
            if settled and max(distance_m(p, where) for _, p in recent) <= STILL_M:
                break
            if watch.off_hold_m(*where) > RECENTRE_M:
                watch.held_at = where
                await link.hold_at(*where)
        await asyncio.sleep(0.1)
    await link.disarm()
    return how
