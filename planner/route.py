"""The route as the rover will drive it: waypoints, pump flow, stops and turn manoeuvres.

An irrigation plan is a list of cells. A PX4 Ackermann rover drives straight legs between
waypoints, cuts corners inside an acceptance radius, and needs a curve to turn round or
to set off in another direction than it faces (`planner.vehicle`). This module turns the
cells into such legs and checks them by driving the route with the vehicle model:

1. A waypoint wherever the cell path turns, the pump flow changes, or the rover stops
   (a dwell at full flow or a refill). A stop ends a part of the mission (the only place
   a PX4 rover stands still); its waypoint is moved ahead by the distance PX4 accepts it
   early minus the braking distance, so that the rover stands on the cell.
2. Wherever the path turns by more than ``sharp_turn`` (a reversal after a refill, say),
   and at the start when the rover faces away from the first leg, a Dubins curve of
   ``turn_radius`` replaces the corner, driven as its tangent polygon (corners of at most
   60 degrees: PX4 overshoots and circles round close waypoints along an arc, measured);
   candidates are tried from short to long and the first whose curve and polygon keep
   ``clearance`` from obstacles, water and the field's edge wins.
   A stop on a corner moves back along the incoming leg (``corner_stop_m``), so that the
   next part starts straight and PX4 turns at speed, not from a standstill.
3. The whole route is driven with the model; ``incursion`` is how deep (metres) the
   predicted track enters non-drivable ground.

Coordinates are cell-centre units in the grid frame: ``(row, col)`` floats, where an
integer pair is a cell's centre; metres north are ``-row * cell_size``, east
``col * cell_size``. Headings are bearings in the grid frame (0 towards row - 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.clearance import clearance_at
from planner.dubins import Curve, words
from planner.errors import CrampedStartError, NoPathError, TurnError
from planner.grid import FieldGrid
from planner.irrigation import REFILL, IrrigationPlan, irrigated_mask
from planner.vehicle import Track, Vehicle, drive

__all__ = ["Route", "RouteParams", "plan_route"]

WAYPOINT, MANOEUVRE, STOP = 0, 1, 2
KINDS = ("waypoint", "manoeuvre", "stop")


@dataclass(frozen=True)
class RouteParams:
    """How routes are shaped; distances in metres, angles in degrees."""

    turn_radius: float = 1.5
    sharp_turn: float = 100.0
    start_turn: float = 60.0
    corner_turn: float = 30.0
    corner_stop_m: float = 0.8
    min_stop_gap: float = 3.0
    clearance: float = 0.75
    flow_step: float = 0.05
    #: metres beyond the field's edge a manoeuvre may use (headland; 0: the edge is a
    #: wall); water and obstacles keep ``clearance`` whatever this is
    edge_m: float = 0.0


@dataclass(frozen=True)
class Route:
    """Waypoints with what happens on the way to and at each, and the predicted drive.

    ``points`` are ``(k, 2)`` cell-centre coordinates; ``flow[k]`` is the pump's share of
    full flow on the leg into point ``k``; ``hold[k]`` seconds the rover stands at point
    ``k`` with the pump at ``hold_flow[k]``, the first ``refill[k]`` of them refilling with
    the pump off (the pump is off on turn manoeuvres: a stop on one sprays their share
    standing); ``kind[k]`` one of `KINDS`; ``track`` the
    model's drive of the route (holds included) and ``incursion`` the deepest point of it
    inside non-drivable ground, in metres (0 when the track keeps to drivable ground).
    ``end_room`` is the clearance at the route's last point (`clearance_at`, the field's
    edge as a wall) and ``turn_radius`` the turns' radius: with less than a turning circle
    of room (`cramped_end`) a rover that stops there facing an edge or a corner may find
    no turn out of it for the next cruise (PX4 rolls on up to 1.5 m after a mission).
    """

    points: NDArray[np.float64]
    flow: NDArray[np.float64]
    hold: NDArray[np.float64]
    hold_flow: NDArray[np.float64]
    refill: NDArray[np.float64]
    kind: NDArray[np.int64]
    track: Track
    track_cells: NDArray[np.float64]
    incursion: float
    cell_size: float
    end_room: float
    turn_radius: float

    @property
    def cramped_end(self) -> bool:
        return self.end_room < 2 * self.turn_radius

    @property
    def metres(self) -> float:
        return self.track.metres

    @property
    def seconds(self) -> float:
        return self.track.seconds

    def pump_flow(self) -> NDArray[np.float64]:
        """The pump's share of full flow at every sample of ``track`` (off for the
        first ``refill`` seconds of a hold)."""
        target, held, t = self.track.target, self.track.held, self.track.t
        # Seconds since each hold began: a hold is a run of held samples at one target.
        begins = held & ~np.concatenate([[False], held[:-1] & (target[1:] == target[:-1])])
        start = np.maximum.accumulate(np.where(begins, np.arange(len(t)), 0))
        since = t - t[start]
        standing = np.where(since < self.refill[target] - 1e-9, 0.0, self.hold_flow[target])
        return np.where(held, standing, self.flow[target])

    def litres(self, pump_l_per_s: float) -> float:
        """Water the pump delivers over the predicted drive."""
        dt = np.diff(self.track.t, append=self.track.t[-1])
        return float((self.pump_flow() * dt).sum() * pump_l_per_s)

    def sprayed(self, shape: tuple[int, int], spray_radius: int) -> NDArray[np.bool_]:
        """Cells within ``spray_radius`` of the predicted track while the pump runs."""
        cells = np.round(self.track_cells[self.pump_flow() > 0]).astype(np.int64)
        inside = (cells >= 0).all(axis=1) & (cells[:, 0] < shape[0]) & (cells[:, 1] < shape[1])
        return irrigated_mask(shape, cells[inside], spray_radius)


def _to_metres(points: NDArray[np.float64], cell: float) -> NDArray[np.float64]:
    return np.stack([-points[:, 0] * cell, points[:, 1] * cell], axis=1)


def _to_cells(metres: NDArray[np.float64], cell: float) -> NDArray[np.float64]:
    return np.stack([-metres[:, 0] / cell, metres[:, 1] / cell], axis=1)


def _bearing(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def _turn(a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]) -> float:
    """Heading change at ``b`` (degrees, 0 straight on, 180 back the way it came)."""
    d = (_bearing(b, c) - _bearing(a, b) + math.pi) % (2 * math.pi) - math.pi
    return abs(math.degrees(d))


@dataclass
class _Vertex:
    at: NDArray[np.float64]  # metres (north, east)
    flow: float
    hold: float
    hold_flow: float
    kind: int
    #: the first seconds of ``hold`` are a refill (pump off), the rest sprayed at
    #: ``hold_flow``: a refill point that is itself a cell to water
    refill: float = 0.0

    @property
    def spray_s(self) -> float:
        return self.hold - self.refill if self.hold_flow > 0 else 0.0


def _vertices(plan: IrrigationPlan, params: RouteParams, cell: float) -> list[_Vertex]:
    """Cell entries merged into the vertices that need a waypoint."""
    metres = _to_metres(plan.cells.astype(np.float64), cell)
    flow = np.round(plan.flow / params.flow_step) * params.flow_step
    out: list[_Vertex] = []
    for k in range(len(metres)):
        hold = float(plan.dwell[k])
        refill = plan.action[k] == REFILL
        hold_flow = 0.0 if refill else 1.0
        if out and np.allclose(out[-1].at, metres[k]):  # the same cell again: add the stop
            prev = out[-1]
            if hold > 0:
                # A refill point's own water comes after its refill (`irrigation_plan`).
                if refill:
                    prev.refill += hold
                else:
                    prev.hold_flow = hold_flow
                prev.hold += hold
                prev.kind = STOP
            continue
        out.append(
            _Vertex(
                metres[k],
                float(flow[k]),
                hold,
                hold_flow,
                STOP if hold > 0 else WAYPOINT,
                hold if refill else 0.0,
            )
        )
    return out


def _needed(vs: list[_Vertex]) -> list[_Vertex]:
    """Drop vertices inside straight runs of constant flow with no stop."""
    keep = [vs[0]]
    for k in range(1, len(vs) - 1):
        a, b, c = keep[-1].at, vs[k].at, vs[k + 1].at
        straight = _turn(a, b, c) < 1e-6
        if vs[k].kind == STOP or not straight or vs[k + 1].flow != vs[k].flow:
            keep.append(vs[k])
    if len(vs) > 1:
        keep.append(vs[-1])
    return keep


def _spaced_stops(vs: list[_Vertex], rp: RouteParams) -> list[_Vertex]:
    """Keep spray stops at least ``min_stop_gap`` metres of route apart; the seconds of
    the others are sprayed standing at the nearest kept stop of their run.

    Every stop ends a mission part, and PX4 runs a part that ends under a metre from
    where it starts badly: from a standstill its rover overshoots such a waypoint and
    can drive off after it for good (SITL, twice in a farm run). A run is a stretch of
    stops each within the gap of the last, so their water stays on the crop they serve;
    the pump runs at each leg's flow on the way. Refill stops stay where they are.
    """
    at = np.array([vx.at for vx in vs])
    pos = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(at, axis=0).T))])
    hold = [vx.hold for vx in vs]
    kept: set[int] = set()
    anchor = 0.0  # where the rover last set off from a standstill
    run: list[int] = []

    def close(run: list[int]) -> None:
        nonlocal anchor
        if not run:
            return
        mine = []
        for k in run:
            if k == 0 or pos[k] - anchor >= rp.min_stop_gap:
                mine.append(k)
                anchor = float(pos[k])
        if not mine:
            mine, anchor = [run[-1]], float(pos[run[-1]])
        kept.update(mine)
        for k in run:
            if k not in mine:
                nearest = min(mine, key=lambda m: abs(pos[m] - pos[k]))
                hold[nearest] += hold[k]
                hold[k] = 0.0

    for k, vx in enumerate(vs):
        if vx.kind != STOP:
            continue
        if vx.refill > 0:  # a refill: runs end there, and the rover sets off again
            close(run)
            run, anchor = [], float(pos[k])
            continue
        if run and pos[k] - pos[run[-1]] > rp.min_stop_gap:
            close(run)
            run = []
        run.append(k)
    close(run)
    out = []
    for k, vx in enumerate(vs):
        if vx.kind == STOP and vx.refill == 0:
            if k in kept:
                vx = _Vertex(vx.at, vx.flow, hold[k], vx.hold_flow, STOP)
            else:
                vx = _Vertex(vx.at, vx.flow, 0.0, 0.0, WAYPOINT)
        out.append(vx)
    return out


def _stops_off_corners(vs: list[_Vertex], rp: RouteParams, cell: float) -> list[_Vertex]:
    """Move each stop that sits on a corner back along its incoming leg."""
    out = [vs[0]]
    back = rp.corner_stop_m * cell
    for k in range(1, len(vs)):
        vx = vs[k]
        leg = float(np.hypot(*(vx.at - out[-1].at)))
        turn = _turn(out[-1].at, vx.at, vs[k + 1].at) if k < len(vs) - 1 else 0.0
        if vx.kind == STOP and rp.corner_turn < turn <= rp.sharp_turn and leg > back + 0.3:
            at = vx.at + (out[-1].at - vx.at) / leg * back
            out.append(_Vertex(at, vx.flow, vx.hold, vx.hold_flow, STOP, vx.refill))
            out.append(_Vertex(vx.at, vx.flow, 0.0, 0.0, WAYPOINT))
        else:
            out.append(vx)
    return out


def _densify(pts: NDArray[np.float64], step: float = 0.1) -> NDArray[np.float64]:
    """Points along a polyline at most ``step`` apart."""
    seg = np.diff(pts, axis=0)
    n = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(np.int64), 1)
    idx = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n) + 1) / np.repeat(n, n)
    return np.vstack([pts[:1], pts[idx] + seg[idx] * frac[:, None]])


def _clearances(
    field: FieldGrid,
    curves: list[Curve],
    cell: float,
    near: NDArray[np.float64] | None,
    step: float = 0.1,
    edge_m: float = 0.0,
) -> tuple[float, float]:
    """Least clearance of the curves and of the corners PX4 drives them by: away from
    ``near``, and within 1.5 m of it (a refill point, which must be reached)."""
    pts = np.vstack([np.vstack([c.sample(step), _densify(c.polygon(), step)]) for c in curves])
    cells = _to_cells(pts, cell)
    clear = clearance_at(field, cells[:, 0], cells[:, 1], edge_m=edge_m)
    if near is None:
        return float(clear.min()), math.inf
    close = np.hypot(*(pts - near).T) < 1.5
    far = float(clear[~close].min()) if (~close).any() else math.inf
    return far, float(clear[close].min()) if close.any() else math.inf


_OFFSETS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
_WIDE_OFFSETS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def _pose_along(
    polyline: NDArray[np.float64], distance: float, *, backwards: bool
) -> tuple[float, float, float]:
    """The pose ``distance`` metres along ``polyline`` from its first point.

    The heading is the rover's direction of travel: along the polyline, or, with
    ``backwards`` (a polyline walked back from the turn), against it."""
    seg = np.diff(polyline, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    ends = np.cumsum(lengths)
    k = min(int(np.searchsorted(ends, distance - 1e-9)), len(seg) - 1)
    into = distance - (ends[k] - lengths[k])
    unit = seg[k] / lengths[k]
    at = polyline[k] + unit * into
    heading = math.atan2(-unit[1], -unit[0]) if backwards else math.atan2(unit[1], unit[0])
    return float(at[0]), float(at[1]), heading


def _path_length(polyline: NDArray[np.float64]) -> float:
    seg = np.diff(polyline, axis=0)
    return float(np.hypot(seg[:, 0], seg[:, 1]).sum())


def _manoeuvre(
    field: FieldGrid,
    at: NDArray[np.float64],
    behind: NDArray[np.float64],
    ahead: NDArray[np.float64],
    params: RouteParams,
    cell: float,
    through: bool,
    offsets: tuple[float, ...] = _OFFSETS,
) -> tuple[list[NDArray[np.float64]], float, float] | None:
    """A clear curve from the route into ``at`` to the route out of it.

    ``behind`` is the route walked back from ``at`` and ``ahead`` the route on from it
    (polylines starting at ``at``): the curve may leave the first and join the second
    anywhere within them, at the ``offsets`` (metres of path). With ``through`` it passes
    ``at`` itself (the rover stops there) at any heading. Returns the curve's points and
    the path distances it used before and after ``at``, or None when no candidate stays
    clear.
    """
    radius, margin = params.turn_radius, params.clearance
    back_room, ahead_room = _path_length(behind) - 0.3, _path_length(ahead) - 0.3
    backs = [d for d in offsets if d <= max(back_room, 0.0)]
    aheads = [d for d in offsets if d <= max(ahead_room, 0.0)]
    candidates: list[tuple[float, float, float, list[Curve]]] = []
    starts = [_pose_along(behind, back, backwards=True) for back in backs]
    ends = [_pose_along(ahead, fore, backwards=False) for fore in aheads]
    if not through:
        for back, start in zip(backs, starts, strict=True):
            for fore, end in zip(aheads, ends, strict=True):
                for curve in words(start, end, radius)[:4]:
                    candidates.append((curve.length, back, fore, [curve]))
    else:
        mids = [(float(at[0]), float(at[1]), k * math.pi / 8) for k in range(16)]
        into = [[words(start, mid, radius)[:3] for mid in mids] for start in starts]
        out_of = [[words(mid, end, radius)[:3] for mid in mids] for end in ends]
        for i, back in enumerate(backs):
            for j, fore in enumerate(aheads):
                for m in range(len(mids)):
                    for first in into[i][m]:
                        for second in out_of[j][m]:
                            total = first.length + second.length
                            candidates.append((total, back, fore, [first, second]))
    candidates.sort(key=lambda c: (round(c[0], 3), c[1] + c[2]))
    near = at if through else None
    own = (
        float(clearance_at(field, *_to_cells(at[None, :], cell).T, edge_m=params.edge_m)[0])
        if through
        else math.inf
    )
    # The full clearance first; where the field is too tight for it, less (PX4 strays up
    # to about 0.6 m from such curves: the route's forecast track shows how close it gets).
    # Both halves of a curve through ``at`` pair with many others: each curve is
    # checked once, a candidate's clearance is the least of its curves'.
    memo: dict[tuple[int, float], tuple[float, float]] = {}

    def clear_of(curves: list[Curve], step: float) -> tuple[float, float]:
        far = close = math.inf
        for curve in curves:
            got = memo.get((id(curve), step))
            if got is None:
                got = memo[(id(curve), step)] = _clearances(
                    field, [curve], cell, near, step, params.edge_m
                )
            far, close = min(far, got[0]), min(close, got[1])
        return far, close

    seen: list[tuple[float, float]] = []
    for level, need in enumerate(
        sorted({margin, min(margin, 0.5), min(margin, 0.3)}, reverse=True)
    ):
        for k, (_length, back, fore, curves) in enumerate(candidates):
            if level == 0:
                # A coarse look first: most candidates fail it, and it is cheap.
                far, close = clear_of(curves, 0.5)
                lowest = min(margin, 0.3)
                if far < lowest - 0.1 or close < min(lowest, max(own - 0.1, 0.05)) - 0.1:
                    seen.append((far, close))
                    continue
                seen.append(clear_of(curves, 0.1))
            elif k >= len(seen):
                break
            far, close = seen[k]
            if far >= need and close >= min(need, max(own - 0.1, 0.05)):
                points: list[NDArray[np.float64]] = []
                for curve in curves:
                    corners = list(curve.polygon())
                    points.extend(corners[1:] if points else corners)
                return points, back, fore
    return None


def plan_route(
    field: FieldGrid,
    plan: IrrigationPlan,
    *,
    vehicle: Vehicle | None = None,
    heading: float | None = None,
    params: RouteParams | None = None,
    start_at: tuple[float, float] | None = None,
) -> Route:
    """The drivable route of ``plan`` (see the module docstring).

    ``heading`` is the rover's bearing in the grid frame at the start (radians); without
    it the rover is assumed to face along the first leg. ``start_at`` is where the rover
    stands (cell-centre coordinates) when that is away from the plan's first cell (it
    backed out of a corner, say): the route sets off from there instead, pump off.

    Raises
    ------
    CrampedStartError
        If the rover faces away from the route with no room to turn onto it.
    NoPathError
        If a turn the route needs has no clear curve (the cell is named).
    """
    v = vehicle or Vehicle(speed=plan.speed)
    rp = params or RouteParams()
    cell = field.cell_size
    vs = _stops_off_corners(_needed(_spaced_stops(_vertices(plan, rp, cell), rp)), rp, cell)
    if start_at is not None:
        # The route sets off from where the rover stands instead of the plan's first
        # cell (which it backed out of: there it had no room to turn), dry: what that
        # cell was to get standing is not sprayed (the forecast's litres say so).
        at = _to_metres(np.array([start_at], dtype=np.float64), cell)[0]
        if float(np.hypot(*(at - vs[0].at))) > 0.05:
            vs[0] = _Vertex(at, 0.0, 0.0, 0.0, WAYPOINT)
    out: list[_Vertex] = []

    def where(at: NDArray[np.float64]) -> str:
        return f"cell ({round(-at[0] / cell)}, {round(at[1] / cell)})"

    # Spray seconds of stops a turn cut out or passed by: sprayed at the next stop.
    owed = [0.0]

    def drop(vx: _Vertex) -> None:
        if vx.kind == STOP:
            owed[0] += vx.spray_s

    def emit(vx: _Vertex) -> None:
        if vx.kind == STOP and vx.hold_flow > 0 and owed[0] > 0:
            vx = _Vertex(vx.at, vx.flow, vx.hold + owed[0], vx.hold_flow, STOP, vx.refill)
            owed[0] = 0.0
        if out and np.allclose(out[-1].at, vx.at, atol=1e-6):
            if vx.hold > 0:
                out[-1].hold += vx.hold
                out[-1].refill += vx.refill
                out[-1].kind = STOP
                if vx.spray_s > 0 or out[-1].spray_s == 0:
                    out[-1].hold_flow = vx.hold_flow
            return
        out.append(vx)

    def refill(vx: _Vertex) -> bool:
        return vx.kind == STOP and vx.refill > 0

    def behind(at: NDArray[np.float64], wide: bool, over_stops: bool) -> NDArray[np.float64]:
        """The route walked back from ``at``: its straight leg, or (``wide``) up to the
        last stop, which a curve must not cut out (``over_stops``: the last refill)."""
        pts, k = [at], len(out) - 1
        while k >= 0:
            pts.append(out[k].at)
            if k == 0 or refill(out[k]) or (out[k].kind == STOP and not over_stops):
                break
            if not wide and (
                out[k].kind != WAYPOINT or _turn(out[k - 1].at, out[k].at, pts[-2]) > 1e-6
            ):
                break
            k -= 1
        return np.array(pts)

    def ahead(k: int, wide: bool, over_stops: bool) -> NDArray[np.float64]:
        """The route on from vertex ``k``: its straight leg, or (``wide``) up to the next
        stop (``over_stops``: the next refill; their water is lost, which the forecast
        shows, rather than no way to turn at all)."""
        pts, j = [vs[k].at], k + 1
        while j < len(vs):
            pts.append(vs[j].at)
            if j == len(vs) - 1 or refill(vs[j]):
                break
            if vs[j].kind == STOP and not over_stops:
                break
            if not wide and _turn(vs[k].at, vs[j].at, vs[j + 1].at) > 1e-6:
                break
            j += 1
        return np.array(pts)

    def turn_at(
        k: int, through: bool, *, facing: float | None = None, over_stops: bool = False
    ) -> int:
        """Replace the corner at vertex ``k`` by a curve; returns the next vertex to take.

        Curves that leave and rejoin the straight legs around the corner come first;
        where none is clear (a spur into a tight corner, say), the curve may cut the
        route's nearby corners, up to the stops around it, and their cells stay dry (the
        forecast shows which); a spray stop in a corner too tight to turn in is passed by.
        ``facing`` is the rover's heading at the start."""
        vx = vs[k]
        found = None
        # The straight legs first, then wider; last, past spray stops (this one too when
        # it is a spray stop: its water is lost).
        tries = [(False, through, over_stops), (True, through, over_stops)]
        if through and vx.refill == 0:
            tries.append((True, False, True))
        elif not over_stops:
            tries.append((True, through, True))
        for wide, through, past_stops in tries:
            if facing is not None:
                back_line = np.array(
                    [vx.at, vx.at - 0.01 * np.array([math.cos(facing), math.sin(facing)])]
                )
            else:
                back_line = behind(vx.at, wide, past_stops)
            found = _manoeuvre(
                field,
                vx.at,
                back_line,
                ahead(k, wide, past_stops),
                rp,
                cell,
                through,
                _WIDE_OFFSETS if wide else _OFFSETS,
            )
            if found is not None:
                break
        if found is None:
            raise TurnError(
                f"the rover cannot turn at {where(vx.at)}: no curve of {rp.turn_radius:g} m "
                "radius stays clear of obstacles, water and the field edge",
                (round(-vx.at[0] / cell), round(vx.at[1] / cell)),
            )
        points, back, fore = found
        # Walk back over the route the curve replaces: the water of its legs, the
        # vertices it passes by.
        replaced, walked, here, flow = 0.0, 0.0, vx.at, vx.flow
        while len(out) > 1 or walked == 0.0:
            leg = float(np.hypot(*(here - out[-1].at)))
            replaced += flow * min(leg, max(back - walked, 0.0))
            walked += leg
            if walked >= back - 1e-6 or len(out) == 1:
                break
            here, flow = out[-1].at, out[-1].flow
            drop(out.pop())
        # The pump is off while turning: a stop on the turn sprays, standing, what the
        # replaced legs would have sprayed on the move.
        extra = replaced / v.speed if vx.spray_s > 0 else 0.0
        if not through:
            drop(vx)  # a spray stop passed by
        stopped = False
        for i, p in enumerate(points):
            # A curve that sets off from the stop itself loops back through it: the
            # rover stops there once, on arriving (twice made two refills of one trip,
            # 13 cm apart once `_aim_stops` moved each along its own leg).
            if through and not stopped and np.allclose(p, vx.at, atol=1e-6):
                emit(_Vertex(p, 0.0, vx.hold + extra, vx.hold_flow, STOP, vx.refill))
                stopped = True
            else:
                # The leg into the curve's start keeps the flow of the leg it lies on.
                emit(_Vertex(p, flow if i == 0 else 0.0, 0.0, 0.0, MANOEUVRE))
        nxt, walked = k + 1, 0.0
        while nxt < len(vs) - 1:
            walked += float(np.hypot(*(vs[nxt].at - vs[nxt - 1].at)))
            if walked > fore + 1e-6:
                break
            drop(vs[nxt])
            nxt += 1
        return nxt

    emit(vs[0])
    k = 1
    if len(vs) > 1 and heading is not None:
        off = abs((_bearing(vs[0].at, vs[1].at) - heading + math.pi) % (2 * math.pi) - math.pi)
        if math.degrees(off) > rp.start_turn:
            try:
                k = turn_at(0, through=False, facing=heading, over_stops=True)
            except NoPathError:
                raise CrampedStartError(
                    f"the rover faces {math.degrees(heading) % 360:.0f} deg at {where(vs[0].at)} "
                    "but the route leaves towards "
                    f"{math.degrees(_bearing(vs[0].at, vs[1].at)) % 360:.0f} deg, with no room "
                    "to turn within the field"
                ) from None
    while k < len(vs):
        vx = vs[k]
        if k < len(vs) - 1 and _turn(out[-1].at, vx.at, vs[k + 1].at) > rp.sharp_turn:
            k = turn_at(k, through=vx.kind == STOP)
            continue
        emit(vx)
        k += 1
    if owed[0] > 0:  # the rest at the end of the route
        last = out[-1]
        out[-1] = _Vertex(last.at, last.flow, last.hold + owed[0], 1.0, STOP, last.refill)
    pts = np.array([vx.at for vx in out])
    hold = np.array([vx.hold for vx in out])
    pts = _aim_stops(pts, hold, v)
    start_heading = (
        heading if heading is not None else (_bearing(pts[0], pts[1]) if len(pts) > 1 else 0.0)
    )
    track = drive(
        pts,
        heading=start_heading,
        holds={k: float(h) for k, h in enumerate(hold) if h > 0},
        vehicle=v,
    )
    track_cells = _to_cells(np.stack([track.north, track.east], axis=1), cell)
    depth = -clearance_at(field, track_cells[:, 0], track_cells[:, 1], edge_m=rp.edge_m)
    points = _to_cells(pts, cell)
    return Route(
        points=points,
        flow=np.array([vx.flow for vx in out]),
        hold=hold,
        hold_flow=np.array([vx.hold_flow for vx in out]),
        refill=np.array([vx.refill for vx in out]),
        kind=np.array([vx.kind for vx in out], dtype=np.int64),
        track=track,
        track_cells=track_cells,
        incursion=float(max(depth.max(initial=0.0), 0.0)),
        cell_size=cell,
        end_room=float(clearance_at(field, points[-1:, 0], points[-1:, 1])[0]),
        turn_radius=rp.turn_radius,
    )


def _aim_stops(
    pts: NDArray[np.float64], hold: NDArray[np.float64], v: Vehicle
) -> NDArray[np.float64]:
    """Move each stop waypoint ahead so that the rover comes to rest on its cell.

    A stop ends a part of the mission: PX4 accepts the waypoint ``nav_acc_rad`` early and
    brakes over ``speed**2 / (2 * decel)``.
    """
    out = pts.copy()
    shift = max(v.nav_acc_rad - v.speed**2 / (2 * v.decel), 0.0)
    for k in np.flatnonzero(hold > 0):
        if k == 0:
            continue
        leg = pts[k] - pts[k - 1]
        length = float(np.hypot(*leg))
        if length > 1e-6:
            out[k] = pts[k] + leg / length * shift
    return out
