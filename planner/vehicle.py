"""How a PX4 Ackermann rover drives a list of waypoints: a kinematic model of its auto mode.

The model follows PX4's rover code (``rover_ackermann``: auto mode, position control and
``lib/pure_pursuit``) with the stock parameters of the SIH Ackermann airframe (10045):

* **Acceptance radius.** A waypoint counts as reached inside a radius that grows with the
  turn it starts: ``gain * (wheel_base / sin(max_steer)) / tan(theta / 2)`` clamped to
  ``[nav_acc_rad, acc_rad_max]``, where ``theta`` is the angle between the incoming and the
  outgoing leg (pi on a straight line). So PX4 cuts corners, and at a reversal it accepts a
  waypoint ``acc_rad_max`` (3 m) early. The navigator checks the next waypoint against
  the radius of the one just reached (the controller sends the new radius a moment
  later), so every following waypoint inside that radius is passed at once too (SITL:
  four waypoints of a start loop inside a 2.8 m radius).
* **Pure pursuit.** The rover steers at the point of the current leg one lookahead
  distance away (``clamp(gain * speed, min, max)``, 1 m at cruise speed), or straight at
  the waypoint when it is nearer than that or already passed.
* **Steering.** Yaw rate ``yaw_p * bearing error``, limited by what the wheels can turn:
  ``speed * tan(max_steer) / wheel_base``.
* **Speed.** The cruise speed; a standstill start needs at least ``start_speed``
  (measured on SIH: 0.85 m/s starts in 1.7 s, 0.7 m/s sits still for about 40 s while the
  speed integrator winds up; the model never starts below it). The last waypoint is
  approached at ``decel`` to a stop.
* **Stops.** ``holds[k]`` seconds of standstill at waypoint ``k``. PX4's rover stands
  still only at the end of a mission (it orbits a waypoint during NAV_DELAY, and HOLD
  engaged on the move makes it circle back to where HOLD began; see ``docs/rover.md``),
  so the ground station ends a mission at each stop and uploads the next part after it:
  a stop waypoint is approached like a mission's last one, braking to a standstill
  inside ``nav_acc_rad``, and the next part's first waypoint is where the rover stands.

Positions are metres north and east of any origin; headings are bearings in radians
(0 north, pi / 2 east), as in PX4.

Examples
--------
>>> import numpy as np
>>> track = drive(np.array([[0.0, 0.0], [6.0, 0.0]]), heading=0.0)
>>> bool(track.completed) and bool(abs(track.north[-1] - 6.0) < 0.6)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from planner.errors import ParameterError

__all__ = ["State", "Track", "Vehicle", "acceptance_radius", "drive", "step"]


@dataclass(frozen=True)
class Vehicle:
    """A PX4 Ackermann rover: its cruise speed and the parameters its auto mode reads.

    Defaults are PX4's SIH Ackermann rover (airframe 10045) and FieldAnt's cruise speed.
    """

    speed: float = 1.0
    wheel_base: float = 0.321
    max_steer: float = 0.5236
    yaw_p: float = 5.0
    yaw_rate_max: float = math.pi
    nav_acc_rad: float = 0.5
    acc_rad_gain: float = 2.0
    acc_rad_max: float = 3.0
    lookahead_gain: float = 1.0
    lookahead_min: float = 1.0
    lookahead_max: float = 10.0
    accel: float = 1.5
    decel: float = 3.0
    start_speed: float = 0.8

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"vehicle {f.name} must be a positive number, got {value!r}")
        if self.speed < self.start_speed:
            raise ParameterError(
                f"cruise speed {self.speed} m/s is below {self.start_speed} m/s, the slowest "
                "speed this rover starts from standstill"
            )

    @property
    def turning_radius(self) -> float:
        """Radius of the tightest circle the rover drives (metres)."""
        return self.wheel_base / math.tan(self.max_steer)


@dataclass(frozen=True)
class Track:
    """A driven track, sampled every ``dt`` seconds.

    ``reached[k]`` is the sample index at which waypoint ``k`` was accepted (-1 if never);
    ``target[i]`` the waypoint the rover drives to at sample ``i``, or, where ``held[i]``,
    the waypoint it is held at.
    """

    t: NDArray[np.float64]
    north: NDArray[np.float64]
    east: NDArray[np.float64]
    heading: NDArray[np.float64]
    speed: NDArray[np.float64]
    target: NDArray[np.int64]
    held: NDArray[np.bool_]
    reached: NDArray[np.int64]
    completed: bool

    @property
    def seconds(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0

    @property
    def metres(self) -> float:
        return float(np.hypot(np.diff(self.north), np.diff(self.east)).sum())


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _transition_angle(
    prev: tuple[float, float], curr: tuple[float, float], nxt: tuple[float, float] | None
) -> float:
    """Angle at ``curr`` between the legs to ``prev`` and to ``nxt`` (pi: straight on)."""
    if nxt is None:
        return math.nan
    a = (prev[0] - curr[0], prev[1] - curr[1])
    b = (nxt[0] - curr[0], nxt[1] - curr[1])
    na, nb = math.hypot(*a), math.hypot(*b)
    if na < 1e-6 or nb < 1e-6:
        return math.nan
    cos = max(-1.0, min(1.0, (a[0] * b[0] + a[1] * b[1]) / (na * nb)))
    return math.acos(cos)


def acceptance_radius(
    vehicle: Vehicle,
    prev: tuple[float, float],
    curr: tuple[float, float],
    nxt: tuple[float, float] | None,
) -> float:
    """The radius inside which PX4's Ackermann auto mode accepts ``curr`` (metres).

    >>> v = Vehicle()
    >>> acceptance_radius(v, (0, 0), (5, 0), (10, 0))  # straight on
    0.5
    >>> round(acceptance_radius(v, (0, 0), (5, 0), (5, 5)), 2)  # a right angle
    1.28
    >>> acceptance_radius(v, (0, 0), (5, 0), (0, 0))  # back the way it came
    3.0
    """
    theta = _transition_angle(prev, curr, nxt)
    if vehicle.acc_rad_max < vehicle.nav_acc_rad or not math.isfinite(theta):
        return vehicle.nav_acc_rad
    half = theta / 2
    if half < 1e-9:
        return vehicle.acc_rad_max
    ideal = vehicle.acc_rad_gain * vehicle.wheel_base / math.sin(vehicle.max_steer)
    radius = ideal / math.tan(half)
    return min(max(radius, vehicle.nav_acc_rad), vehicle.acc_rad_max)


def _pursuit_bearing(
    vehicle: Vehicle,
    pos: tuple[float, float],
    start: tuple[float, float],
    wp: tuple[float, float],
    speed: float,
) -> float:
    """PX4's ``PurePursuit::calcTargetBearing`` (positions as (north, east))."""
    look = min(
        max(vehicle.lookahead_gain * abs(speed), vehicle.lookahead_min), vehicle.lookahead_max
    )
    to_wp = (wp[0] - pos[0], wp[1] - pos[1])
    leg = (wp[0] - start[0], wp[1] - start[1])
    leg_len = math.hypot(*leg)
    to_wp_bearing = math.atan2(to_wp[1], to_wp[0])
    if leg_len < 1e-6:
        return to_wp_bearing
    u = (leg[0] / leg_len, leg[1] / leg_len)
    rel = (pos[0] - start[0], pos[1] - start[1])
    along = rel[0] * u[0] + rel[1] * u[1]
    foot = (along * u[0], along * u[1])
    to_path = (foot[0] - rel[0], foot[1] - rel[1])
    cross = math.hypot(*to_path)
    if math.hypot(*to_wp) < look or along > leg_len:
        return to_wp_bearing
    if cross > look:
        if along < 0:
            return math.atan2(-rel[1], -rel[0])
        return math.atan2(to_path[1], to_path[0])
    ext = math.sqrt(look * look - cross * cross)
    aim = (foot[0] + ext * u[0] - rel[0], foot[1] + ext * u[1] - rel[1])
    return math.atan2(aim[1], aim[0])


