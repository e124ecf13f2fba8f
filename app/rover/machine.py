"""The mission state machine: every phase a mission goes through and what moves it on.

`TRANSITIONS` is the whole of it (docs/rover.md has it as a table, with what the vehicle
is told in each phase); `MissionMachine` is the only thing that changes a mission's
phase, and it refuses, and logs, any change the table does not list. The pilot
(`app.rover.pilot`) does what a phase asks of the vehicle.

A mission that ends goes through ``braking`` (the rover brought to a standstill in HOLD,
pump off, before it is disarmed), except when the vehicle is gone; the outcome
(complete, stopped, interrupted) is fixed by the event that began the braking.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum

log = logging.getLogger("fieldant.rover")


class Phase(StrEnum):
    UPLOADED = "uploaded"
    STARTING = "starting"
    DRIVING = "driving"
    RECOVERING = "recovering"
    SPRAYING = "spraying"
    REFILLING = "refilling"
    ADVANCING = "advancing"
    BRAKING = "braking"
    COMPLETE = "complete"
    STOPPED = "stopped"
    INTERRUPTED = "interrupted"


class Event(StrEnum):
    START = "start"  # the operator's Start
    DRIVING = "driving"  # the vehicle reports the part active
    START_REFUSED = "start_refused"  # the vehicle would not arm or start
    OFF_ROUTE = "off_route"  # the guard held the rover to send it back onto its part
    SPRAY_STOP = "spray_stop"  # a part ended at a spray stop
    REFILL_STOP = "refill_stop"  # a part ended at a refill stop
    REFILLED = "refilled"  # a refill point's refill is done: its own water follows
    PART_END = "part_end"  # a part ended with no stop, another follows
    ROUTE_END = "route_end"  # the last part (and its stop) is done
    STOP_OVER = "stop_over"  # a stop's seconds are over, another part follows
    OPERATOR_STOP = "operator_stop"  # the operator's Stop
    FAULT = "fault"  # the mission cannot go on (why: the transition's reason)
    LOST = "lost"  # the vehicle silent for longer than the lost timeout
    BRAKED = "braked"  # the rover stands still (or braking gave up waiting)


P, E = Phase, Event
ENDED = frozenset({P.COMPLETE, P.STOPPED, P.INTERRUPTED})
# Phases in which the vehicle runs or holds this mission for FieldAnt.
ACTIVE = frozenset(
    {P.STARTING, P.DRIVING, P.RECOVERING, P.SPRAYING, P.REFILLING, P.ADVANCING, P.BRAKING}
)
STOPS = frozenset({P.SPRAYING, P.REFILLING})

#: in `TRANSITIONS`: the phase is the outcome the braking began with (`OUTCOMES`)
OUTCOME = "outcome"
_ENDINGS = {E.OPERATOR_STOP: P.BRAKING, E.FAULT: P.BRAKING, E.LOST: P.INTERRUPTED}
TRANSITIONS: dict[tuple[Phase, Event], Phase | str] = {
    (P.UPLOADED, E.START): P.STARTING,
    (P.UPLOADED, E.OPERATOR_STOP): P.STOPPED,
    (P.STARTING, E.DRIVING): P.DRIVING,
    (P.STARTING, E.START_REFUSED): P.UPLOADED,
    **{(P.STARTING, e): p for e, p in _ENDINGS.items()},
    (P.DRIVING, E.OFF_ROUTE): P.RECOVERING,
    (P.DRIVING, E.SPRAY_STOP): P.SPRAYING,
    (P.DRIVING, E.REFILL_STOP): P.REFILLING,
    (P.DRIVING, E.PART_END): P.ADVANCING,
    (P.DRIVING, E.ROUTE_END): P.BRAKING,
    **{(P.DRIVING, e): p for e, p in _ENDINGS.items()},
    (P.RECOVERING, E.DRIVING): P.DRIVING,
    **{(P.RECOVERING, e): p for e, p in _ENDINGS.items()},
    (P.SPRAYING, E.STOP_OVER): P.ADVANCING,
    (P.SPRAYING, E.ROUTE_END): P.BRAKING,
    **{(P.SPRAYING, e): p for e, p in _ENDINGS.items()},
    (P.REFILLING, E.STOP_OVER): P.ADVANCING,
    (P.REFILLING, E.REFILLED): P.SPRAYING,
    (P.REFILLING, E.ROUTE_END): P.BRAKING,
    **{(P.REFILLING, e): p for e, p in _ENDINGS.items()},
    (P.ADVANCING, E.DRIVING): P.DRIVING,
    **{(P.ADVANCING, e): p for e, p in _ENDINGS.items()},
    # Braking ends in the outcome its first event fixed; a Stop or a fault meanwhile
    # changes nothing (the rover is already being brought to a standstill, pump off),
    # and a vehicle gone while it brakes ends it: nothing more can be done.
    (P.BRAKING, E.BRAKED): OUTCOME,
    (P.BRAKING, E.LOST): OUTCOME,
    (P.BRAKING, E.OPERATOR_STOP): P.BRAKING,
    (P.BRAKING, E.FAULT): P.BRAKING,
}
# The outcome of a mission that begins braking on this event.
OUTCOMES = {
    E.ROUTE_END: P.COMPLETE,
    E.OPERATOR_STOP: P.STOPPED,
    E.FAULT: P.INTERRUPTED,
}


class IllegalTransition(RuntimeError):
    """An event the mission's phase does not take (`TRANSITIONS`)."""


@dataclass
class MissionMachine:
    """One mission's phase, changed only by `fire` along `TRANSITIONS`."""

    mission_id: int
    phase: Phase = P.UPLOADED
    #: what a braking mission ends as, and why (the reason of the event that began it)
    outcome: Phase | None = None
    reason: str | None = None

    @property
    def ended(self) -> bool:
        return self.phase in ENDED

    def restore(
        self, phase: Phase, outcome: Phase | None = None, reason: str | None = None
    ) -> None:
        """Take up the phase a mission was stored in (a restarted server): not a
        transition, the machine as it was."""
        log.info("mission %s: taken up in phase %s", self.mission_id, phase.value)
        self.phase, self.outcome, self.reason = phase, outcome, reason

    def allows(self, event: Event) -> bool:
        return (self.phase, event) in TRANSITIONS

    def fire(self, event: Event, reason: str | None = None) -> Phase:
        """Take ``event``: the new phase. Raises `IllegalTransition` (and logs it) for an
        event the table does not list for the current phase."""
        key = (self.phase, event)
        if key not in TRANSITIONS:
            log.error(
                "mission %s: %s refused in phase %s (not in the state table)",
                self.mission_id,
                event.value,
                self.phase.value,
            )
            raise IllegalTransition(f"mission {self.mission_id}: {event} in {self.phase}")
        target = TRANSITIONS[key]
        if target == OUTCOME:
            assert self.outcome is not None
            new = self.outcome
        else:
            new = Phase(target)
            if new is P.BRAKING and self.phase is not P.BRAKING:
                self.outcome, self.reason = OUTCOMES[event], reason
            elif new in ENDED:
                self.outcome, self.reason = new, reason
        if new is not self.phase:
            log.info(
                "mission %s: %s -> %s (%s)%s",
                self.mission_id,
                self.phase.value,
                new.value,
                event.value,
                f": {reason}" if reason else "",
            )
        self.phase = new
        return new