@dataclass
class State:
    """Where the rover is (metres north, east), its bearing (radians) and speed (m/s)."""

    north: float
    east: float
    heading: float
    speed: float = 0.0


def step(
    v: Vehicle,
    s: State,
    *,
    target: tuple[float, float] | None,
    leg_start: tuple[float, float],
    target_speed: float,
    dt: float,
) -> None:
    """Advance ``s`` by ``dt`` seconds towards ``target`` along the leg from ``leg_start``.

    ``target_speed`` is the speed PX4 asks for (0 to hold); from a standstill nothing
    below ``v.start_speed`` moves the rover. Without a target the rover brakes.
    """
    if target is None or (s.speed < 1e-3 and target_speed < v.start_speed):
        target_speed = 0.0
    if target_speed > s.speed:
        s.speed = min(target_speed, s.speed + v.accel * dt)
    else:
        s.speed = max(target_speed, s.speed - v.decel * dt)
    if s.speed > 1e-6 and target is not None:
        bearing = _pursuit_bearing(v, (s.north, s.east), leg_start, target, s.speed)
        rate = v.yaw_p * _wrap(bearing - s.heading)
        limit = min(v.yaw_rate_max, s.speed * math.tan(v.max_steer) / v.wheel_base)
        s.heading = _wrap(s.heading + max(-limit, min(limit, rate)) * dt)
    s.north += s.speed * math.cos(s.heading) * dt
    s.east += s.speed * math.sin(s.heading) * dt


def drive(
    waypoints: NDArray[np.float64],
    *,
    heading: float,
    position: tuple[float, float] | None = None,
    holds: dict[int, float] | None = None,
    vehicle: Vehicle | None = None,
    dt: float = 0.05,
    max_seconds: float | None = None,
) -> Track:
    """Drive ``waypoints`` (``(k, 2)`` north, east metres) from a standstill.

    The rover starts at ``position`` (default: the first waypoint) facing ``heading``;
    ``holds`` maps waypoint indices to seconds of standstill after reaching them. The run
    ends when the last waypoint is reached and the rover has stopped, or after
    ``max_seconds`` (default: four times the route at cruise speed, plus holds, plus a
    minute), in which case ``completed`` is False.

    Raises
    ------
    ParameterError
        If there are no waypoints or a coordinate is not finite.
    """
    v = vehicle or Vehicle()
    wps = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    if not len(wps) or not np.isfinite(wps).all():
        raise ParameterError("drive needs at least one waypoint with finite coordinates")
    holds = holds or {}
    pos = (float(wps[0, 0]), float(wps[0, 1])) if position is None else position
    if max_seconds is None:
        route = float(np.hypot(*np.diff(np.vstack([pos, wps]), axis=0).T).sum())
        max_seconds = 4 * route / v.speed + sum(holds.values()) + 60.0
    s = State(pos[0], pos[1], heading)
    reached = np.full(len(wps), -1, dtype=np.int64)
    samples: list[tuple[float, float, float, float, float, int, bool]] = []
    current, start, hold_left, held_at, t = 0, pos, 0.0, -1, 0.0
    resume_here = False
    completed = False
    carried = 0.0  # the radius PX4's navigator still holds from the waypoint just reached
    while t <= max_seconds:
        samples.append(
            (
                t,
                s.north,
                s.east,
                s.heading,
                s.speed,
                held_at if hold_left > 0 else current,
                hold_left > 0,
            )
        )
        last = current == len(wps) - 1
        ends = last or current in holds  # a stop ends one part of the mission
        wp = (float(wps[current, 0]), float(wps[current, 1]))
        nxt = None if ends else (float(wps[current + 1, 0]), float(wps[current + 1, 1]))
        dist = math.hypot(wp[0] - s.north, wp[1] - s.east)
        radius = max(acceptance_radius(v, start, wp, nxt), carried)
        carried = 0.0
        if hold_left <= 0 and reached[current] < 0 and dist <= radius:
            reached[current] = len(samples) - 1
            hold_left, held_at = holds.get(current, 0.0), current
            resume_here = hold_left > 0
            samples[-1] = (*samples[-1][:5], current, hold_left > 0)
            if not last:
                start, current = wp, current + 1
                carried = 0.0 if resume_here else radius
                continue
        if resume_here and hold_left <= 0:  # the next part begins where the rover stands
            start, resume_here = (s.north, s.east), False
        done = reached[-1] >= 0
        if done and s.speed <= 1e-3 and hold_left <= 0:
            completed = True
            break
        if hold_left > 0 or done:
            hold_left -= dt
            step(v, s, target=None, leg_start=start, target_speed=0.0, dt=dt)
        else:
            # PX4 brakes to a stop on the final waypoint (of a mission or of a part).
            speed = min(v.speed, math.sqrt(2 * v.decel * dist)) if ends else v.speed
            step(v, s, target=wp, leg_start=start, target_speed=speed, dt=dt)
        t += dt
    arr = np.array(samples, dtype=np.float64).reshape(-1, 7)
    return Track(
        t=arr[:, 0],
        north=arr[:, 1],
        east=arr[:, 2],
        heading=arr[:, 3],
        speed=arr[:, 4],
        target=arr[:, 5].astype(np.int64),
        held=arr[:, 6] > 0.5,
        reached=reached,
        completed=completed,
    )
